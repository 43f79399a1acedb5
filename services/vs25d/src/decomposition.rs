//! Decomposition of the homography into (cRc*, ct_c* / d*, n*) (thesis
//! appendix B): every solution (B.1-B.2), the visibility filter (B.3) and
//! the choice for visual servoing (B.4).
//!
//! # Conventions
//!
//! A solution satisfies H = scale (R + (t / d*) n*^T) with R = cRc* (X =
//! R X* + t, eq. B.6), t = ct_c* the origin of F* in F, n* the unit normal of
//! pi in F* and d* > 0 its distance, so that n* points from the desired camera
//! towards the plane (n*^T X* = d* on pi). For the Euclidean-normalised H of
//! [`crate::homography`] the physical solution has scale +1.
//!
//! The method is Faugeras' (B.2): H = U diag(l1, l2, l3) V^T (eq. B.10), and
//! diag(l) = d' R' + t' n'^T (eq. B.12) with d' = ±l2 (eq. B.28), n'_2 = 0 and
//! the signs e1, e3 of n'_1, n'_3 (eqs. B.24-B.26): 2 x 2 x 2 = 8 solutions,
//! mapped back by eqs. B.13-B.17 (R = s U R' V^T, t = U t', n* = V n',
//! d* = s d', s = det U det V). They come as four pairs (R, t/d*, n*),
//! (R, -t/d*, -n*) describing the same H, two rotations per sign of `scale`.
//!
//! ERRATUM: eq. B.31 prints cos(theta) = (l2^2 + l1 l3) / ((l1 + l3) l3); the
//! denominator is (l1 + l3) l2, as the first form of B.31 gives.
//!
//! When l1 = l3 (to [`PURE_ROTATION_TOL`]) the motion is a pure rotation:
//! t = 0 and n* is not determined by H. [`decompose`] then returns
//! (R, 0, ±e3), e3 standing for "unobservable" (a plane facing the desired
//! camera); [`Self::normal_observable`] says so.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use common::geometry::theta_r_from_rotation;

use crate::linalg::svd3;
use crate::plane::homogeneous;

/// (l1 - l3) / l2 below which H is taken as a pure rotation (t = 0).
pub const PURE_ROTATION_TOL: f64 = 1e-12;

/// One solution of H = scale (R + (t/d*) n*^T).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomographyDecomposition {
    /// cRc*: the desired camera frame's orientation in the current one.
    pub rotation: Rotation3<f64>,
    /// ct_c* / d*: the translation from F* to F over d*, dimensionless
    /// (the direction of translation of eq. 3.16).
    pub t_over_d: Vector3<f64>,
    /// n*: unit normal of pi in F*.
    pub normal: Vector3<f64>,
    /// scale of H = scale (R + (t/d*) n*^T): +-1 for a Euclidean H; the
    /// thesis's signed d* (eq. B.16) when H has the printed scale of B.9.
    pub scale: f64,
    /// False when H is a pure rotation and `normal` is a placeholder.
    pub normal_observable: bool,
}

impl HomographyDecomposition {
    /// The Euclidean homography R + (t/d*) n*^T of this solution.
    pub fn euclidean_matrix(&self) -> Matrix3<f64> {
        self.rotation.matrix() + self.t_over_d * self.normal.transpose()
    }

    /// d / d* = det(R + (t/d*) n*^T) = 1 + n*^T R^T t / d* (eq. 3.17).
    pub fn distance_ratio(&self) -> f64 {
        self.euclidean_matrix().determinant()
    }

    /// n = R n*: the normal of pi in the current frame.
    pub fn current_normal(&self) -> Vector3<f64> {
        self.rotation * self.normal
    }
}

/// Every decomposition of `h` (any scale and sign), B.1-B.2: 8 in general,
/// fewer when singular values coincide (duplicates dropped), 2 for a pure
/// rotation (see the module docs), none if `h` is singular or not finite.
pub fn decompose(h: &Matrix3<f64>) -> Vec<HomographyDecomposition> {
    let Some((u, l, v)) = svd3(h) else {
        return Vec::new();
    };
    let (l1, l2, l3) = (l[0], l[1], l[2]);
    if !(l3.is_finite() && l3 > 1e-12 * l1) {
        return Vec::new();
    }
    let s = u.determinant().signum() * v.determinant().signum();
    if (l1 - l3) <= PURE_ROTATION_TOL * l2 {
        // H = l2 U V^T: R = H / (s l2) = s U V^T, for either orientation of
        // the unobservable normal.
        let rotation = Rotation3::from_matrix_unchecked(s * u * v.transpose());
        return [1.0, -1.0]
            .map(|sign| HomographyDecomposition {
                rotation,
                t_over_d: Vector3::zeros(),
                normal: Vector3::new(0.0, 0.0, sign),
                scale: s * l2,
                normal_observable: false,
            })
            .to_vec();
    }
    // |n'_1|, |n'_3| of eqs. B.24, B.26, with differences of squares factored.
    let den = (l1 - l3) * (l1 + l3);
    let n1_abs = ((l1 - l2) * (l1 + l2) / den).max(0.0).sqrt();
    let n3_abs = ((l2 - l3) * (l2 + l3) / den).max(0.0).sqrt();
    let mut out = Vec::with_capacity(8);
    for d_prime in [l2, -l2] {
        for e1 in [1.0, -1.0] {
            for e3 in [1.0, -1.0] {
                if (n1_abs == 0.0 && e1 < 0.0) || (n3_abs == 0.0 && e3 < 0.0) {
                    continue;
                }
                let (n1, n3) = (e1 * n1_abs, e3 * n3_abs);
                let (r_prime, t_prime) = if d_prime > 0.0 {
                    // Eqs. B.29-B.31 (B.31 corrected).
                    let sin = (l1 - l3) * n1 * n3 / l2;
                    let cos = (l1 * n3 * n3 + l3 * n1 * n1) / l2;
                    let (sn, cs) = sin.atan2(cos).sin_cos();
                    let r = Matrix3::new(cs, 0.0, -sn, 0.0, 1.0, 0.0, sn, 0.0, cs);
                    (r, (l1 - l3) * Vector3::new(n1, 0.0, -n3))
                } else {
                    // Eqs. B.32-B.34.
                    let sin = (l1 + l3) * n1 * n3 / l2;
                    let cos = (l3 * n1 * n1 - l1 * n3 * n3) / l2;
                    let (sn, cs) = sin.atan2(cos).sin_cos();
                    let r = Matrix3::new(cs, 0.0, sn, 0.0, -1.0, 0.0, sn, 0.0, -cs);
                    (r, (l1 + l3) * Vector3::new(n1, 0.0, n3))
                };
                let d_star = s * d_prime;
                let rotation = Rotation3::from_matrix_unchecked(s * u * r_prime * v.transpose());
                out.push(HomographyDecomposition {
                    rotation,
                    t_over_d: u * t_prime / d_star,
                    normal: v * Vector3::new(n1, 0.0, n3),
                    scale: d_star,
                    normal_observable: true,
                });
            }
        }
    }
    out
}

/// B.3: the solutions that put every given point of pi (desired normalized
/// coordinates) in front of both cameras: positive Z / Z* = ((R + (t/d*)
/// n*^T) m*)_3 (eq. B.35, which fixes the sign of `scale`, i.e. of the
/// thesis's d*) and positive n*^T m* (eq. B.36 corrected: Z* = d* / (n*^T
/// m*) with d* > 0; then Z > 0 follows). Generically 8 -> 4 -> 2; with
/// three plane points sometimes 1.
///
/// ERRATUM: eq. B.36 prints n*^T m / d*; Z* > 0 constrains the DESIRED
/// coordinates, n*^T m* / d* > 0 (n^T m / d > 0, with n = R n*, is the
/// current camera's condition, implied by the other two).
pub fn visibility_filter(
    solutions: &[HomographyDecomposition],
    desired_plane_points: &[[f64; 2]],
) -> Vec<HomographyDecomposition> {
    solutions
        .iter()
        .filter(|sol| {
            let h = sol.euclidean_matrix();
            desired_plane_points.iter().all(|p| {
                let m_star = homogeneous(*p);
                (h * m_star).z > 0.0 && sol.normal.dot(&m_star) > 0.0
            })
        })
        .copied()
        .collect()
}

/// Geodesic angle between two rotations, rad in [0, pi].
pub fn rotation_angle_between(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    theta_r_from_rotation(UnitQuaternion::from_rotation_matrix(&(a.inverse() * b))).norm()
}

/// Angle between two directions, rad in [0, pi]; 0 if either is zero.
pub fn direction_angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let (na, nb) = (a.norm(), b.norm());
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    a.cross(b).norm().atan2(a.dot(b))
}

/// The index of the smallest finite `cost`, if any.
fn argmin(
    candidates: &[HomographyDecomposition],
    cost: impl Fn(&HomographyDecomposition) -> f64,
) -> Option<usize> {
    candidates
        .iter()
        .enumerate()
        .map(|(i, c)| (i, cost(c)))
        .filter(|(_, c)| c.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// B.4, subsequent iterations: "the solution nearest to the previous one",
/// measured as the rotation angle to the previous R plus the angle between
/// the normals (rad); n* is constant for a static target, so the normal term
/// stays decisive near convergence, where both rotations approach I.
pub fn choose_nearest(
    candidates: &[HomographyDecomposition],
    previous: &HomographyDecomposition,
) -> Option<usize> {
    argmin(candidates, |c| {
        rotation_angle_between(&c.rotation, &previous.rotation)
            + direction_angle_between(&c.normal, &previous.normal)
    })
}

/// B.4, first iteration: with the (visible) solutions of a second virtual
/// plane's homography, the solution "common" to both: R and the direction of
/// t are the same for every plane (t/d* differs only in scale), the false
/// solutions are not. Cost: min over the other plane's solutions of the
/// rotation angle plus the translation-direction angle (rad).
pub fn choose_by_second_plane(
    candidates: &[HomographyDecomposition],
    second_plane: &[HomographyDecomposition],
) -> Option<usize> {
    argmin(candidates, |c| {
        second_plane
            .iter()
            .map(|o| {
                rotation_angle_between(&c.rotation, &o.rotation)
                    + direction_angle_between(&c.t_over_d, &o.t_over_d)
            })
            .fold(f64::INFINITY, f64::min)
    })
}

/// Fallback first choice when no second plane can disambiguate (a planar
/// target): the solution whose n* is closest to a prior direction, e.g. the
/// desired optical axis e3 for a target taught roughly face-on.
pub fn choose_by_prior_normal(
    candidates: &[HomographyDecomposition],
    prior_normal: &Vector3<f64>,
) -> Option<usize> {
    argmin(candidates, |c| {
        direction_angle_between(&c.normal, prior_normal)
    })
}

//! Homography of the virtual plane pi (thesis appendix A) from point
//! correspondences in NORMALIZED image coordinates (m = C^-1 p, eq. 3.2).
//!
//! # Direction and scale
//!
//! H maps the DESIRED (reference) image to the CURRENT image (eq. A.1,
//! m ∝ H m*). Every estimator here returns the Euclidean homography
//!
//! H = cRc* + (ct_c* / d*) n*^T,
//!
//! (eq. B.7), i.e. for a point of pi exactly (Z / Z*) m = H m*, so that
//! - the middle singular value of H is 1,
//! - det H = d / d* (eqs. 3.17 / 3.18), and
//! - (H m*)_3 = Z / Z* > 0 for the points of pi (B.35).
//!
//! The projective estimate (known up to scale) is brought to this form by
//! dividing by its middle singular value and choosing the sign that makes
//! (H m*_i)_3 > 0 at the plane points ([`euclidean_normalized`]).
//!
//! ERRATUM: eqs. 3.16, B.8 and B.9 print H = d* cRc* + ct_c* n*^T, which is d*
//! times the Euclidean homography; with that scale det H = d*^2 d, not the
//! d / d* that eqs. 3.17 and 3.18 use. B.3 / B.8 also write m = H m* where
//! only m ∝ H m* (precisely (Z / Z*) m = H m*) holds.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::Vs25dError;
use crate::linalg::{null_vector, svd3};
use crate::plane::{check_correspondences, check_plane, homogeneous};

/// Fewest points for the planar estimate (A.2, eq. A.2).
pub const MIN_PLANAR_POINTS: usize = 4;
/// Fewest points off the virtual plane for the virtual parallax (A.3):
/// C(5, 3) = 10 constraints on the 7 unknowns of eq. A.17.
pub const MIN_OFF_PLANE_POINTS: usize = 5;

/// How H was estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HomographyMethod {
    /// All points on one plane, at least 4: the linear system of eq. A.2.
    Planar,
    /// Non-planar points: the virtual plane through three chosen points plus
    /// at least 5 points off it, by the virtual parallax (A.3).
    VirtualParallax,
}

/// Which estimator a servo step uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodChoice {
    /// [`estimate_auto`]: the planar fit when every point is consistent
    /// with one homography (a planar target, or a motion without
    /// translation, where no parallax can be measured), else the virtual
    /// parallax.
    Auto,
    /// Always [`estimate_planar`] (a target known to be planar).
    Planar,
    /// Always [`estimate_virtual_parallax`] (fails without parallax, e.g.
    /// for a pure rotation).
    VirtualParallax,
}

impl MethodChoice {
    /// Fewest correspondences with which the choice can give an H.
    pub fn min_points(self) -> usize {
        match self {
            MethodChoice::Auto | MethodChoice::Planar => MIN_PLANAR_POINTS,
            MethodChoice::VirtualParallax => 3 + MIN_OFF_PLANE_POINTS,
        }
    }
}

/// An estimated homography, Euclidean-normalised (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    /// H with (Z / Z*) m = H m* on pi, sigma_2(H) = 1, det H = d / d*.
    pub matrix: Matrix3<f64>,
    pub method: HomographyMethod,
    /// Smallest over second-smallest singular value of the estimation
    /// system: 0 for exact data, towards 1 when it is poorly determined.
    pub null_space_ratio: f64,
}

/// H of eq. A.1 from all the correspondences with `method`; `plane` (the
/// three points defining pi) is used only by the virtual parallax.
pub fn estimate(
    method: HomographyMethod,
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
    plane: [usize; 3],
) -> Result<Homography, Vs25dError> {
    match method {
        HomographyMethod::Planar => estimate_planar(current, desired),
        HomographyMethod::VirtualParallax => estimate_virtual_parallax(current, desired, plane),
    }
}

/// RMS over all correspondences of |pi(H m*_i) - m_i| (normalized units):
/// how far the points are from being related by the single homography H.
/// Infinite if a point maps to infinity.
pub fn transfer_rms(h: &Matrix3<f64>, current: &[[f64; 2]], desired: &[[f64; 2]]) -> f64 {
    let n = current.len().min(desired.len());
    if n == 0 {
        return f64::INFINITY;
    }
    let sum_sq: f64 = current
        .iter()
        .zip(desired)
        .map(|(c, d)| {
            let p = h * homogeneous(*d);
            (p.x / p.z - c[0]).powi(2) + (p.y / p.z - c[1]).powi(2)
        })
        .sum();
    let rms = (sum_sq / n as f64).sqrt();
    if rms.is_finite() { rms } else { f64::INFINITY }
}

/// [`MethodChoice::Auto`]: the planar estimate of all the points if its
/// [`transfer_rms`] is at most `planar_tolerance` (normalized units, about
/// the image noise over the focal length), else the virtual parallax of
/// `plane`. Returns the estimate and the planar fit's RMS (infinite when
/// there is no planar fit).
///
/// Why: when the points fit one homography to the noise level, either the
/// target is planar or the camera has not translated (H = R for every
/// plane); the virtual parallax then has no epipole to find (its system is
/// degenerate for exact data and pure noise otherwise), while the planar
/// fit is the best estimate of H there is.
pub fn estimate_auto(
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
    plane: [usize; 3],
    planar_tolerance: f64,
) -> Result<(Homography, f64), Vs25dError> {
    let planar = estimate_planar(current, desired);
    let rms = planar
        .as_ref()
        .map_or(f64::INFINITY, |h| transfer_rms(&h.matrix, current, desired));
    if let Ok(h) = &planar
        && rms <= planar_tolerance
    {
        return Ok((*h, rms));
    }
    match estimate_virtual_parallax(current, desired, plane) {
        Ok(h) => Ok((h, rms)),
        // The planar error says more when even the planar fit failed for
        // lack of points.
        Err(e @ Vs25dError::TooFewPoints { .. }) => match planar {
            Err(p @ (Vs25dError::TooFewPoints { .. } | Vs25dError::NonFinitePoint { .. })) => {
                Err(p)
            }
            _ => Err(e),
        },
        Err(e) => Err(e),
    }
}

/// Scales and signs a projective H into the Euclidean homography of the
/// module docs: H / sigma_2(H), with the sign making (H m*)_3 > 0 at every
/// `desired_plane_points` (they must agree: otherwise a plane point would be
/// behind one of the cameras).
pub fn euclidean_normalized(
    h: &Matrix3<f64>,
    desired_plane_points: &[[f64; 2]],
) -> Result<Matrix3<f64>, Vs25dError> {
    let (_, s, _) = svd3(h).ok_or(Vs25dError::Degenerate("no SVD of the homography"))?;
    if !(s[2].is_finite() && s[2] > 1e-12 * s[0]) {
        return Err(Vs25dError::Degenerate(
            "the homography is singular (the plane passes through a camera centre)",
        ));
    }
    let h = h / s[1];
    let thirds: Vec<f64> = desired_plane_points
        .iter()
        .map(|p| (h * homogeneous(*p)).z)
        .collect();
    if thirds.iter().all(|&z| z > 0.0) {
        Ok(h)
    } else if thirds.iter().all(|&z| z < 0.0) {
        Ok(-h)
    } else {
        Err(Vs25dError::Degenerate(
            "the plane points do not all map in front of the camera (Z / Z* signs disagree)",
        ))
    }
}

/// Isotropic normalisation (centroid to the origin, mean distance sqrt 2)
/// that conditions the planar linear system.
fn conditioner(points: &[[f64; 2]]) -> Result<Matrix3<f64>, Vs25dError> {
    let n = points.len() as f64;
    let cx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let mean = points
        .iter()
        .map(|p| (p[0] - cx).hypot(p[1] - cy))
        .sum::<f64>()
        / n;
    if !(mean.is_finite() && mean > 0.0) {
        return Err(Vs25dError::Degenerate(
            "all points coincide (or their spread overflows)",
        ));
    }
    let s = std::f64::consts::SQRT_2 / mean;
    Ok(Matrix3::new(
        s,
        0.0,
        -s * cx,
        0.0,
        s,
        -s * cy,
        0.0,
        0.0,
        1.0,
    ))
}

/// Planar target (A.2): m_i × H m*_i = 0 for all i (eq. A.2), two equations
/// per point, solved by SVD on conditioned coordinates. At least
/// [`MIN_PLANAR_POINTS`], no three of any four collinear.
pub fn estimate_planar(
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
) -> Result<Homography, Vs25dError> {
    check_correspondences(current, desired)?;
    if current.len() < MIN_PLANAR_POINTS {
        return Err(Vs25dError::TooFewPoints {
            method: HomographyMethod::Planar,
            needed: MIN_PLANAR_POINTS,
            got: current.len(),
        });
    }
    let (t, t_star) = (conditioner(current)?, conditioner(desired)?);
    let mut rows = Vec::with_capacity(18 * current.len());
    for (c, d) in current.iter().zip(desired) {
        let m = t * homogeneous(*c);
        let ms = t_star * homogeneous(*d);
        let (x, y) = (m.x / m.z, m.y / m.z);
        let ms = ms / ms.z;
        rows.extend_from_slice(&[0.0, 0.0, 0.0, -ms.x, -ms.y, -1.0]);
        rows.extend_from_slice(&[y * ms.x, y * ms.y, y]);
        rows.extend_from_slice(&[ms.x, ms.y, 1.0, 0.0, 0.0, 0.0]);
        rows.extend_from_slice(&[-x * ms.x, -x * ms.y, -x]);
    }
    let a = DMatrix::from_row_slice(2 * current.len(), 9, &rows);
    let (v, ratio) = null_vector(&a).ok_or(Vs25dError::Degenerate(
        "the planar homography is not unique (too many collinear points)",
    ))?;
    let h_hat = Matrix3::from_row_slice(v.as_slice());
    let t_inv = t
        .try_inverse()
        .ok_or(Vs25dError::Degenerate("singular conditioning"))?;
    let matrix = euclidean_normalized(&(t_inv * h_hat * t_star), desired)?;
    Ok(Homography {
        matrix,
        method: HomographyMethod::Planar,
        null_space_ratio: ratio,
    })
}

/// Index of the monomial h_p h_q h_r in x of eq. A.17 (corrected), by the
/// multiplicities of h_1, h_2, h_3; `None` for the cubes, whose coefficient
/// vanishes (three vectors orthogonal to the same e_p are coplanar).
fn monomial(p: usize, q: usize, r: usize) -> Option<usize> {
    let mut count = [0u8; 3];
    for i in [p, q, r] {
        count[i] += 1;
    }
    match count {
        [2, 1, 0] => Some(0),
        [1, 2, 0] => Some(1),
        [2, 0, 1] => Some(2),
        [0, 2, 1] => Some(3),
        [1, 0, 2] => Some(4),
        [0, 1, 2] => Some(5),
        [1, 1, 1] => Some(6),
        _ => None,
    }
}

/// Non-planar target (A.3): the homography of the virtual plane through the
/// points `plane`, from at least [`MIN_OFF_PLANE_POINTS`] further points off
/// it, by the virtual parallax.
///
/// In the bases M, M* of the plane points (eqs. A.6-A.11) H~ = M^-1 H M* is
/// diag(h1, h2, h3) (eq. A.14), so the plane points map exactly. Each
/// off-plane point j gives an epipolar line l_j = m~_j × H~ m~*_j (eq. A.3)
/// and every three lines must meet at the epipole: det[l_j l_k l_l] = 0
/// (eqs. A.4, A.15), a cubic form in h whose seven coefficients form one row
/// of C_h x = 0 (eq. A.16). x is the null vector of C_h; h follows from
/// eq. A.19, and H = M H~ M*^-1 (eq. A.20). The tilde coordinates are scaled
/// to unit length before forming the rows. O(n^3) in the off-plane points.
///
/// ERRATA: eq. A.17 prints x with the squares dropped; it is
/// x = [h1^2 h2, h2^2 h1, h1^2 h3, h2^2 h3, h3^2 h1, h3^2 h2, h1 h2 h3]^T, the
/// order with which the rows of eq. A.19 are consistent (where `x t_1` in
/// row 4 reads x_1). Eq. A.15 prints H~_j^* for H~ m~*_j.
pub fn estimate_virtual_parallax(
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
    plane: [usize; 3],
) -> Result<Homography, Vs25dError> {
    check_correspondences(current, desired)?;
    let needed = 3 + MIN_OFF_PLANE_POINTS;
    if current.len() < needed {
        return Err(Vs25dError::TooFewPoints {
            method: HomographyMethod::VirtualParallax,
            needed,
            got: current.len(),
        });
    }
    check_plane(current, desired, plane)?;
    let basis = |points: &[[f64; 2]]| Matrix3::from_columns(&plane.map(|i| homogeneous(points[i])));
    let (m, m_star) = (basis(current), basis(desired));
    let singular = Vs25dError::Degenerate("the plane points do not form a projective basis");
    let m_inv = m.try_inverse().ok_or(singular.clone())?;
    let m_star_inv = m_star.try_inverse().ok_or(singular)?;
    // Columns of [m~]x diag(m~*): l_j = sum_p h_p b_p (a × e_p).
    let columns: Vec<[Vector3<f64>; 3]> = (0..current.len())
        .filter(|i| !plane.contains(i))
        .map(|j| {
            let a = (m_inv * homogeneous(current[j])).normalize();
            let b = (m_star_inv * homogeneous(desired[j])).normalize();
            [0, 1, 2].map(|p| b[p] * a.cross(&Vector3::ith(p, 1.0)))
        })
        .collect();
    let n = columns.len();
    let mut rows = Vec::with_capacity(7 * n * (n - 1) * (n - 2) / 6);
    for j in 0..n {
        for k in j + 1..n {
            for l in k + 1..n {
                let mut row = [0.0; 7];
                for p in 0..3 {
                    for q in 0..3 {
                        for r in 0..3 {
                            if let Some(idx) = monomial(p, q, r) {
                                let cols = [columns[j][p], columns[k][q], columns[l][r]];
                                row[idx] += Matrix3::from_columns(&cols).determinant();
                            }
                        }
                    }
                }
                rows.extend_from_slice(&row);
            }
        }
    }
    let c_h = DMatrix::from_row_slice(rows.len() / 7, 7, &rows);
    let (x, ratio) = null_vector(&c_h).ok_or(Vs25dError::Degenerate(
        "the virtual parallax has no unique solution (points coplanar with the virtual plane?)",
    ))?;
    let x = |i: usize| x[i - 1];
    #[rustfmt::skip]
    let a = DMatrix::from_row_slice(8, 3, &[
        -x(2), x(1), 0.0,
        x(5), 0.0, -x(3),
        -x(7), x(3), 0.0,
        x(7), 0.0, -x(1),
        -x(4), x(7), 0.0,
        x(4), 0.0, -x(2),
        x(6), 0.0, -x(7),
        0.0, -x(6), x(4),
    ]);
    let (h, _) = null_vector(&a).ok_or(Vs25dError::Degenerate(
        "no diagonal homography fits the parallax solution (eq. A.19)",
    ))?;
    let h_tilde = Matrix3::from_diagonal(&Vector3::new(h[0], h[1], h[2]));
    let plane_desired = plane.map(|i| desired[i]);
    let matrix = euclidean_normalized(&(m * h_tilde * m_star_inv), &plane_desired)?;
    Ok(Homography {
        matrix,
        method: HomographyMethod::VirtualParallax,
        null_space_ratio: ratio,
    })
}

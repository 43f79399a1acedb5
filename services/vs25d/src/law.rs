//! The 2 1/2-D error (eq. 3.4), its interaction matrix (eqs. 3.5-3.11) and
//! the camera velocity (eqs. 3.13 / 3.15).
//!
//! # Conventions
//!
//! The camera twist is `v_c = [v (m/s); omega (rad/s)]` of the camera in
//! current-camera coordinates, v of the camera origin, as in
//! `common::camera::interaction_matrix`: e_dot = L v_c.
//!
//! The rotation part of the error is theta r of c*Rc = (cRc*)^T, i.e. of the
//! transpose of the decomposition's rotation (the same convention as the
//! project's PBVS error). c*Rc moves as c*Rc exp([omega]x dt), so
//!
//! L_omega = I + (theta/2) [r]x + (1 - sinc(theta) / sinc^2(theta/2)) [r]x^2.
//!
//! ERRATUM: 3.2.2 takes theta r of cRc* and eq. 3.10 prints -theta/2. In the
//! project's twist convention the interaction of theta r(cRc*) is
//! -(I - (theta/2)[r]x + ...), so the printed pair (theta r(cRc*), +L_omega)
//! gives omega = -lambda theta r(cRc*), which turns the camera AWAY from the
//! goal; theta r(c*Rc) with the + sign above is what the finite-difference
//! and closed-loop tests confirm. Both consistent pairs give the same law,
//! omega = -lambda theta r(c*Rc) (L_omega theta r = theta r).
//!
//! Eq. 3.9 is printed in the standard form (unlike eq. 3.23, whose
//! 1 + x^2 / 1 + y^2 are swapped), and the finite-difference test agrees:
//! its first two rows are the rotation columns of
//! `common::camera::interaction_matrix`, its third row d(log Z)/dt.

use common::camera::interaction_matrix as point_interaction_matrix;
use common::geometry::{skew, theta_r_from_rotation};
use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

use crate::decomposition::HomographyDecomposition;
use crate::error::Vs25dError;
use crate::plane::homogeneous;

/// The reference point P_j in normalized coordinates now and in the
/// desired image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePoint {
    pub current: [f64; 2],
    pub desired: [f64; 2],
}

/// What the homography tells about the reference point's depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRatios {
    /// d / d* = det H (eq. 3.17).
    pub d_over_d_star: f64,
    /// Z / Z* of the reference point (eq. 3.18).
    pub z_over_z_star: f64,
    /// rho_1 = Z / d* (eqs. 3.8, 3.17).
    pub rho1: f64,
    /// beta = d*/Z* - n*^T m*: the point's parallax relative to pi, 0 on pi.
    pub parallax: f64,
}

fn positive(what: &'static str, value: f64) -> Result<f64, Vs25dError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Vs25dError::NonPositiveDepth { what, value })
    }
}

/// Eqs. 3.17 / 3.18 for a reference point ON the virtual plane pi:
/// rho_1 = (d/d*) / (n^T m), Z/Z* = (d/d*) (n*^T m*) / (n^T m), n = R n*.
pub fn plane_depth_ratios(
    solution: &HomographyDecomposition,
    reference: &ReferencePoint,
) -> Result<DepthRatios, Vs25dError> {
    let (m, m_star) = (
        homogeneous(reference.current),
        homogeneous(reference.desired),
    );
    let d_ratio = solution.distance_ratio();
    let n_m = solution.current_normal().dot(&m);
    let rho1 = positive("Z / d*", d_ratio / n_m)?;
    let z_ratio = positive("Z / Z*", d_ratio * solution.normal.dot(&m_star) / n_m)?;
    Ok(DepthRatios {
        d_over_d_star: d_ratio,
        z_over_z_star: z_ratio,
        rho1,
        parallax: 0.0,
    })
}

/// |m × t/d*| / |m|: how well the parallax beta of an off-plane point can
/// be measured (0 when t = 0 or t points at the point).
pub fn parallax_observability(solution: &HomographyDecomposition, current: [f64; 2]) -> f64 {
    let m = homogeneous(current);
    m.cross(&solution.t_over_d).norm() / m.norm()
}

/// Generalisation of eqs. 3.17 / 3.18 to a reference point OFF pi: from
/// X = R X* + t, (Z/Z*) m = H m* + beta t/d* with beta = d*/Z* - n*^T m*
/// (beta = 0 on pi gives back eqs. 3.17/3.18). With `parallax` = None, beta
/// and Z/Z* are the least-squares solution of those three equations
/// (needs [`parallax_observability`] well above the image noise); with
/// Some(beta) (e.g. remembered, beta is constant for a static target), only
/// Z/Z* is solved. rho_1 = (Z/Z*) (Z*/d*) = (Z/Z*) / (n*^T m* + beta).
pub fn parallax_depth_ratios(
    solution: &HomographyDecomposition,
    reference: &ReferencePoint,
    parallax: Option<f64>,
) -> Result<DepthRatios, Vs25dError> {
    let (m, m_star) = (
        homogeneous(reference.current),
        homogeneous(reference.desired),
    );
    let hm = solution.euclidean_matrix() * m_star;
    let tau = solution.t_over_d;
    let (z_ratio, beta) = match parallax {
        Some(beta) => ((m.dot(&(hm + beta * tau))) / m.norm_squared(), beta),
        None => {
            // [m, -tau] [r; beta] = H m*, normal equations.
            let (mm, mt, tt) = (m.norm_squared(), m.dot(&tau), tau.norm_squared());
            let (mh, th) = (m.dot(&hm), tau.dot(&hm));
            let det = mm * tt - mt * mt;
            if !(det.is_finite() && det > 1e-300) {
                return Err(Vs25dError::Degenerate(
                    "no parallax: t/d* is zero or points at the reference point",
                ));
            }
            ((tt * mh - mt * th) / det, (mt * mh - mm * th) / det)
        }
    };
    let z_ratio = positive("Z / Z*", z_ratio)?;
    let z_star_over_d = positive("Z* / d*", 1.0 / (solution.normal.dot(&m_star) + beta))?;
    Ok(DepthRatios {
        d_over_d_star: solution.distance_ratio(),
        z_over_z_star: z_ratio,
        rho1: positive("Z / d*", z_ratio * z_star_over_d)?,
        parallax: beta,
    })
}

/// theta r of c*Rc = (cRc*)^T for a decomposition (see the module docs).
pub fn theta_r(solution: &HomographyDecomposition) -> Vector3<f64> {
    theta_r_from_rotation(UnitQuaternion::from_rotation_matrix(
        &solution.rotation.inverse(),
    ))
}

/// e = [x - x*, y - y*, log(Z/Z*), theta r^T]^T (eq. 3.4), theta r of c*Rc.
pub fn error_25d(
    reference: &ReferencePoint,
    z_over_z_star: f64,
    theta_r: &Vector3<f64>,
) -> Vector6<f64> {
    let [x, y] = reference.current;
    let [xs, ys] = reference.desired;
    Vector6::new(
        x - xs,
        y - ys,
        z_over_z_star.ln(),
        theta_r.x,
        theta_r.y,
        theta_r.z,
    )
}

/// L_omega (eq. 3.10, sign of the [r]x term corrected for theta r of c*Rc):
/// d(theta r)/dt = L_omega omega. Finite and invertible for theta in [0, pi].
pub fn l_omega(theta_r: &Vector3<f64>) -> Matrix3<f64> {
    let theta = theta_r.norm();
    // L = I + 1/2 [w]x + c [w]x^2, w = theta r, c = (1 - sinc(theta) /
    // sinc^2(theta/2)) / theta^2 = (1 - (theta/2) cot(theta/2)) / theta^2.
    let c = if theta < 1e-3 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        let half = 0.5 * theta;
        (1.0 - half / half.tan()) / (theta * theta)
    };
    let w = skew(theta_r);
    Matrix3::identity() + 0.5 * w + c * w * w
}

/// L_2.5D of eq. 3.6 at the reference point (x, y) (current normalized
/// coordinates), rho_1 = Z/d* and d* (m): e_dot = L v_c with
/// (1/d*) L_v = (1/(rho_1 d*)) [[-1, 0, x], [0, -1, y], [0, 0, -1]]
/// (eq. 3.7), L_(v,omega) of eq. 3.9 and L_omega of [`l_omega`].
pub fn interaction_matrix(
    x: f64,
    y: f64,
    rho1: f64,
    d_star_m: f64,
    theta_r: &Vector3<f64>,
) -> Matrix6<f64> {
    let z_m = rho1 * d_star_m;
    let point = point_interaction_matrix(x, y, z_m);
    let mut l = Matrix6::zeros();
    l.fixed_view_mut::<2, 6>(0, 0).copy_from(&point);
    // Third row: d(log Z)/dt = -v_z / Z - y omega_x + x omega_y.
    l[(2, 2)] = -1.0 / z_m;
    l[(2, 3)] = -y;
    l[(2, 4)] = x;
    l.fixed_view_mut::<3, 3>(3, 3).copy_from(&l_omega(theta_r));
    l
}

/// v_c = -lambda L^-1 e (eq. 3.13; eq. 3.15 is its closed form, with the
/// rotation block L_omega^-1 theta r = theta r), lambda in 1/s.
pub fn camera_twist(
    l: &Matrix6<f64>,
    e: &Vector6<f64>,
    lambda_per_s: f64,
) -> Result<Vector6<f64>, Vs25dError> {
    if !(l.iter().all(|x| x.is_finite()) && e.iter().all(|x| x.is_finite())) {
        return Err(Vs25dError::NotFinite);
    }
    let solved = l
        .lu()
        .solve(e)
        .ok_or(Vs25dError::Degenerate("the interaction matrix is singular"))?;
    let twist = -lambda_per_s * solved;
    if twist.iter().all(|x| x.is_finite()) {
        Ok(twist)
    } else {
        Err(Vs25dError::NotFinite)
    }
}

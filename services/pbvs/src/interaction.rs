//! The interaction matrix L_PBVS of eqs. 4.7-4.9 (e_dot = L v_c) and its exact
//! closed-form inverse (eq. 4.16 corrected).
//!
//! # L_theta_r (eq. 4.9)
//!
//! For theta r of c*Rc and omega in current-camera coordinates, c*Rc moves as
//! c*Rc exp([omega]x dt), so theta r_dot is the inverse right Jacobian of the
//! rotation log:
//!
//! L_theta_r = I + (theta/2) [r]x + (1 - sinc(theta) / sinc^2(theta/2)) [r]x^2.
//!
//! ERRATUM: eq. 4.9 prints -theta/2 (as Chaumette and Hutchinson do for the
//! rotation taken the other way round); with theta r of c*Rc, as eq. 4.1
//! defines it, the sign is +, which the finite-difference tests confirm. The
//! law is not affected: L_theta_r theta r = theta r for either sign.
//!
//! # The inverse (eq. 4.16)
//!
//! L_theta_r^-1 = I - (theta/2) sinc^2(theta/2) [r]x + (1 - sinc(theta)) [r]x^2.
//!
//! ERRATUM: eq. 4.16 prints the rotation block of L_PBVS^-1 as I and calls the
//! inverse constant. Neither holds for the matrix (it depends on c*Rc), but
//! L_theta_r^-1 theta r = theta r (theta r is the axis, [r]x r = 0), and the
//! rotation block of D_adaptive (eq. 4.20) is a multiple of I, so
//! L_theta_r^-1 D_r theta r = D_r theta r: the printed law 4.18/4.22 gives the
//! same omega = -lambda D_r theta r. The exact inverse is used here anyway.
//!
//! # theta near pi
//!
//! L_theta_r stays finite and invertible over the whole range theta in [0, pi]
//! of the log map: its eigenvalues are 1 (along r) and
//! (theta/2)(cot(theta/2) +- i), of modulus pi/2 at theta = pi; it is singular
//! only at theta = 2 pi. What is singular at theta = pi is theta r itself: r
//! and -r give the same rotation, so theta r jumps across pi. At exactly pi
//! the law turns the camera either way (both are shortest rotations); once
//! theta < pi the direction is consistent and theta only decreases.

use common::geometry::skew;
use nalgebra::{Matrix3, Matrix6, Vector3};

use crate::error::{ErrorFrame, PoseError};

/// Below this theta (rad) the coefficients use their Taylor series.
const SMALL_THETA_RAD: f64 = 1e-3;

/// L_theta_r of eq. 4.9 (sign corrected, see the module documentation) at
/// theta r, theta = |theta r| in [0, pi].
pub fn l_theta_r(theta_r: &Vector3<f64>) -> Matrix3<f64> {
    let theta = theta_r.norm();
    // L = I + 1/2 [w]x + c [w]x^2 with w = theta r and
    // c = (1 - (theta/2) cot(theta/2)) / theta^2 -> 1/12 as theta -> 0.
    let c = if theta < SMALL_THETA_RAD {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        let half = theta / 2.0;
        (1.0 - half * half.cos() / half.sin()) / (theta * theta)
    };
    let w = skew(theta_r);
    Matrix3::identity() + 0.5 * w + c * w * w
}

/// L_theta_r^-1 in closed form, theta = |theta r| in [0, pi].
pub fn l_theta_r_inverse(theta_r: &Vector3<f64>) -> Matrix3<f64> {
    let theta = theta_r.norm();
    // L^-1 = I - a [w]x + b [w]x^2 with a = sinc^2(theta/2) / 2 and
    // b = (1 - sinc(theta)) / theta^2 -> 1/6 as theta -> 0.
    let (a, b) = if theta < SMALL_THETA_RAD {
        let t2 = theta * theta;
        (0.5 * (1.0 - t2 / 12.0), 1.0 / 6.0 - t2 / 120.0)
    } else {
        let half = theta / 2.0;
        let sinc_half = half.sin() / half;
        (
            0.5 * sinc_half * sinc_half,
            (1.0 - theta.sin() / theta) / (theta * theta),
        )
    };
    let w = skew(theta_r);
    Matrix3::identity() - a * w + b * w * w
}

/// L_PBVS (e_dot = L v_c, eq. 4.7) for the error's frame:
///
/// - target frame (eq. 4.8): [[c*Rc, 0], [0, L_theta_r]];
/// - camera frame: [[-I, [c t_o]x], [0, L_theta_r]], since the object origin
///   moves as c t_o_dot = -v + [c t_o]x omega in the moving camera.
pub fn interaction_matrix(error: &PoseError) -> Matrix6<f64> {
    let mut l = Matrix6::zeros();
    match error.frame {
        ErrorFrame::Target => {
            let r = error.c_star_t_c.rotation.to_rotation_matrix().into_inner();
            l.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        }
        ErrorFrame::Camera => {
            l.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(-Matrix3::identity()));
            l.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&skew(&error.c_t_o.translation.vector));
        }
    }
    l.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&l_theta_r(&error.theta_r()));
    l
}

/// L_PBVS^-1 in closed form (eq. 4.16 corrected):
///
/// - target frame: [[c*Rc^T, 0], [0, L_theta_r^-1]];
/// - camera frame: [[-I, [c t_o]x L_theta_r^-1], [0, L_theta_r^-1]].
///
/// Always exists (see the module documentation on theta near pi).
pub fn interaction_matrix_inverse(error: &PoseError) -> Matrix6<f64> {
    let l_inv_rot = l_theta_r_inverse(&error.theta_r());
    let mut l_inv = Matrix6::zeros();
    match error.frame {
        ErrorFrame::Target => {
            let r_t = error
                .c_star_t_c
                .rotation
                .inverse()
                .to_rotation_matrix()
                .into_inner();
            l_inv.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_t);
        }
        ErrorFrame::Camera => {
            l_inv
                .fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(-Matrix3::identity()));
            l_inv
                .fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(skew(&error.c_t_o.translation.vector) * l_inv_rot));
        }
    }
    l_inv.fixed_view_mut::<3, 3>(3, 3).copy_from(&l_inv_rot);
    l_inv
}

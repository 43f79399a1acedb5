//! The projection of one model point under a pose cTo and its derivative
//! with respect to a pose perturbation: what Levenberg-Marquardt needs, and
//! the building block of the observer's output Jacobian (thesis eqs.
//! 4.35-4.38, D.4).
//!
//! c p_j = cRo o p_j + c p_o (eq. 4.35), (u, v) = C (X/Z, Y/Z, 1) (eq. 4.36
//! with the skew of eq. 3.3).

use nalgebra::{Isometry3, Matrix2x3, Matrix3, Point3, SMatrix};

use crate::camera::{CameraIntrinsics, MIN_DEPTH_M};
use crate::geometry::skew;

/// d(u, v)/d(c p_j) at a camera-frame point, px/m; `None` unless the point
/// lies at least [`MIN_DEPTH_M`] in front of the camera.
pub fn projection_derivative(
    intrinsics: &CameraIntrinsics,
    p_c: &Point3<f64>,
) -> Option<Matrix2x3<f64>> {
    let finite = p_c.iter().all(|v| v.is_finite());
    if !finite || p_c.z < MIN_DEPTH_M {
        return None;
    }
    let inv_z = 1.0 / p_c.z;
    #[rustfmt::skip]
    let d_xy = Matrix2x3::new(
        inv_z, 0.0, -p_c.x * inv_z * inv_z,
        0.0, inv_z, -p_c.y * inv_z * inv_z,
    );
    let scale = intrinsics.matrix().fixed_view::<2, 2>(0, 0).into_owned();
    Some(scale * d_xy)
}

/// Pixel (u, v) of `o_p` seen at pose `c_t_o`, and d(u, v) with respect to
/// the pose perturbation (dp, dtheta) with p += dp, R = exp([dtheta]x) R
/// (dtheta in the camera frame): 2 x 6, px/m and px/rad.
pub fn pose_measurement(
    c_t_o: &Isometry3<f64>,
    o_p: &Point3<f64>,
    intrinsics: &CameraIntrinsics,
) -> Option<([f64; 2], SMatrix<f64, 2, 6>)> {
    let p_c = c_t_o * o_p;
    let uv = intrinsics.project(&p_c)?;
    let d_point = projection_derivative(intrinsics, &p_c)?;
    let rotated = c_t_o.rotation * o_p.coords;
    let mut d = SMatrix::<f64, 2, 6>::zeros();
    d.fixed_view_mut::<2, 3>(0, 0).copy_from(&d_point);
    let d_theta: Matrix3<f64> = -skew(&rotated);
    d.fixed_view_mut::<2, 3>(0, 3)
        .copy_from(&(d_point * d_theta));
    Some((uv, d))
}

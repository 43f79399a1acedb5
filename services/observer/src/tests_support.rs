//! Shared fixtures of the unit tests: the conrod model and image noise.

use common::camera::CameraIntrinsics;
use common::geometry::theta_r_from_rotation;
use nalgebra::{Isometry3, Point3};
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// Conrod feature points, object frame, m (thesis Table 6.4).
pub const CONROD_M: [[f64; 3]; 10] = common::thesis::CONROD_POINTS_M;

pub fn conrod_points() -> Vec<Point3<f64>> {
    CONROD_M.iter().map(|p| Point3::from(*p)).collect()
}

/// Projections of the conrod at `c_t_o` with Gaussian pixel noise of
/// `sigma_px`; a point out of the image or behind the camera is lost.
pub fn observe(
    c_t_o: &Isometry3<f64>,
    camera: &CameraIntrinsics,
    sigma_px: f64,
    rng: &mut impl Rng,
) -> Vec<Option<[f64; 2]>> {
    let noise = Normal::new(0.0, sigma_px).expect("sigma >= 0");
    conrod_points()
        .iter()
        .map(|o_p| {
            let uv = camera.project(&(c_t_o * o_p))?;
            let noisy = [uv[0] + noise.sample(rng), uv[1] + noise.sample(rng)];
            camera.visible(noisy, 0.0).then_some(noisy)
        })
        .collect()
}

/// Translation error, m, and rotation angle of the error, rad.
pub fn pose_error(estimate: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    let dp = (estimate.translation.vector - truth.translation.vector).norm();
    let angle = theta_r_from_rotation(estimate.rotation.inverse() * truth.rotation).norm();
    (dp, angle)
}

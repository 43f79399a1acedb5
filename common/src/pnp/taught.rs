//! The taught view: where the camera was when the reference image was
//! taken, recovered from the reference features alone (the controller side
//! has only the image, never the teach pose).

use nalgebra::{Isometry3, Point3};

use super::{PnpModel, PnpSettings, solve};
use crate::camera::CameraIntrinsics;

/// The taught view must explain the reference features this well, px RMS.
pub const MAX_TAUGHT_VIEW_RMS_PX: f64 = 2.0;
const PNP: PnpSettings = PnpSettings {
    max_iterations: 100,
    step_tolerance: 1e-12,
};

/// The desired camera pose in the object frame, oTc*, from the reference
/// features `desired_px` (one per model point, `None` where not taught) by
/// PnP on the object model `points_m`. `guesses` are candidate c*To (e.g.
/// the current estimate), tried besides the planar homography start.
/// Refused (with the reason) when no pose explains the features to
/// [`MAX_TAUGHT_VIEW_RMS_PX`].
pub fn taught_view(
    points_m: &[Point3<f64>],
    camera: &CameraIntrinsics,
    desired_px: &[Option<[f64; 2]>],
    guesses: &[Isometry3<f64>],
) -> Result<Isometry3<f64>, String> {
    let pnp = PnpModel::new(points_m.to_vec());
    let solution = solve(&pnp, desired_px, camera, guesses, &PNP)
        .ok_or("no pose of the object model explains the reference features (PnP failed)")?;
    if solution.rms_px > MAX_TAUGHT_VIEW_RMS_PX {
        return Err(format!(
            "the reference features fit the object model only to {:.2} px RMS (limit {MAX_TAUGHT_VIEW_RMS_PX} px): wrong model or correspondence",
            solution.rms_px
        ));
    }
    Ok(solution.c_t_o.inverse())
}

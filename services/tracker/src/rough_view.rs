//! What the controller side believes about one view of the object: the
//! MODEL camera intrinsics, the MODEL object points (thesis Table 6.4) and
//! the rough camera-from-object pose cTo (the user's ball-park object pose
//! bTo seen from the camera pose of the joint configuration the image was
//! taken at). The correspondence searches around it.

use common::camera::CameraIntrinsics;
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Point3, Vector3};

/// The model's belief of a view.
#[derive(Debug, Clone, PartialEq)]
pub struct RoughView {
    pub camera: CameraIntrinsics,
    /// Model points, object frame, m (index = model point).
    pub object_points_m: Vec<Point3<f64>>,
    /// Rough pose of the object in the camera frame.
    pub c_t_o: Isometry3<f64>,
}

impl RoughView {
    /// The view from configuration `q_rad` (camera at `e_t_c` on the flange)
    /// of the object believed at `b_t_o`.
    pub fn from_configuration(
        arm: &ArmModel,
        q_rad: &JointVector,
        e_t_c: &Isometry3<f64>,
        b_t_o: &Isometry3<f64>,
        camera: CameraIntrinsics,
        object_points_m: Vec<Point3<f64>>,
    ) -> RoughView {
        RoughView {
            camera,
            object_points_m,
            c_t_o: arm.camera_pose(q_rad, e_t_c).inverse() * b_t_o,
        }
    }

    /// Pixel predictions of every model point at the rough pose (`None`:
    /// not in front of the camera).
    pub fn predictions(&self) -> Vec<Option<[f64; 2]>> {
        project(&self.camera, &self.c_t_o, &self.object_points_m)
    }
}

/// Pixel positions of `points` (object frame) seen at `c_t_o`.
pub(crate) fn project(
    camera: &CameraIntrinsics,
    c_t_o: &Isometry3<f64>,
    points: &[Point3<f64>],
) -> Vec<Option<[f64; 2]>> {
    points
        .iter()
        .map(|p| camera.project(&(c_t_o * p)))
        .collect()
}

/// Mean of the model points, object frame (the origin for none).
pub(crate) fn centroid(points: &[Point3<f64>]) -> Point3<f64> {
    let n = points.len().max(1) as f64;
    Point3::from(points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n)
}

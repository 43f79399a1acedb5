//! The scenario's model side as every planning tool reads it: the arm, the
//! model camera and eTc, the object pose estimate and points, the taught
//! view and the start (what the controller side believes, never the truth).

use common::camera::CameraIntrinsics;
use common::config::Scenario;
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Point3};

use crate::dvc::{DvcCheck, DvcConfig, DvcError, Frustum};
use crate::ik_selection::{Roi, desired_flange_pose};
use crate::virtual_ibvs::joint_distance_rad;

#[derive(Debug, Clone)]
pub struct ModelSide {
    pub arm: ArmModel,
    pub camera: CameraIntrinsics,
    pub e_t_c: Isometry3<f64>,
    /// The object pose estimate, bTo.
    pub b_t_o: Isometry3<f64>,
    /// The taught view, oTc*.
    pub o_t_c_desired: Isometry3<f64>,
    /// The object's points in its own frame, m.
    pub object_points_m: Vec<Point3<f64>>,
    pub q_start_rad: JointVector,
}

impl ModelSide {
    /// From a loaded scenario; the error names the key.
    pub fn from_scenario(s: &Scenario) -> Result<Self, String> {
        let pose = |key: &str, spec: &common::config::PoseSpec| {
            spec.to_isometry().map_err(|e| format!("key `{key}`: {e}"))
        };
        Ok(ModelSide {
            arm: ArmModel::crs_a465(),
            camera: s.model.camera,
            e_t_c: pose("model.e_t_c", &s.model.e_t_c)?,
            b_t_o: pose("model.object_pose", &s.model.object_pose)?,
            o_t_c_desired: pose("teach.camera_in_object", &s.teach.camera_in_object)?,
            object_points_m: s
                .model
                .object_points_m
                .iter()
                .map(|p| Point3::from(*p))
                .collect(),
            q_start_rad: s.robot.q_start_rad,
        })
    }

    /// The object's points in the base frame with the object at `b_t_o`.
    pub fn points_in_base_m(&self, b_t_o: &Isometry3<f64>) -> Vec<Point3<f64>> {
        self.object_points_m.iter().map(|p| b_t_o * p).collect()
    }

    /// The DVC of the object at `b_t_o` in `roi` of the model camera, with
    /// points nearer than `near_m` counting as out of view.
    pub fn visibility_check(
        &self,
        b_t_o: &Isometry3<f64>,
        roi: &Roi,
        near_m: f64,
    ) -> Result<DvcCheck, DvcError> {
        let frustum = Frustum::new(&self.camera, roi, near_m)?;
        DvcCheck::new(
            self.arm.clone(),
            self.e_t_c,
            frustum,
            self.points_in_base_m(b_t_o),
            DvcConfig::default(),
        )
    }

    /// The in-limit IK solution nearest `near` (joint-space distance) that
    /// puts the camera at `o_t_c` from the object at `b_t_o` (eq. 5.6).
    pub fn nearest_goal(
        &self,
        b_t_o: &Isometry3<f64>,
        o_t_c: &Isometry3<f64>,
        near: &JointVector,
    ) -> Option<JointVector> {
        self.arm
            .inverse_kinematics(&desired_flange_pose(b_t_o, &o_t_c.inverse(), &self.e_t_c))
            .into_iter()
            .min_by(|a, b| joint_distance_rad(a, near).total_cmp(&joint_distance_rad(b, near)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_goal_reaches_the_taught_view() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
        let m =
            ModelSide::from_scenario(&Scenario::load(&path).expect("loads")).expect("model side");
        let q = m
            .nearest_goal(&m.b_t_o, &m.o_t_c_desired, &m.q_start_rad)
            .expect("reachable");
        let want = m.b_t_o * m.o_t_c_desired;
        let got = m.arm.camera_pose(&q, &m.e_t_c);
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-9);
        assert!(got.rotation.angle_to(&want.rotation) < 1e-9);
        assert_eq!(
            m.points_in_base_m(&Isometry3::identity()),
            m.object_points_m
        );
    }
}

//! Predicted image features of the model (eqs. 6.14, 6.15, 6.35, 6.36):
//! the model points seen from a predicted configuration, through the
//! model's eTc, bTo (rough or refreshed) and intrinsics, with d(u, v)/dq.

use common::camera::CameraIntrinsics;
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Matrix2x6, Point3};

/// The controller's model of robot, camera and object points.
#[derive(Debug, Clone)]
pub struct PredictionModel {
    pub arm: ArmModel,
    pub camera: CameraIntrinsics,
    /// Hand-measured camera pose in the flange frame.
    pub e_t_c: Isometry3<f64>,
    /// Object model points oP_j in the object frame, m (eq. 6.9).
    pub object_points_m: Vec<Point3<f64>>,
}

/// Stacked features p(q) (eq. 6.15) and their joint Jacobians.
#[derive(Debug, Clone)]
pub struct FeatureJacobians {
    pub uv_px: Vec<[f64; 2]>,
    /// d(u_j, v_j)/dq, px/rad.
    pub d_uv_dq: Vec<Matrix2x6<f64>>,
}

impl PredictionModel {
    /// Number of model points n.
    pub fn len(&self) -> usize {
        self.object_points_m.len()
    }

    /// True without model points.
    pub fn is_empty(&self) -> bool {
        self.object_points_m.is_empty()
    }

    /// p(q): every model point's pixel position, or `None` if one is not in
    /// front of the camera.
    pub fn features(&self, q: &JointVector, b_t_o: &Isometry3<f64>) -> Option<Vec<[f64; 2]>> {
        let c_t_o = self.arm.camera_pose(q, &self.e_t_c).inverse() * b_t_o;
        self.object_points_m
            .iter()
            .map(|o_p| self.camera.project(&(c_t_o * o_p)))
            .collect()
    }

    /// p(q) and d p / d q (image Jacobian x robot Jacobian), `None` if a
    /// point is not in front of the camera.
    pub fn features_and_jacobians(
        &self,
        q: &JointVector,
        b_t_o: &Isometry3<f64>,
    ) -> Option<FeatureJacobians> {
        let (uv_px, d_uv_dq) = self
            .camera
            .pixel_jacobians(&self.arm, q, &self.e_t_c, b_t_o, &self.object_points_m)
            .into_iter()
            .collect::<Option<Vec<_>>>()?
            .into_iter()
            .unzip();
        Some(FeatureJacobians { uv_px, d_uv_dq })
    }
}

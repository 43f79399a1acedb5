//! Predicted image features of the model (eqs. 6.14, 6.15, 6.35, 6.36):
//! the model points seen from a predicted configuration, through the
//! model's eTc, bTo (rough or refreshed) and intrinsics, with d(u, v)/dq.

use common::camera::CameraIntrinsics;
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Matrix2x6, Matrix6, Point3, Vector3};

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
    /// point is not in front of the camera. The same as
    /// `CameraIntrinsics::pixel_jacobians`, but from one forward-kinematics
    /// pass: that one runs the DH chain three times (camera pose, flange
    /// pose, base Jacobian), which was most of the linearisation time.
    pub fn features_and_jacobians(
        &self,
        q: &JointVector,
        b_t_o: &Isometry3<f64>,
    ) -> Option<FeatureJacobians> {
        let frames = self.arm.link_frames(q);
        let b_t_c = frames[6] * self.e_t_c;
        let c_r_b = b_t_c.rotation.inverse().to_rotation_matrix();
        let p_c = b_t_c.translation.vector;
        // Joint r turns about z of DH frame r: the camera origin moves with
        // z x (p_c - p_r), the camera turns with z; both in camera coordinates.
        let mut j_camera = Matrix6::zeros();
        for (r, frame) in frames.iter().take(6).enumerate() {
            let z = frame.rotation * Vector3::z();
            let v = c_r_b * z.cross(&(p_c - frame.translation.vector));
            j_camera.fixed_view_mut::<3, 1>(0, r).copy_from(&v);
            j_camera
                .fixed_view_mut::<3, 1>(3, r)
                .copy_from(&(c_r_b * z));
        }
        let c_t_o = b_t_c.inverse() * b_t_o;
        let (uv_px, d_uv_dq) = self
            .object_points_m
            .iter()
            .map(|o_p| {
                let p = c_t_o * o_p;
                let uv = self.camera.project(&p)?;
                Some((uv, self.camera.pixel_interaction_matrix(&p)? * j_camera))
            })
            .collect::<Option<Vec<_>>>()?
            .into_iter()
            .unzip();
        Some(FeatureJacobians { uv_px, d_uv_dq })
    }
}

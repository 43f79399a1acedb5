//! Shared fixtures: the conrod scene of config/conrod.toml (model side) and
//! collision models with and without obstacles.

mod classification;
mod selection;
mod visibility;

use super::*;
use common::camera::CameraIntrinsics;
use common::config::{CollisionConfig, Scenario};
use common::geometry::theta_r_from_rotation;
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Point3};
use std::path::Path;

pub(super) fn conrod() -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
    Scenario::load(&file).expect("config/conrod.toml loads")
}

/// The robot parts without obstacles: d(q) is infinite, every in-limit
/// solution is feasible.
pub(super) fn free_space() -> CollisionModel {
    let cfg = CollisionConfig {
        obstacles: Vec::new(),
        ..CollisionConfig::default()
    };
    CollisionModel::new(&cfg).expect("default parts build")
}

/// Owns what a [`Scene`] borrows.
pub(super) struct Fixture {
    pub arm: ArmModel,
    pub camera: CameraIntrinsics,
    pub e_t_c: Isometry3<f64>,
    pub b_t_o: Isometry3<f64>,
    pub points: Vec<Point3<f64>>,
    pub q_start: JointVector,
}

impl Fixture {
    /// The controller's beliefs in config/conrod.toml: eTc, the rough bTo,
    /// the Table 6.4 points, Table 6.1 intrinsics and the bird's-eye start.
    pub fn conrod() -> Self {
        let s = conrod();
        Self {
            arm: ArmModel::crs_a465(),
            camera: s.model.camera,
            e_t_c: s.model.e_t_c.to_isometry().expect("eTc parses"),
            b_t_o: s.model.object_pose.to_isometry().expect("bTo parses"),
            points: s
                .model
                .object_points_m
                .iter()
                .map(|p| (*p).into())
                .collect(),
            q_start: s.robot.q_start_rad,
        }
    }

    pub fn scene(&self) -> Scene<'_> {
        Scene {
            arm: &self.arm,
            camera: &self.camera,
            e_t_c: &self.e_t_c,
            b_t_o: &self.b_t_o,
            o_points_m: &self.points,
        }
    }

    /// cTo that the camera sees at q: a desired pose reached by q.
    pub fn c_t_o_at(&self, q: &JointVector) -> Isometry3<f64> {
        self.arm.camera_pose(q, &self.e_t_c).inverse() * self.b_t_o
    }
}

/// Coarse uniform sampling for tests about classification only.
pub(super) fn coarse() -> SelectionOptions {
    SelectionOptions {
        initial_samples: 9,
        max_step_px: f64::INFINITY,
        max_samples: 9,
        ..SelectionOptions::default()
    }
}

/// (position error m, rotation error rad) between two poses.
pub(super) fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let position = (a.translation.vector - b.translation.vector).norm();
    let rotation = theta_r_from_rotation(a.rotation.inverse() * b.rotation).norm();
    (position, rotation)
}

pub(super) fn max_abs_difference(a: &JointVector, b: &JointVector) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

pub(super) fn visibility(c: &IkCandidate) -> &Visibility {
    c.visibility.as_ref().expect("candidate was traced")
}

//! The conrod scenario (config/conrod.toml, controller-side model) as the
//! DVC tests see it, and helpers to place points in view.

use std::path::Path;

use common::camera::CameraIntrinsics;
use common::config::Scenario;
use common::msg::Joints;
use common::robot::{ArmModel, JointLimits};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use rand::Rng;
use rand::rngs::StdRng;

use super::oracle::Oracle;
use crate::dvc::{DvcCheck, DvcConfig, Frustum, Roi, obb_corners_m};

/// Near plane of the scene tests, m.
pub const Z_MIN_M: f64 = 0.05;

pub struct Scene {
    pub arm: ArmModel,
    pub camera: CameraIntrinsics,
    pub e_t_c: Isometry3<f64>,
    pub roi: Roi,
    pub z_min_m: f64,
    pub q_start: Joints,
    /// Table 6.4 features at the rough object pose, base frame.
    pub features_b_m: Vec<Point3<f64>>,
    /// Corners of an OBB around the features (1 cm padding), base frame.
    pub obb_b_m: [Point3<f64>; 8],
}

pub fn conrod() -> Scene {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
    let s = Scenario::load(&file).expect("config/conrod.toml loads");
    let limits = JointLimits {
        q_min_rad: s.robot.q_min_rad,
        q_max_rad: s.robot.q_max_rad,
    };
    let arm = ArmModel::new(*ArmModel::crs_a465().dh(), limits).expect("A465 structure");
    let b_t_o = s.model.object_pose.to_isometry().expect("object pose");
    let o_points: Vec<Point3<f64>> = s
        .model
        .object_points_m
        .iter()
        .map(|p| (*p).into())
        .collect();
    let (mut lo, mut hi) = (o_points[0].coords, o_points[0].coords);
    for p in &o_points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    let centre = Translation3::from(0.5 * (lo + hi));
    let half = 0.5 * (hi - lo) + Vector3::repeat(0.01);
    Scene {
        arm,
        camera: s.model.camera,
        e_t_c: s.model.e_t_c.to_isometry().expect("eTc"),
        roi: Roi::from_image(&s.model.camera, s.model.mpc.fov_margin_px).expect("valid ROI"),
        z_min_m: Z_MIN_M,
        q_start: s.robot.q_start_rad,
        features_b_m: o_points.iter().map(|p| b_t_o * p).collect(),
        obb_b_m: obb_corners_m(&(b_t_o * centre), &half),
    }
}

impl Scene {
    pub fn frustum(&self) -> Frustum {
        Frustum::new(&self.camera, &self.roi, self.z_min_m).expect("valid frustum")
    }

    /// Features and OBB corners.
    pub fn conrod_points(&self) -> Vec<Point3<f64>> {
        let mut points = self.features_b_m.clone();
        points.extend(self.obb_b_m);
        points
    }

    pub fn check(&self, points: Vec<Point3<f64>>) -> DvcCheck {
        self.check_with(points, DvcConfig::default())
    }

    pub fn check_with(&self, points: Vec<Point3<f64>>, config: DvcConfig) -> DvcCheck {
        DvcCheck::new(self.arm.clone(), self.e_t_c, self.frustum(), points, config)
            .expect("valid check")
    }

    pub fn oracle<'a>(&'a self, points: &'a [Point3<f64>]) -> Oracle<'a> {
        Oracle::new(self, points)
    }

    /// The base point seen at pixel `uv` and depth `z_m` from q.
    pub fn point_at_pixel(&self, q: &Joints, uv: [f64; 2], z_m: f64) -> Point3<f64> {
        let [x, y] = self.camera.normalized_from_pixel(uv);
        self.arm.camera_pose(q, &self.e_t_c) * Point3::new(x * z_m, y * z_m, z_m)
    }

    /// `n` points in view from q: random pixels at least `inset_px` inside
    /// the ROI, depths in `depth_m`.
    pub fn random_points_in_view(
        &self,
        rng: &mut StdRng,
        q: &Joints,
        n: usize,
        inset_px: f64,
        depth_m: std::ops::Range<f64>,
    ) -> Vec<Point3<f64>> {
        let r = &self.roi;
        (0..n)
            .map(|_| {
                let uv = [
                    rng.random_range(r.u_min_px + inset_px..r.u_max_px - inset_px),
                    rng.random_range(r.v_min_px + inset_px..r.v_max_px - inset_px),
                ];
                self.point_at_pixel(q, uv, rng.random_range(depth_m.clone()))
            })
            .collect()
    }
}

pub fn lerp(a: &Joints, b: &Joints, t: f64) -> Joints {
    std::array::from_fn(|j| a[j] + t * (b[j] - a[j]))
}

/// qa + scale e_joint.
pub fn moved(qa: &Joints, joint: usize, delta_rad: f64) -> Joints {
    let mut q = *qa;
    q[joint] += delta_rad;
    q
}

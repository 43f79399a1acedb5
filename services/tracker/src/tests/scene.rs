//! The conrod scenario (config/conrod.toml) as the simulated camera renders
//! it (`sim::render`): the images the teach step and the first frame see,
//! their detections, and the true projection of every model point.

use std::path::Path;

use common::config::Scenario;
use common::geometry::{rx, ry, rz, txyz};
use common::msg::Joints;
use common::robot::ArmModel;
use nalgebra::{Isometry3, Point3};
use sim::render::Renderer;

use crate::detect::detect;
use crate::image::ImageView;
use crate::rough_view::RoughView;

/// A scenario of the workspace's config directory.
pub fn scenario(file: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config")
        .join(file);
    Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// `b_t_o` moved in its own frame by Txyz(xyz_m) Rz(a) Ry(b) Rx(c) (angles in
/// deg): the perturbation of thesis 6.7.4.
pub fn perturbed(b_t_o: &Isometry3<f64>, xyz_m: [f64; 3], zyx_deg: [f64; 3]) -> Isometry3<f64> {
    let [a, b, c] = zyx_deg.map(f64::to_radians);
    b_t_o * txyz(xyz_m[0], xyz_m[1], xyz_m[2]) * rz(a) * ry(b) * rx(c)
}

/// One rendered view: what the tracker detected, and where each model point
/// truly is.
pub struct Shot {
    pub q: Joints,
    pub detections: Vec<[f64; 2]>,
    /// True projection of every object point (`None`: behind the camera).
    pub truth_px: Vec<Option<[f64; 2]>>,
}

impl Shot {
    /// Model points whose match is not the blob of their true projection,
    /// and visible ones left unmatched.
    pub fn wrong(&self, matches: &[Option<usize>]) -> Vec<usize> {
        let inside = |p: [f64; 2]| p[0] > 15.0 && p[0] < 1008.0 && p[1] > 15.0 && p[1] < 752.0;
        (0..self.truth_px.len())
            .filter(
                |&i| match (matches.get(i).copied().flatten(), self.truth_px[i]) {
                    (Some(j), Some(t)) => {
                        let d = self.detections[j];
                        (d[0] - t[0]).hypot(d[1] - t[1]) > 1.5
                    }
                    (None, Some(t)) => inside(t),
                    (Some(_), None) => true,
                    (None, None) => false,
                },
            )
            .collect()
    }
}

/// The scenario's truth and model, and the simulated camera.
pub struct Scene {
    pub scenario: Scenario,
    pub arm: ArmModel,
    pub true_e_t_c: Isometry3<f64>,
    pub true_b_t_o: Isometry3<f64>,
    pub true_points: Vec<Point3<f64>>,
    pub model_points: Vec<Point3<f64>>,
    renderer: Renderer,
    pixels: Vec<u8>,
}

impl Scene {
    pub fn conrod() -> Scene {
        Scene::of(scenario("conrod.toml"))
    }

    pub fn of(scenario: Scenario) -> Scene {
        let pts = |v: &[[f64; 3]]| v.iter().map(|p| Point3::from(*p)).collect();
        let t = &scenario.truth;
        let renderer = Renderer::new(&t.camera, &t.render).expect("renderer");
        Scene {
            arm: ArmModel::crs_a465(),
            true_e_t_c: t.e_t_c.to_isometry().expect("pose"),
            true_b_t_o: t.object_pose.to_isometry().expect("pose"),
            true_points: pts(&t.object_points_m),
            model_points: pts(&scenario.model.object_points_m),
            pixels: vec![0; renderer.frame_len_px()],
            renderer,
            scenario,
        }
    }

    /// The model's rough pose of the object.
    pub fn model_b_t_o(&self) -> Isometry3<f64> {
        self.scenario.model.object_pose.to_isometry().expect("pose")
    }

    /// The teach view of the object at `b_t_o` (the [teach] camera pose
    /// relative to it, by the IK solution nearest the start, as the camera
    /// process renders it).
    pub fn teach_q(&self, b_t_o: &Isometry3<f64>) -> Joints {
        let o_t_c = self
            .scenario
            .teach
            .camera_in_object
            .to_isometry()
            .expect("pose");
        let b_t_e = b_t_o * o_t_c * self.true_e_t_c.inverse();
        let start = self.scenario.robot.q_start_rad;
        let far = |q: &Joints| (0..6).map(|j| (q[j] - start[j]).abs()).fold(0.0, f64::max);
        self.arm
            .inverse_kinematics(&b_t_e)
            .into_iter()
            .min_by(|a, b| far(a).total_cmp(&far(b)))
            .expect("teach view in reach")
    }

    /// Renders the object at `b_t_o` with `points` (object frame) from `q`
    /// and detects its blobs with the scenario's tracker configuration.
    pub fn shoot_points(
        &mut self,
        q: Joints,
        b_t_o: &Isometry3<f64>,
        points: &[Point3<f64>],
    ) -> Shot {
        let b_t_c = self.arm.camera_pose(&q, &self.true_e_t_c);
        self.renderer
            .render(&b_t_c, b_t_o, points, &mut self.pixels)
            .expect("render");
        let camera = self.scenario.truth.camera;
        let view = ImageView::new(
            camera.width_px as usize,
            camera.height_px as usize,
            &self.pixels,
        )
        .expect("view");
        let detections = detect(&view, &self.scenario.model.tracker)
            .iter()
            .map(|d| d.uv_px)
            .collect();
        Shot {
            q,
            detections,
            truth_px: self.true_px(&q, b_t_o, points),
        }
    }

    /// True projections of `points` of the object at `b_t_o` seen from `q`.
    pub fn true_px(
        &self,
        q: &Joints,
        b_t_o: &Isometry3<f64>,
        points: &[Point3<f64>],
    ) -> Vec<Option<[f64; 2]>> {
        let c_t_o = self.arm.camera_pose(q, &self.true_e_t_c).inverse() * b_t_o;
        let camera = self.scenario.truth.camera;
        points
            .iter()
            .map(|p| camera.project(&(c_t_o * p)))
            .collect()
    }

    /// The image of the last shot.
    pub fn last_frame(&self) -> &[u8] {
        &self.pixels
    }

    /// The conrod at `b_t_o` seen from `q`.
    pub fn shoot(&mut self, q: Joints, b_t_o: &Isometry3<f64>) -> Shot {
        let points = self.true_points.clone();
        self.shoot_points(q, b_t_o, &points)
    }

    /// What the model believes of the view from `q` with the object at
    /// `rough_b_t_o`, for `points` (object frame).
    pub fn rough_points(
        &self,
        q: &Joints,
        rough_b_t_o: &Isometry3<f64>,
        points: &[Point3<f64>],
    ) -> RoughView {
        let m = &self.scenario.model;
        RoughView::from_configuration(
            &self.arm,
            q,
            &m.e_t_c.to_isometry().expect("pose"),
            rough_b_t_o,
            m.camera,
            points.to_vec(),
        )
    }

    /// ... for the conrod model.
    pub fn rough(&self, q: &Joints, rough_b_t_o: &Isometry3<f64>) -> RoughView {
        self.rough_points(q, rough_b_t_o, &self.model_points)
    }
}

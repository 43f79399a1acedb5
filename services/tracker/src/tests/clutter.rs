//! The tracker on frames of config/conrod-cluttered.toml as the simulated
//! camera renders them (`sim::render` with solids, distractors and lighting
//! drift): distractors are never features, hidden and occluded features are
//! reported lost (not snapped to another blob) and come back, and a +-30 %
//! lighting gain loses nothing.

use common::config::Scenario;
use common::msg::Joints;
use common::robot::ArmModel;
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use sim::render::{FeatureVisibility, FrameInput, Renderer, Scene, SolidBox, SpotDisc};

use super::scene::scenario;
use crate::image::ImageView;
use crate::rough_view::RoughView;
use crate::tracker::{TrackedFeature, Tracker};

/// A valid feature is at most this far from its true projection, px.
const MAX_ERROR_PX: f64 = 1.0;

struct Cluttered {
    scenario: Scenario,
    arm: ArmModel,
    e_t_c: Isometry3<f64>,
    b_t_o: Isometry3<f64>,
    points: Vec<Point3<f64>>,
    scene: Scene,
    renderer: Renderer,
    pixels: Vec<u8>,
}

/// One rendered frame: true projections and what the renderer drew.
struct Truth {
    px: Vec<Option<[f64; 2]>>,
    visibility: Vec<FeatureVisibility>,
}

impl Cluttered {
    fn new() -> Cluttered {
        let scenario = scenario("conrod-cluttered.toml");
        let t = &scenario.truth;
        let collision = t.collision.as_ref().unwrap_or(&scenario.model.collision);
        let scene = Scene::from_collision(collision, &t.render).expect("scene");
        let renderer = Renderer::with_scene(&t.camera, &t.render, scene.clone()).expect("renderer");
        Cluttered {
            arm: ArmModel::crs_a465(),
            e_t_c: t.e_t_c.to_isometry().expect("pose"),
            b_t_o: t.object_pose.to_isometry().expect("pose"),
            points: t.object_points_m.iter().map(|p| Point3::from(*p)).collect(),
            pixels: vec![0; renderer.frame_len_px()],
            scene,
            renderer,
            scenario,
        }
    }

    fn start_q(&self) -> Joints {
        self.scenario.robot.q_start_rad
    }

    fn shoot(&mut self, q: &Joints, time_s: f64, hidden: &[bool]) -> Truth {
        let b_t_c = self.arm.camera_pose(q, &self.e_t_c);
        let frame = FrameInput {
            b_t_c: &b_t_c,
            b_t_o: &self.b_t_o,
            object_points_o: &self.points,
            hidden,
            time_s,
        };
        self.renderer
            .render_frame(&frame, &mut self.pixels)
            .expect("render");
        let c_t_o = b_t_c.inverse() * self.b_t_o;
        Truth {
            px: self
                .points
                .iter()
                .map(|p| self.scenario.truth.camera.project(&(c_t_o * p)))
                .collect(),
            visibility: self.renderer.visibility().to_vec(),
        }
    }

    fn view(&self) -> ImageView<'_> {
        let c = &self.scenario.truth.camera;
        ImageView::new(c.width_px as usize, c.height_px as usize, &self.pixels).expect("view")
    }

    fn rough(&self, q: &Joints) -> RoughView {
        let m = &self.scenario.model;
        let points = m.object_points_m.iter().map(|p| Point3::from(*p)).collect();
        let b_t_o = m.object_pose.to_isometry().expect("pose");
        let e_t_c = m.e_t_c.to_isometry().expect("pose");
        RoughView::from_configuration(&self.arm, q, &e_t_c, &b_t_o, m.camera, points)
    }

    fn start(&mut self, time_s: f64) -> Tracker {
        let q = self.start_q();
        let truth = self.shoot(&q, time_s, &[]);
        let rough = self.rough(&q);
        let tracker = Tracker::start_from_model(&self.view(), &self.scenario.model.tracker, &rough)
            .unwrap_or_else(|e| panic!("t = {time_s} s: {e}"));
        check(
            tracker.features(),
            &truth,
            &[],
            &format!("start at {time_s} s"),
        );
        assert!(
            tracker.features().iter().all(|f| f.valid),
            "start at {time_s} s"
        );
        tracker
    }
}

/// Every valid feature is its own disc; hidden and occluded ones are not
/// valid.
fn check(features: &[TrackedFeature], truth: &Truth, hidden: &[bool], label: &str) {
    for (i, f) in features.iter().enumerate() {
        let shown = truth.visibility[i] == FeatureVisibility::Visible;
        if hidden.get(i).copied().unwrap_or(false)
            || truth.visibility[i] == FeatureVisibility::Occluded
        {
            assert!(!f.valid, "{label}: feature {i} is not drawn, yet {f:?}");
        }
        if f.valid {
            let t = truth.px[i].expect("in front");
            let error = (f.uv_px[0] - t[0]).hypot(f.uv_px[1] - t[1]);
            assert!(
                shown && error < MAX_ERROR_PX,
                "{label}: feature {i} {error:.2} px off: {f:?}"
            );
        }
    }
}

#[test]
fn distractors_never_become_features_at_any_lighting() {
    let mut c = Cluttered::new();
    // g = 1, 1.3 and 0.7 (quarter and three-quarter periods of 10 s).
    for time_s in [0.0, 2.5, 7.5] {
        c.start(time_s);
    }
    // The challenge is real: the frame holds more feature-like blobs than
    // features.
    let detections = crate::detect::detect(&c.view(), &c.scenario.model.tracker);
    assert!(
        detections.len() > c.points.len() + 2,
        "{} blobs",
        detections.len()
    );
}

/// Joint path of frame k: from the start toward the first demo waypoint.
fn path(c: &Cluttered, k: usize, frames: usize) -> Joints {
    let (a, b) = (c.start_q(), c.scenario.demo.waypoints[0].q_rad);
    let s = k as f64 / frames as f64;
    std::array::from_fn(|j| a[j] + s * (b[j] - a[j]))
}

#[test]
fn hidden_features_are_lost_not_replaced_by_a_distractor_and_come_back() {
    let mut c = Cluttered::new();
    // A distractor 10 mm (2.5 disc radii) beside feature 9, beyond the
    // conrod's small end, in the plane of its features.
    let x_b = c.b_t_o.rotation * Vector3::x();
    let beside = c.b_t_o * c.points[9] - 0.010 * x_b;
    let mut scene = c.scene.clone();
    scene.distractors.push(SpotDisc {
        b_t_disc: Isometry3::from_parts(Translation3::from(beside.coords), c.b_t_o.rotation),
        radius_m: 0.004,
        grey: 230.0,
    });
    c.renderer.set_scene(scene);
    let mut tracker = c.start(0.0);
    let frames = 60;
    let mut losses = 0;
    let mut previous: Vec<bool> = tracker.features().iter().map(|f| f.valid).collect();
    for k in 1..=frames {
        let hide =
            |i: usize| (i == 9 && (15..25).contains(&k)) || (i == 2 && (35..45).contains(&k));
        let hidden: Vec<bool> = (0..c.points.len()).map(hide).collect();
        // A whole drift period (g from 1 up to 1.3, down to 0.7) in 2 s.
        let truth = c.shoot(
            &path(&c, k, frames),
            k as f64 * 10.0 / frames as f64,
            &hidden,
        );
        tracker.track(&c.view(), &[]);
        check(tracker.features(), &truth, &hidden, &format!("frame {k}"));
        for (i, f) in tracker.features().iter().enumerate() {
            losses += usize::from(previous[i] && !f.valid);
            previous[i] = f.valid;
            // Back within three frames of reappearing.
            let settled = (1..=3).all(|back| k < back || !hide_at(i, k - back));
            if !hide(i) && settled {
                assert!(f.valid, "frame {k}: feature {i} not back: {f:?}");
            }
        }
    }
    assert_eq!(losses, 2);
    assert_eq!(tracker.loss_events(), 2);
}

fn hide_at(i: usize, k: usize) -> bool {
    (i == 9 && (15..25).contains(&k)) || (i == 2 && (35..45).contains(&k))
}

#[test]
fn a_plate_sliding_over_the_conrod_hides_features_and_they_come_back() {
    let mut c = Cluttered::new();
    let mut tracker = c.start(0.0);
    let q = c.start_q();
    let y_b = c.b_t_o.rotation * Vector3::y();
    let over = c.b_t_o * Point3::new(0.06, 0.0, 0.03);
    let mut occluded_frames = 0;
    for k in 1..=45 {
        // A 3 x 1.6 cm plate 3 cm above the big end, crossing it along the
        // object's y at 2 mm per frame, then gone.
        let offset_m = -0.05 + 0.002 * k as f64;
        let mut scene = c.scene.clone();
        if k <= 40 {
            scene.obstacles.push(SolidBox {
                name: "plate".into(),
                pose: Isometry3::from_parts(
                    Translation3::from(over.coords + offset_m * y_b),
                    c.b_t_o.rotation,
                ),
                half_extents_m: Vector3::new(0.015, 0.008, 0.001),
                grey: 120.0,
            });
        }
        c.renderer.set_scene(scene);
        let truth = c.shoot(&q, 0.0, &[]);
        occluded_frames += truth
            .visibility
            .iter()
            .filter(|v| **v == FeatureVisibility::Occluded)
            .count();
        tracker.track(&c.view(), &[]);
        check(tracker.features(), &truth, &[], &format!("frame {k}"));
    }
    assert!(occluded_frames > 20, "{occluded_frames}");
    assert!(
        tracker.features().iter().all(|f| f.valid),
        "{:?}",
        tracker.features()
    );
}

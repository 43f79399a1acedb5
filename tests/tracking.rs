//! The tracker on frames of the real renderer, from a moving arm: accuracy
//! against the true projections, flagging and re-acquiring features that
//! leave the frame, and the correspondence of the conrod's first view.

use cavs_tests::config;
use common::config::Scenario;
use common::msg::Joints;
use common::robot::ArmModel;
use nalgebra::{Isometry3, Point3};
use sim::render::Renderer;
use tracker::{ImageView, Tracker};

const FRAME_S: f64 = 1.0 / 30.0;

/// Per frame, per feature: (true projection, tracked position when valid).
type Frames = Vec<Vec<(Option<[f64; 2]>, Option<[f64; 2]>)>>;

struct Scene {
    scenario: Scenario,
    arm: ArmModel,
    true_e_t_c: Isometry3<f64>,
    true_b_t_o: Isometry3<f64>,
    true_points: Vec<Point3<f64>>,
    model_e_t_c: Isometry3<f64>,
    model_points: Vec<Point3<f64>>,
}

impl Scene {
    fn new(noise_sigma_grey: f64) -> Scene {
        let mut scenario = Scenario::load(&config("conrod.toml")).expect("conrod");
        scenario.truth.render.noise_sigma_grey = noise_sigma_grey;
        let pts = |v: &[[f64; 3]]| v.iter().map(|p| Point3::from(*p)).collect();
        Scene {
            arm: ArmModel::crs_a465(),
            true_e_t_c: scenario.truth.e_t_c.to_isometry().expect("pose"),
            true_b_t_o: scenario.truth.object_pose.to_isometry().expect("pose"),
            true_points: pts(&scenario.truth.object_points_m),
            model_e_t_c: scenario.model.e_t_c.to_isometry().expect("pose"),
            model_points: pts(&scenario.model.object_points_m),
            scenario,
        }
    }

    /// True pixel positions of the features at `q` (None: behind the camera).
    fn truth(&self, q: &Joints) -> Vec<Option<[f64; 2]>> {
        let c_t_o = self.arm.camera_pose(q, &self.true_e_t_c).inverse() * self.true_b_t_o;
        self.true_points
            .iter()
            .map(|p| self.scenario.truth.camera.project(&(c_t_o * p)))
            .collect()
    }

    /// What the controller side predicts with the model camera and `b_t_o`.
    fn predict(&self, q: &Joints, b_t_o: &Isometry3<f64>) -> Vec<Option<[f64; 2]>> {
        let c_t_o = self.arm.camera_pose(q, &self.model_e_t_c).inverse() * b_t_o;
        self.model_points
            .iter()
            .map(|p| self.scenario.model.camera.project(&(c_t_o * p)))
            .collect()
    }
}

/// Whether a whole disc around `uv` is inside the frame.
fn fully_inside(uv: &[f64; 2], margin_px: f64) -> bool {
    uv[0] >= margin_px
        && uv[0] <= 1023.0 - margin_px
        && uv[1] >= margin_px
        && uv[1] <= 767.0 - margin_px
}

/// Tracks a rendered sequence; returns per-frame (truth, tracked) pairs.
fn run_sequence(scene: &Scene, q_at: impl Fn(f64) -> Joints, frames: usize) -> Frames {
    let r = &scene.scenario.truth;
    let mut renderer = Renderer::new(&r.camera, &r.render).expect("renderer");
    let mut pixels = vec![0u8; 1024 * 768];
    let mut tracker: Option<Tracker> = None;
    let mut out = Vec::new();
    for k in 0..frames {
        let q = q_at(k as f64 * FRAME_S);
        let b_t_c = scene.arm.camera_pose(&q, &scene.true_e_t_c);
        renderer
            .render(&b_t_c, &scene.true_b_t_o, &scene.true_points, &mut pixels)
            .expect("render");
        let view = ImageView::new(1024, 768, &pixels).expect("view");
        let predictions = scene.predict(&q, &scene.true_b_t_o);
        let features = match &mut tracker {
            Some(t) => t.track(&view, &predictions).to_vec(),
            None => tracker
                .insert(
                    Tracker::start(&view, &scene.scenario.model.tracker, &predictions)
                        .expect("start"),
                )
                .features()
                .to_vec(),
        };
        let truth = scene.truth(&q);
        out.push(
            features
                .iter()
                .map(|f| (truth[f.model_index], f.valid.then_some(f.uv_px)))
                .collect(),
        );
    }
    out
}

fn rms_error(frames: &Frames) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0);
    for (truth, tracked) in frames.iter().flatten() {
        if let (Some(t), Some(m)) = (truth, tracked) {
            sum += (t[0] - m[0]).powi(2) + (t[1] - m[1]).powi(2);
            n += 1;
        }
    }
    ((sum / n.max(1) as f64).sqrt(), n)
}

/// Every joint oscillating at the scenario's (scaled) velocity limit.
fn at_velocity_limits(scene: &Scene) -> impl Fn(f64) -> Joints + '_ {
    let q0 = scene.scenario.robot.q_start_rad;
    let qd = scene.scenario.robot.scaled_qd_max_rad_s();
    move |t| {
        std::array::from_fn(|j| {
            let w = 2.0 * std::f64::consts::PI / (2.0 + 0.5 * j as f64);
            q0[j] + qd[j] / w * (w * t).sin()
        })
    }
}

#[test]
fn tracked_centroids_match_the_true_projections_at_the_velocity_limits() {
    for (sigma, bound) in [(0.0, 0.15), (2.0, 0.5)] {
        let scene = Scene::new(sigma);
        let frames = run_sequence(&scene, at_velocity_limits(&scene), 150);
        let (rms, n) = rms_error(&frames);
        println!("noise sigma {sigma} grey: RMS {rms:.4} px over {n} feature observations");
        assert!(n >= 10 * 150 * 99 / 100, "features lost: {n} observations");
        assert!(
            rms <= bound,
            "RMS {rms} px above {bound} px at sigma {sigma}"
        );
    }
}

#[test]
fn a_feature_leaving_the_frame_is_invalid_and_is_tracked_again_within_3_frames() {
    let scene = Scene::new(2.0);
    let q0 = scene.scenario.robot.q_start_rad;
    // Pan the camera with the base joint so the pattern leaves the frame
    // sideways and comes back (about 17 px per frame at the fastest).
    let pan = move |t: f64| {
        let mut q = q0;
        q[0] += 0.4 * (2.0 * std::f64::consts::PI * t / 6.0).sin();
        q
    };
    let frames = run_sequence(&scene, pan, 180);
    let margin = 40.0;
    let (mut exits, mut reentries) = (0, 0);
    for i in 0..10 {
        let mut outside_since: Option<usize> = None;
        let mut reentered_at: Option<usize> = None;
        for (k, frame) in frames.iter().enumerate() {
            let (truth, tracked) = frame[i];
            let inside = truth.is_some_and(|t| fully_inside(&t, margin));
            let gone =
                truth.is_none_or(|t| t[0] < 0.0 || t[0] > 1023.0 || t[1] < 0.0 || t[1] > 767.0);
            if gone {
                assert!(
                    tracked.is_none(),
                    "feature {i} valid while outside the frame at frame {k}"
                );
                if outside_since.is_none() {
                    exits += 1;
                }
                outside_since = Some(k);
                reentered_at = None;
            } else if inside && outside_since.is_some() {
                let at = *reentered_at.get_or_insert(k);
                if tracked.is_some() {
                    assert!(
                        k - at <= 3,
                        "feature {i} re-acquired {} frames after re-entering",
                        k - at
                    );
                    reentries += 1;
                    outside_since = None;
                    reentered_at = None;
                } else {
                    assert!(
                        k - at <= 3,
                        "feature {i} not re-acquired within 3 frames of re-entering (frame {at})"
                    );
                }
            }
        }
    }
    println!("{exits} exits, {reentries} re-acquisitions");
    assert!(
        exits >= 5 && reentries >= 5,
        "the pan did not take features out and back in ({exits} exits, {reentries} re-entries)"
    );
}

#[test]
fn conrod_first_view_gets_every_true_model_index_from_the_rough_pose() {
    let scene = Scene::new(2.0);
    let q0 = scene.scenario.robot.q_start_rad;
    let r = &scene.scenario.truth;
    let mut renderer = Renderer::new(&r.camera, &r.render).expect("renderer");
    let mut pixels = vec![0u8; 1024 * 768];
    let b_t_c = scene.arm.camera_pose(&q0, &scene.true_e_t_c);
    renderer
        .render(&b_t_c, &scene.true_b_t_o, &scene.true_points, &mut pixels)
        .expect("render");
    let view = ImageView::new(1024, 768, &pixels).expect("view");
    let rough = scene
        .scenario
        .model
        .object_pose
        .to_isometry()
        .expect("pose");
    let tracker = Tracker::start(
        &view,
        &scene.scenario.model.tracker,
        &scene.predict(&q0, &rough),
    )
    .expect("correspondence");
    let truth = scene.truth(&q0);
    for f in tracker.features() {
        let t = truth[f.model_index].expect("visible");
        assert!(f.valid, "feature {} not found", f.model_index);
        let d = ((f.uv_px[0] - t[0]).powi(2) + (f.uv_px[1] - t[1]).powi(2)).sqrt();
        assert!(
            d < 1.0,
            "model point {} matched a blob {d:.1} px from its true image",
            f.model_index
        );
    }
}

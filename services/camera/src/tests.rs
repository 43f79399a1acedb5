//! Tests of the camera's pure parts, and of the pipeline they feed: the
//! interpolated joint state, the true camera pose and the renderer together.

use std::path::Path;

use common::config::Scenario;
use common::msg::Joints;
use common::robot::ArmModel;
use nalgebra::Point3;
use sim::render::Renderer;

use super::*;

const MS: u64 = 1_000_000;

fn close(a: &Joints, b: &Joints, tolerance: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tolerance)
}

/// Samples of q(t) = sum_k c_k t^k per joint (t in s from 0) every 1 ms.
fn sampled(
    coefficients: &[[f64; 4]; 6],
    first_ns: u64,
    count: u64,
    step_ns: u64,
) -> ExposureInterpolator {
    let mut history = ExposureInterpolator::new();
    for i in 0..count {
        let t_ns = first_ns + i * step_ns;
        let (q, qd) = polynomial(coefficients, t_ns);
        history.push(t_ns, q, qd);
    }
    history
}

fn polynomial(c: &[[f64; 4]; 6], t_ns: u64) -> (Joints, Joints) {
    let t = t_ns as f64 * 1e-9 - 5.0;
    let q = std::array::from_fn(|j| c[j][0] + t * (c[j][1] + t * (c[j][2] + t * c[j][3])));
    let qd = std::array::from_fn(|j| c[j][1] + t * (2.0 * c[j][2] + t * 3.0 * c[j][3]));
    (q, qd)
}

#[test]
fn interpolation_is_exact_for_linear_and_cubic_motion() {
    let linear = [[0.3, -0.2, 0.0, 0.0]; 6];
    let mut cubic = [[0.0; 4]; 6];
    for (j, row) in cubic.iter_mut().enumerate() {
        *row = [0.1 * j as f64, 0.4, -0.8 + 0.1 * j as f64, 1.5];
    }
    for coefficients in [linear, cubic] {
        // Sparse samples (10 ms): exactness must come from the model, not density.
        let first = 5_000 * MS;
        let history = sampled(&coefficients, first, 50, 10 * MS);
        for k in 0..400 {
            let t = first + 3 * MS + k * 1_201_357;
            let (q, qd) = history.at(t).expect("inside the span");
            let (q_true, qd_true) = polynomial(&coefficients, t);
            assert!(close(&q, &q_true, 1e-12), "{t}: {q:?} vs {q_true:?}");
            assert!(close(&qd, &qd_true, 1e-9), "{t}: {qd:?} vs {qd_true:?}");
        }
    }
}

#[test]
fn a_sample_at_the_exposure_is_returned_as_measured() {
    let mut history = ExposureInterpolator::new();
    history.push(10 * MS, [1.0; 6], [0.5; 6]);
    history.push(11 * MS, [2.0; 6], [-0.5; 6]);
    assert_eq!(history.at(10 * MS), Some(([1.0; 6], [0.5; 6])));
    assert_eq!(history.at(11 * MS), Some(([2.0; 6], [-0.5; 6])));
}

#[test]
fn exposures_outside_the_span_or_in_a_gap_are_not_guessed() {
    let mut history = ExposureInterpolator::new();
    assert_eq!(history.at(5 * MS), None);
    history.push(10 * MS, [0.0; 6], [0.0; 6]);
    history.push(11 * MS, [0.0; 6], [0.0; 6]);
    assert_eq!(history.at(10 * MS - 1), None, "before the oldest");
    assert_eq!(history.at(11 * MS + 1), None, "after the newest: wait");
    history.push(11 * MS + MAX_GAP_NS + 1, [1.0; 6], [0.0; 6]);
    assert_eq!(history.at(12 * MS), None, "across a stall");
    history.push(12 * MS + MAX_GAP_NS, [1.0; 6], [0.0; 6]);
    assert!(history.at(12 * MS + MAX_GAP_NS - 1).is_some());
}

#[test]
fn the_history_keeps_the_newest_samples_and_refuses_bad_ones() {
    let mut history = ExposureInterpolator::new();
    for i in 0..300u64 {
        history.push(i * MS, [i as f64; 6], [1e3; 6]);
    }
    assert_eq!(
        history.oldest_stamp_ns(),
        Some((300 - HISTORY_SAMPLES as u64) * MS)
    );
    assert_eq!(history.newest_stamp_ns(), Some(299 * MS));
    history.push(299 * MS, [0.0; 6], [0.0; 6]);
    history.push(100 * MS, [0.0; 6], [0.0; 6]);
    history.push(400 * MS, [f64::NAN; 6], [0.0; 6]);
    assert_eq!(history.rejected(), 3);
    assert_eq!(history.newest_stamp_ns(), Some(299 * MS));
    let (q, _) = history.at(298 * MS + MS / 2).expect("inside");
    assert!((q[0] - 298.5).abs() < 1e-9);
}

#[test]
fn frame_deadlines_lie_on_the_grid_and_overruns_skip_frames() {
    let start = 1_000 * MS;
    let mut clock = FrameClock::new(30.0, start);
    assert_eq!(clock.period_ns(), 33_333_333);
    assert_eq!(clock.next_deadline_ns(), start);
    // On time, with jitter: no drift.
    for k in 0..100u64 {
        let deadline = clock.next_deadline_ns();
        assert_eq!(deadline, start + k * 33_333_333);
        assert_eq!(clock.advance(deadline + 2 * MS), 0);
    }
    // Woken 2.5 periods late: two deadlines passed and are skipped.
    let due = clock.next_deadline_ns();
    assert_eq!(clock.advance(due + 83 * MS), 2);
    assert_eq!(clock.next_deadline_ns(), due + 3 * 33_333_333);
    assert_eq!(clock.skipped_total(), 2);
    // Exactly on a later deadline counts that deadline as passed.
    let due = clock.next_deadline_ns();
    assert_eq!(clock.advance(due + 33_333_333), 1);
    assert_eq!(clock.skipped_total(), 3);
}

#[test]
fn frame_clock_stays_defined_for_degenerate_rates() {
    assert_eq!(FrameClock::new(f64::NAN, 0).period_ns(), 1);
    assert_eq!(FrameClock::new(-5.0, 0).period_ns(), 1);
    let mut frozen = FrameClock::new(0.0, 7);
    assert_eq!(frozen.advance(u64::MAX), 0);
    assert_eq!(frozen.next_deadline_ns(), u64::MAX);
}

/// The camera's chain at the conrod start: the joint state interpolated to
/// an exposure, the true camera pose there, and the true scene rendered
/// show all ten features (docs/DESIGN.md §6 (truth and model): bird's-eye start, every feature in view).
#[test]
fn the_conrod_start_view_shows_every_feature() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let truth = &scenario.truth;
    let q0 = scenario.robot.q_start_rad;
    let mut history = ExposureInterpolator::new();
    history.push(10 * MS, q0, [0.0; 6]);
    history.push(11 * MS, q0, [0.0; 6]);
    let (q, _) = history.at(10 * MS + 400_000).expect("inside");
    let e_t_c = truth.e_t_c.to_isometry().expect("valid");
    let b_t_o = truth.object_pose.to_isometry().expect("valid");
    let b_t_c = ArmModel::crs_a465().camera_pose(&q, &e_t_c);
    let points: Vec<Point3<f64>> = truth
        .object_points_m
        .iter()
        .map(|p| Point3::from(*p))
        .collect();
    let mut renderer = Renderer::new(&truth.camera, &truth.render).expect("valid");
    let mut out = vec![0u8; renderer.frame_len_px()];
    let stats = renderer
        .render(&b_t_c, &b_t_o, &points, &mut out)
        .expect("sized");
    assert_eq!((stats.visible_features, stats.drawn_discs), (10, 10));
    // Every feature's projection is a bright blob centre.
    let c_t_o = b_t_c.inverse() * b_t_o;
    for p in &points {
        let [u, v] = truth.camera.project(&(c_t_o * p)).expect("in front");
        let g = out[v.round() as usize * truth.camera.width_px as usize + u.round() as usize];
        assert!(
            f64::from(g) > truth.render.disc_grey - 10.0,
            "({u}, {v}): {g}"
        );
    }
}

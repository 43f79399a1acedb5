//! The true object motion and the velocity-error summary fields on
//! synthetic records.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::motion_truth::{ObjectMotionTruth, SETTLE_WINDOW_S};
use super::summary_tests::{MS, S, conrod, control, h, record};
use super::tests::defaulted;
use super::*;
use crate::geometry::rotation_from_zyx;
use crate::msg::{Pose, PoseEstimate, SimTruth, control_state};

/// Linear and angular velocity of the synthetic motion, m/s and rad/s.
const V: [f64; 3] = [0.01, 0.02, 0.0];
const W: [f64; 3] = [0.0, 0.0, 0.1];
/// The object moves over [2 s, 3 s) of the record.
const MOVE_FROM_S: f64 = 2.0;
const MOVE_TO_S: f64 = 3.0;
/// The synthetic estimate reproduces the truth this late, s.
const LAG_S: f64 = 0.2;

fn truth_at(recv_ns: u64, stamp_ns: u64, seq: u64, b_t_o: &Isometry3<f64>) -> Frame {
    let m = SimTruth {
        header: h(seq, stamp_ns, 0),
        b_t_o: Pose::from_isometry(b_t_o),
        clearance_m: 0.1,
        ..Default::default()
    };
    Frame::new(recv_ns, Payload::SimTruth(m))
}

fn estimate(t_ns: u64, seq: u64, twist: [f64; 6], valid: bool) -> Frame {
    let mut p = defaulted::<PoseEstimate>();
    p.header = h(seq, t_ns, t_ns);
    p.object_twist_base = twist;
    p.valid = u32::from(valid);
    Frame::new(t_ns, Payload::PoseEstimate(p))
}

/// The analytic true twist at `t_s`.
fn twist_analytic(t_s: f64) -> [f64; 6] {
    if (MOVE_FROM_S..MOVE_TO_S).contains(&t_s) {
        [V[0], V[1], V[2], W[0], W[1], W[2]]
    } else {
        [0.0; 6]
    }
}

/// The object pose at `t_s`: start pose, then the twist over [2 s, 3 s).
fn pose_analytic(t_s: f64) -> Isometry3<f64> {
    let moved_s = (t_s - MOVE_FROM_S).clamp(0.0, MOVE_TO_S - MOVE_FROM_S);
    let start = Isometry3::from_parts(
        Translation3::new(0.1, 0.4, 0.2),
        rotation_from_zyx([0.3, -0.2, 0.1]),
    );
    let turn = UnitQuaternion::from_scaled_axis(Vector3::from(W) * moved_s);
    Isometry3::from_parts(
        Translation3::from(start.translation.vector + Vector3::from(V) * moved_s),
        turn * start.rotation,
    )
}

/// Truth at 100 Hz over 0..6 s; a still object with `moving == false`.
/// Servoing from 1 s, converged at 4.5 s. Estimates every 10 ms (5 ms off
/// the truth samples): the true twist `LAG_S` late, valid, except outside
/// the error window [2 s, 4 s] where they are off by 1 m/s and 1 rad/s, and
/// one invalid estimate with a wild twist inside it.
fn run(moving: bool) -> Vec<Frame> {
    let mut frames = vec![
        control(S, 1, control_state::SERVOING, 30.0, MS, ""),
        control(9 * S / 2, 2, control_state::CONVERGED, 0.3, MS, "converged"),
    ];
    for k in 0..=600u64 {
        let t = k * 10 * MS;
        let t_s = t as f64 / 1e9;
        let pose = pose_analytic(if moving { t_s } else { 0.0 });
        // Receive jitter does not reach the twist: dt is the stamps'.
        frames.push(truth_at(t + (k % 3) * MS / 2, t, k + 1, &pose));
    }
    for k in 0..600u64 {
        let t = k * 10 * MS + 5 * MS;
        let t_s = t as f64 / 1e9;
        let mut twist = if moving {
            twist_analytic(t_s - LAG_S)
        } else {
            [0.0; 6]
        };
        if !(MOVE_FROM_S..=MOVE_TO_S + SETTLE_WINDOW_S).contains(&t_s) {
            twist[0] += 1.0;
            twist[5] += 1.0;
        }
        frames.push(estimate(t, k + 1, twist, true));
    }
    frames.push(estimate(2_502 * MS, 999, [100.0; 6], false));
    frames.sort_by_key(|f| f.recv_ns);
    frames
}

#[test]
fn finite_differences_give_the_base_frame_twist_of_the_origin() {
    let motion = ObjectMotionTruth::of_record(&record(run(true)));
    assert_eq!(motion.twists.len(), 600);
    for t in &motion.twists {
        // Sample k (receive jitter < 10 ms) to sample k + 1: moving for
        // k in 200..300.
        let k = t.from_ns / (10 * MS);
        let want = if (200..300).contains(&k) {
            [V[0], V[1], V[2], W[0], W[1], W[2]]
        } else {
            [0.0; 6]
        };
        for (got, want) in t.twist.iter().zip(want) {
            assert!((got - want).abs() < 1e-9, "from sample {k}: {:?}", t.twist);
        }
    }
    // The last still sample before, the first still sample after (receive
    // stamps: 2.0 s is sample 200, 3.0 s sample 300, jitter (k % 3) x 0.5 ms).
    assert_eq!(motion.moving, vec![(200 * 10 * MS + MS, 300 * 10 * MS)]);
    assert_eq!(motion.still_at_ns(), Some(3 * S));
    let still = ObjectMotionTruth::of_record(&record(run(false)));
    assert!(!still.moved() && still.still_at_ns().is_none());
}

#[test]
fn an_object_still_moving_at_the_end_never_stopped() {
    let frames: Vec<Frame> = run(true)
        .into_iter()
        .filter(|f| f.recv_ns < 5 * S / 2)
        .collect();
    let motion = ObjectMotionTruth::of_record(&record(frames.clone()));
    assert!(motion.moved());
    assert_eq!(motion.still_at_ns(), None);
    let s = summarize(&record(frames), &conrod(), None);
    assert!(s.object_moved);
    assert_eq!(s.object_still_at_s, None);
    assert_eq!(s.converged_after_object_still_s, None);
}

#[test]
fn a_lagging_estimate_gives_the_hand_computed_summary_fields() {
    let s = summarize(&record(run(true)), &conrod(), None);
    assert!(s.object_moved);
    // Servoing started at 1 s; the object stopped at 3 s; converged at 4.5 s.
    let still = s.object_still_at_s.expect("stopped");
    assert!((still - 2.0).abs() < 1e-9, "{still}");
    let after = s.converged_after_object_still_s.expect("converged");
    assert!((after - 1.5).abs() < 1e-9, "{after}");
    let ttc = s.time_to_converge_s.expect("converged");
    assert!((ttc - still - after).abs() < 1e-9);
    let e = s.object_velocity_error.expect("estimates in the window");
    // 2.005 .. 3.995 s: 200 valid estimates; wrong by the whole twist for
    // the first 0.2 s of the motion (20) and the first 0.2 s after it (20).
    assert_eq!(e.samples, 200);
    let v = Vector3::from(V).norm();
    let w = Vector3::from(W).norm();
    let frac = (40.0f64 / 200.0).sqrt();
    assert!((e.linear_rms_m_s - v * frac).abs() < 1e-9, "{e:?}");
    assert!((e.linear_max_m_s - v).abs() < 1e-9, "{e:?}");
    assert!((e.angular_rms_rad_s - w * frac).abs() < 1e-9, "{e:?}");
    assert!((e.angular_max_rad_s - w).abs() < 1e-9, "{e:?}");
    for lag in [e.linear_lag_s, e.angular_lag_s] {
        let lag = lag.expect("lag");
        assert!((lag - LAG_S).abs() < 1e-9, "{lag}");
    }
}

#[test]
fn a_still_record_has_no_motion_fields() {
    let s = summarize(&record(run(false)), &conrod(), None);
    assert!(!s.object_moved);
    assert_eq!(s.object_still_at_s, None);
    assert_eq!(s.converged_after_object_still_s, None);
    assert_eq!(s.object_velocity_error, None);
}

#[test]
fn a_run_that_did_not_end_converged_has_no_time_after_the_stop() {
    let mut frames = run(true);
    frames.push(control(6 * S, 3, control_state::SERVOING, 2.0, MS, ""));
    let s = summarize(&record(frames), &conrod(), None);
    assert!(s.object_still_at_s.is_some());
    assert_eq!(s.converged_after_object_still_s, None);
}

#[test]
fn a_summary_without_the_motion_fields_still_parses() {
    let s = summarize(&record(run(true)), &conrod(), None);
    let mut json = serde_json::to_value(&s).expect("json");
    let object = json.as_object_mut().expect("object");
    for key in [
        "object_moved",
        "object_still_at_s",
        "converged_after_object_still_s",
        "object_velocity_error",
    ] {
        assert!(object.remove(key).is_some(), "{key}");
    }
    let old: RunSummary = serde_json::from_value(json).expect("an older summary parses");
    assert!(!old.object_moved && old.object_velocity_error.is_none());
}

//! The stage split, the time-optimal bound and the rejection counts of the
//! summary on a synthetic record with hand-set stamps.

use std::path::Path;

use super::tests::defaulted;
use super::*;
use crate::config::Scenario;
use crate::msg::{ControlStatus, Features, Header, JointCommand, JointState, rejection};

const US: u64 = 1_000;
const MS: u64 = 1_000_000;

fn h(seq: u64, stamp_ns: u64, origin_ns: u64, input_ns: u64) -> Header {
    Header {
        stamp_ns,
        seq,
        origin_ns,
        input_ns,
    }
}

/// Frame k (exposure at k x 33 ms): rendered in 3 ms, the tracker takes it
/// 100 us later and works 400 us, the observer 50 us, the controller takes
/// the features 150 us after they are sent and works 450 us (of which the law
/// 300 us and the collision service 100 us), and the joint server takes the
/// command 600 us later.
fn frames_of(k: u64) -> Vec<Frame> {
    let exposure = 1_000 * MS + k * 33 * MS;
    let image_sent = exposure + 3 * MS;
    let tracker_in = image_sent + 100 * US;
    let features_sent = tracker_in + 400 * US;
    let mpc_in = features_sent + 150 * US;
    let command_sent = mpc_in + 450 * US;
    let server_in = command_sent + 600 * US;
    let image = ImageMeta {
        header: h(k + 1, image_sent, exposure, 0),
        width_px: 1024,
        height_px: 768,
        q_at_exposure_rad: [0.0; 6],
        qd_at_exposure_rad_s: [0.0; 6],
    };
    let features = Features {
        header: h(k + 1, features_sent, exposure, tracker_in),
        ..Default::default()
    };
    let mut pose = defaulted::<crate::msg::PoseEstimate>();
    pose.header = h(
        k + 1,
        features_sent + 200 * US,
        exposure,
        features_sent + 150 * US,
    );
    let command = JointCommand {
        header: h(k + 1, command_sent, exposure, mpc_in),
        ..Default::default()
    };
    let mut status = defaulted::<ControlStatus>();
    status.header = h(k + 1, command_sent + 10 * US, exposure, mpc_in);
    status.solve_ns = 300 * US;
    status.dcc_ns = 100 * US;
    // Joint states before and after the server took the command; the
    // server rejected one command earlier in frame 2 as CANNOT_STOP.
    let rejected = if k >= 2 { 1 } else { 0 };
    let state = |t: u64, seq: u64, taken: bool, q: f64| {
        let s = JointState {
            header: h(seq, t, 0, if taken { server_in } else { 0 }),
            q_rad: [q; 6],
            last_command_seq: if taken { k + 1 } else { k },
            commands_rejected: rejected,
            last_rejection: if rejected > 0 {
                rejection::CANNOT_STOP
            } else {
                0
            },
            ..Default::default()
        };
        Frame::new(t, Payload::JointState(Box::new(s)))
    };
    vec![
        Frame::new(image_sent, Payload::ImageMeta(image)),
        Frame::new(features_sent, Payload::Features(Box::new(features))),
        Frame::new(features_sent + 200 * US, Payload::PoseEstimate(pose)),
        Frame::new(command_sent, Payload::JointCommand(command)),
        Frame::new(command_sent + 10 * US, Payload::ControlStatus(status)),
        state(server_in - 500 * US, 2 * k + 1, false, 0.01 * k as f64),
        state(server_in + 400 * US, 2 * k + 2, true, 0.01 * k as f64),
    ]
}

fn record() -> Record {
    let frames = (0..20).flat_map(frames_of).collect();
    Record::from_frames(RecordHeader::now("stages", "test", vec![]), frames)
}

fn p50_ms(s: Option<LatencyStats>) -> f64 {
    s.map_or(f64::NAN, |s| s.p50)
}

#[test]
fn every_stage_is_split_from_the_header_stamps() {
    let st = stage_latency(&record());
    let close = |got: f64, want_ms: f64| (got - want_ms).abs() < 1e-9;
    assert!(close(p50_ms(st.render_ms), 3.0), "{st:?}");
    assert!(close(p50_ms(st.image_transport_ms), 0.1));
    assert!(close(p50_ms(st.tracker_ms), 0.4));
    assert!(close(p50_ms(st.observer_ms), 0.05));
    assert!(close(p50_ms(st.features_transport_ms), 0.15));
    assert!(close(p50_ms(st.controller_law_ms), 0.3));
    assert!(close(p50_ms(st.collision_wait_ms), 0.1));
    assert!(close(p50_ms(st.controller_total_ms), 0.45));
    assert!(close(p50_ms(st.command_transport_ms), 0.6));
    // Image sent -> command sent: 0.1 + 0.4 + 0.15 + 0.45 ms.
    assert!(close(p50_ms(st.pipeline_ms), 1.1));
    assert_eq!(st.pipeline_ms.map(|s| s.count), Some(20));
}

#[test]
fn the_summary_carries_the_split_the_bound_and_the_rejections() {
    let scenario =
        Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/conrod.toml"))
            .expect("config/conrod.toml");
    let s = summarize(&record(), &scenario, None);
    assert_eq!(s.pipeline_latency_ms, s.latency_stages.pipeline_ms);
    assert_eq!(
        s.commands_rejected.get("cannot_stop").copied(),
        Some(1),
        "{:?}",
        s.commands_rejected
    );
    // Every joint moved 0.19 rad: the slowest joint's trapezoid.
    let v = scenario.robot.scaled_qd_max_rad_s();
    let want = (0..6)
        .map(|j| motion_bound::trapezoid_time_s(0.19, v[j], scenario.robot.qdd_max_rad_s2[j]))
        .fold(0.0, f64::max);
    let got = s.time_optimal_bound_s.expect("joint states recorded");
    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    // Nothing converged, so no ratio.
    assert_eq!(s.convergence_ratio, None);
}

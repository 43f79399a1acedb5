//! The run summary on synthetic records, one behaviour per test.

use std::path::Path;

use super::tests::{defaulted, temp_dir};
use super::*;
use crate::config::Scenario;
use crate::msg::{
    ControlStatus, Feature, Features, Header, JointCommand, JointState, Joints, PlannedPath, Pose,
    SimTruth, Status, control_state, write_text,
};
use crate::reference::{ReferenceFeature, ReferenceFeatures};

pub(super) const MS: u64 = 1_000_000;
pub(super) const S: u64 = 1_000_000_000;

pub(super) fn conrod() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/conrod.toml"))
        .expect("config/conrod.toml")
}

pub(super) fn h(seq: u64, stamp_ns: u64, origin_ns: u64) -> Header {
    Header {
        stamp_ns,
        seq,
        origin_ns,
        input_ns: 0,
    }
}

fn joint_state(t: u64, seq: u64, q: Joints, qd: Joints, lateness_ns: u64) -> Frame {
    let s = JointState {
        header: h(seq, t, 0),
        q_rad: q,
        qd_rad_s: qd,
        loop_lateness_ns: lateness_ns,
        ..Default::default()
    };
    Frame::new(t, Payload::JointState(Box::new(s)))
}

pub(super) fn control(
    t: u64,
    seq: u64,
    state: u32,
    rms_px: f64,
    solve_ns: u64,
    reason: &str,
) -> Frame {
    let mut c = defaulted::<ControlStatus>();
    c.header = h(seq, t, 0);
    c.state = state;
    c.rms_px = rms_px;
    c.solve_ns = solve_ns;
    write_text(&mut c.reason, reason);
    Frame::new(t, Payload::ControlStatus(c))
}

fn command(t: u64, seq: u64, origin_ns: u64) -> Frame {
    let c = JointCommand {
        header: h(seq, t, origin_ns),
        ..Default::default()
    };
    Frame::new(t, Payload::JointCommand(c))
}

fn status(t: u64, seq: u64, process: &str) -> Frame {
    let mut s = defaulted::<Status>();
    s.header = h(seq, t, 0);
    write_text(&mut s.process, process);
    Frame::new(
        t,
        Payload::Status {
            process: process.into(),
            status: s,
        },
    )
}

/// Truth with the camera at the base origin looking along +z and the object
/// at `object_xyz_m` (no rotation).
fn truth(t: u64, seq: u64, object_xyz_m: [f64; 3], clearance_m: f64) -> Frame {
    let m = SimTruth {
        header: h(seq, t, 0),
        b_t_c: Pose::default(),
        b_t_o: Pose {
            xyz_m: object_xyz_m,
            zyx_rad: [0.0; 3],
        },
        clearance_m,
        ..Default::default()
    };
    Frame::new(t, Payload::SimTruth(m))
}

fn features(t: u64, seq: u64, valid: &[u32], offset_px: [f64; 2]) -> Frame {
    let mut f = Features {
        header: h(seq, t, t),
        count: 3,
        ..Default::default()
    };
    for i in 0..3u32 {
        f.items[i as usize] = Feature {
            model_index: i,
            valid: u32::from(valid.contains(&i)),
            u_px: 100.0 * f64::from(i) + offset_px[0],
            v_px: 200.0 + offset_px[1],
        };
    }
    Frame::new(t, Payload::Features(Box::new(f)))
}

fn reference() -> ReferenceFeatures {
    ReferenceFeatures {
        image: "reference.png".into(),
        width_px: 1024,
        height_px: 768,
        features: (0..3u32)
            .map(|i| ReferenceFeature {
                model_index: i,
                u_px: 100.0 * f64::from(i),
                v_px: 200.0,
            })
            .collect(),
    }
}

pub(super) fn record(frames: Vec<Frame>) -> Record {
    let header = RecordHeader::now(
        "ns",
        "recorder test",
        vec![topic::JOINT_STATE.into(), topic::POSE.into()],
    );
    Record::from_frames(header, frames)
}

/// A converging run: servoing from 1 s, first command at 1.5 s, converged at 7 s.
fn converging_run(scenario: &Scenario) -> Vec<Frame> {
    let q = scenario.robot.q_start_rad;
    let mut frames = vec![
        status(0, 1, "joint-server"),
        status(0, 1, "mpc"),
        control(0, 1, control_state::WAITING, f64::NAN, 0, ""),
    ];
    for k in 0..8u64 {
        frames.push(joint_state(k * S / 2, k + 1, q, [0.01; 6], 1_000 * (k + 1)));
    }
    frames.push(control(S, 2, control_state::SERVOING, 30.0, 10 * MS, ""));
    frames.push(command(S + S / 2, 1, S + S / 2 - 80 * MS));
    frames.push(command(2 * S, 2, 2 * S - 60 * MS));
    frames.push(control(3 * S, 3, control_state::SERVOING, 5.0, 20 * MS, ""));
    frames.push(truth(3 * S, 1, [0.0, 0.0, 0.5], 0.05));
    frames.push(truth(4 * S, 2, [0.0, 0.0, 0.5], f64::NAN));
    frames.push(truth(5 * S, 3, [0.0, 0.0, 0.5], 0.043));
    frames.push(control(
        7 * S,
        4,
        control_state::CONVERGED,
        0.4,
        30 * MS,
        "rms below 0.5 px for 1 s",
    ));
    frames
}

#[test]
fn a_converged_run_reports_time_rms_controller_and_statistics() {
    let scenario = conrod();
    let s = summarize(&record(converging_run(&scenario)), &scenario, None);
    assert!(s.converged);
    assert_eq!(s.converged_reason, "converged: rms below 0.5 px for 1 s");
    assert_eq!(s.controller.as_deref(), Some("mpc"));
    let t = s.time_to_converge_s.expect("converged");
    assert!((t - 6.0).abs() < 1e-9, "{t}");
    assert_eq!(s.final_rms_px, Some(0.4));
    assert_eq!(s.min_true_clearance_m, Some(0.043));
    assert!(!s.collision);
    assert!(s.limits_respected);
    assert!(s.max_joint_limit_ratio.expect("states") < 1.0);
    let v = s.max_velocity_limit_ratio.expect("states");
    assert!((v - 0.01 / (2.99 * 0.05)).abs() < 1e-12, "{v}");
    assert_eq!(s.fov_exits, 0);
    assert_eq!((s.plans_followed, s.planned_motion_s), (0, None));
    let solve = s.solve_time_ms.expect("solves");
    assert_eq!((solve.count, solve.p50, solve.max), (3, 20.0, 30.0));
    let e2e = s.end_to_end_latency_ms.expect("commands");
    assert_eq!((e2e.count, e2e.p50, e2e.max), (2, 60.0, 80.0));
    let late = s.joint_loop_lateness_us.expect("states");
    assert_eq!((late.count, late.p50, late.max), (8, 4.0, 8.0));
    assert_eq!(s.message_counts["robot/joint_state"], 8);
    assert_eq!(s.message_counts["vision/pose"], 0, "subscribed, silent");
    assert_eq!(s.sequence_gap_totals.missing, 0);
    assert!((s.duration_s - 7.0).abs() < 1e-9);
    let text = s.to_text();
    assert!(
        text.contains("converged") && text.contains("6.00 s"),
        "{text}"
    );
    assert!(text.contains("robot/joint_state"), "{text}");
    let json = serde_json::to_string(&s).expect("json");
    let back: RunSummary = serde_json::from_str(&json).expect("parse");
    assert_eq!(back.converged_reason, s.converged_reason);
    assert_eq!(back.sequence_gaps, s.sequence_gaps);
}

#[test]
fn a_stopped_run_is_not_converged_and_says_why() {
    let scenario = conrod();
    let mut frames = converging_run(&scenario);
    frames.pop();
    frames.push(control(
        7 * S,
        4,
        control_state::STOPPED_VISION_LOST,
        f64::NAN,
        0,
        "no features for 2.0 s",
    ));
    let s = summarize(&record(frames), &scenario, None);
    assert!(!s.converged);
    assert_eq!(
        s.converged_reason,
        "stopped: vision lost: no features for 2.0 s"
    );
    assert_eq!(s.time_to_converge_s, None);
    // The last status has no RMS and there is no reference: unknown.
    assert_eq!(s.final_rms_px, None);
}

#[test]
fn without_controller_status_the_rms_comes_from_the_features() {
    let scenario = conrod();
    let frames = vec![
        features(S, 1, &[0, 1, 2], [30.0, 40.0]),
        features(2 * S, 2, &[0, 1], [3.0, 4.0]),
    ];
    let r = reference();
    let s = summarize(&record(frames), &scenario, Some(&r));
    assert!(!s.converged);
    assert_eq!(s.converged_reason, "no controller status recorded");
    assert_eq!(s.controller, None);
    let rms = s.final_rms_px.expect("features and reference");
    assert!((rms - 5.0).abs() < 1e-12, "{rms}");
    assert!(
        !s.limits_respected,
        "no joint states: nothing shows the limits held"
    );
}

#[test]
fn joint_and_velocity_limit_violations_are_found_with_their_joint() {
    let scenario = conrod();
    let robot = &scenario.robot;
    let q = robot.q_start_rad;
    let mut outside = q;
    outside[2] = robot.q_max_rad[2] + 0.1 * (robot.q_max_rad[2] - robot.q_min_rad[2]);
    let mut fast = [0.0; 6];
    fast[0] = 2.0 * robot.scaled_qd_max_rad_s()[0];
    let frames = vec![
        joint_state(0, 1, q, [0.0; 6], 0),
        joint_state(MS, 2, outside, [0.0; 6], 0),
        joint_state(2 * MS, 3, q, fast, 0),
    ];
    let s = summarize(&record(frames), &scenario, None);
    let ratio = s.max_joint_limit_ratio.expect("states");
    assert!((ratio - 1.2).abs() < 1e-9, "{ratio}");
    assert_eq!(s.max_joint_limit_joint, Some(3));
    let v = s.max_velocity_limit_ratio.expect("states");
    assert!((v - 2.0).abs() < 1e-12, "{v}");
    assert_eq!(s.max_velocity_limit_joint, Some(1));
    assert!(!s.limits_respected);
    assert!(s.to_text().contains("VIOLATED"));
}

#[test]
fn true_projections_leaving_the_image_count_as_fov_exits() {
    let scenario = conrod();
    let points = scenario.truth.object_points_m.len() as u64;
    let centre = [0.0, 0.0, 0.5];
    // 0.3 m sideways at 0.5 m depth is ~600 px right of centre: outside.
    let aside = [0.3, 0.0, 0.5];
    // Behind the camera does not project at all: outside too.
    let behind = [0.0, 0.0, -0.5];
    let frames = vec![
        truth(0, 1, centre, 0.1),
        truth(10 * MS, 2, aside, 0.1),
        truth(20 * MS, 3, aside, 0.1),
        truth(30 * MS, 4, centre, 0.1),
        truth(40 * MS, 5, behind, 0.1),
    ];
    let s = summarize(&record(frames), &scenario, None);
    assert_eq!(s.fov_exits, 2 * points);
    // Starting outside and staying outside is no exit.
    let frames = vec![truth(0, 1, aside, 0.1), truth(10 * MS, 2, behind, 0.1)];
    assert_eq!(summarize(&record(frames), &scenario, None).fov_exits, 0);
}

#[test]
fn tracker_losses_count_valid_to_invalid_transitions() {
    let scenario = conrod();
    let frames = vec![
        features(0, 1, &[0, 1, 2], [0.0; 2]),
        features(MS, 2, &[0, 2], [0.0; 2]),
        features(2 * MS, 3, &[0, 1, 2], [0.0; 2]),
        features(3 * MS, 4, &[], [0.0; 2]),
    ];
    let s = summarize(&record(frames), &scenario, None);
    assert_eq!(s.features_lost_by_tracker, 4);
}

#[test]
fn true_clearance_ignores_nan_and_detects_collision() {
    let scenario = conrod();
    let frames = vec![
        truth(0, 1, [0.0, 0.0, 0.5], 0.05),
        truth(MS, 2, [0.0, 0.0, 0.5], f64::NAN),
        truth(2 * MS, 3, [0.0, 0.0, 0.5], -0.002),
    ];
    let s = summarize(&record(frames), &scenario, None);
    assert_eq!(s.min_true_clearance_m, Some(-0.002));
    assert!(s.collision);
    let none = summarize(&record(vec![]), &scenario, None);
    assert_eq!(none.min_true_clearance_m, None);
    assert!(!none.collision);
}

#[test]
fn sequence_gaps_are_counted_per_topic() {
    let scenario = conrod();
    let q = scenario.robot.q_start_rad;
    let frames = [1, 2, 5, 6, 1]
        .iter()
        .enumerate()
        .map(|(i, &seq)| joint_state(i as u64 * MS, seq, q, [0.0; 6], 0))
        .collect();
    let s = summarize(&record(frames), &scenario, None);
    let g = s.sequence_gaps["robot/joint_state"];
    assert_eq!((g.messages, g.gaps, g.missing, g.restarts), (5, 1, 2, 1));
    assert_eq!(s.sequence_gaps["vision/pose"], TopicSeqStats::default());
    assert_eq!(s.sequence_gap_totals.missing, 2);
}

#[test]
fn a_run_directory_is_summarised_and_written_as_json() {
    let scenario = conrod();
    let dir = temp_dir("rundir");
    let missing = summarize_run_dir(&dir).expect_err("empty dir");
    assert!(missing.contains("scenario.toml"), "{missing}");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/conrod.toml"),
        dir.join("scenario.toml"),
    )
    .expect("copy scenario");
    let no_record = summarize_run_dir(&dir).expect_err("no record");
    assert!(no_record.contains(RECORD_FILE), "{no_record}");
    let header = RecordHeader::now("rundir", "recorder test", vec![]);
    let mut w = RecordWriter::create(&dir.join(RECORD_FILE), &header).expect("create");
    for f in converging_run(&scenario) {
        w.write(&f).expect("write");
    }
    w.finish().expect("finish");
    reference()
        .save(&dir.join(crate::reference::REFERENCE_FEATURES_FILE))
        .expect("reference");
    let s = summarize_run_dir(&dir).expect("summary");
    assert!(s.converged && s.namespace == "rundir" && s.scenario == "conrod");
    let path = write_summary_json(&dir, &s).expect("write json");
    let text = std::fs::read_to_string(&path).expect("read json");
    let value: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(value["converged"], serde_json::Value::Bool(true));
    assert_eq!(value["controller"], "mpc");
    assert!(value["time_to_converge_s"].is_number());
}

#[test]
fn followed_plans_are_counted_with_their_planned_motion() {
    let scenario = conrod();
    let mut frames = converging_run(&scenario);
    let mut plan = PlannedPath {
        header: h(1, 2 * S, 0),
        plan: 1,
        waypoints: 3,
        ..PlannedPath::default()
    };
    plan.segment_duration_s[0] = 1.5;
    plan.segment_duration_s[1] = 2.25;
    frames.push(Frame::new(2 * S, Payload::PlannedPath(Box::new(plan))));
    let s = summarize(&record(frames), &scenario, None);
    assert_eq!(s.plans_followed, 1);
    assert_eq!(
        s.planned_motion_s,
        Some(3.75),
        "only waypoints - 1 segments count"
    );
    assert!(
        s.to_text().contains("1 (3.8 s of planned motion)"),
        "{}",
        s.to_text()
    );
    // A summary written before the field existed still reads.
    let mut json: serde_json::Value = serde_json::to_value(&s).expect("json");
    let object = json.as_object_mut().expect("object");
    object.remove("plans_followed");
    object.remove("planned_motion_s");
    let old: RunSummary = serde_json::from_value(json).expect("an older summary parses");
    assert_eq!(old.plans_followed, 0);
}

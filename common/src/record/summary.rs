//! The run summary (`summary.json`): what a run achieved and how it behaved,
//! computed from the record against the scenario's TRUTH and limits (the
//! record holds `sim/truth`, so the verdicts do not trust the controller's
//! own beliefs). Pure: [`summarize`] takes data, not files.

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

use super::faults::FaultsInjected;
use super::gaps::{SeqTracker, TopicSeqStats};
use super::image_checks::{features_lost, fov_exits};
use super::motion_bound::time_optimal_bound_s;
use super::motion_truth::{ObjectMotionTruth, ObjectVelocityError, first_converged_from};
use super::reader::Record;
use super::stages::{StageLatency, stage_latency};
use crate::config::{RobotConfig, Scenario};
use crate::msg::{Joints, control_state, read_text, rejection};
use crate::reference::ReferenceFeatures;
use crate::timing::Summary;

mod path_length;
pub use super::image_checks::rms_against_reference;
pub use path_length::{PathLengths, path_lengths};

/// Status processes that are not controllers (the rest of a pipeline).
const NOT_CONTROLLERS: &[&str] = &[
    "joint-server",
    "camera",
    "tracker",
    "observer",
    "dcc",
    "planner",
    "recorder",
    "launcher",
    "latency",
    "jog",
];

/// Percentiles of one quantity, in the unit its field name says.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatencyStats {
    pub count: usize,
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl LatencyStats {
    /// Nearest-rank percentiles of `samples_ns`, divided by `ns_per_unit`;
    /// `None` without samples.
    pub fn from_ns(samples_ns: &mut [u64], ns_per_unit: f64) -> Option<LatencyStats> {
        if samples_ns.is_empty() {
            return None;
        }
        let s = Summary::of(samples_ns);
        Some(LatencyStats {
            count: s.count,
            p50: s.p50 as f64 / ns_per_unit,
            p99: s.p99 as f64 / ns_per_unit,
            max: s.max as f64 / ns_per_unit,
        })
    }
}

/// What a run achieved and how it behaved. `None` (JSON `null`) means the
/// record had nothing to compute the field from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub namespace: String,
    /// `[scenario] name` of the scenario file.
    pub scenario: String,
    /// First to last frame received, s.
    pub duration_s: f64,
    /// The record's final frame was cut short (recorder killed mid-write).
    pub truncated_tail: bool,
    /// The controller's final state is `converged`.
    pub converged: bool,
    /// Final control state name and the controller's reason text, or
    /// "no controller status recorded".
    pub converged_reason: String,
    /// Status processes recorded that are not pipeline services (comma-separated).
    pub controller: Option<String>,
    /// First command (or first servoing step) to the first converged step, s.
    pub time_to_converge_s: Option<f64>,
    /// Least time for the measured move (first -> last joint state) at the
    /// velocity and acceleration limits in force: the slowest joint's
    /// rest-to-rest trapezoid, s.
    pub time_optimal_bound_s: Option<f64>,
    /// `time_to_converge_s / (time_optimal_bound_s + convergence_hold_s)`:
    /// 1 would be a time-optimal move plus the convergence hold.
    pub convergence_ratio: Option<f64>,
    /// Final feature error: the last control status's RMS, else the last
    /// features against the reference, px.
    pub final_rms_px: Option<f64>,
    /// Smallest TRUE robot-obstacle distance, m.
    pub min_true_clearance_m: Option<f64>,
    /// The true clearance reached zero or below.
    pub collision: bool,
    /// Largest |q - mid| / half range over samples and joints (<= 1: inside).
    pub max_joint_limit_ratio: Option<f64>,
    /// Joint of that maximum, 1-based (q1..q6).
    pub max_joint_limit_joint: Option<u32>,
    /// Largest |qd| / (qd_max * velocity_scale) over samples and joints.
    pub max_velocity_limit_ratio: Option<f64>,
    /// Joint of that maximum, 1-based.
    pub max_velocity_limit_joint: Option<u32>,
    /// Joint states were recorded and both ratios stayed <= 1.
    pub limits_respected: bool,
    /// In-to-out transitions of the TRUE projections of the object points.
    pub fov_exits: u64,
    /// Joint-space path: sum over the measured states of |dq|, all joints, rad.
    #[serde(default)]
    pub joint_path_length_rad: Option<f64>,
    /// The TRUE camera's path (measured q, `[truth] e_t_c`), m; see
    /// [`path_lengths`].
    #[serde(default)]
    pub camera_path_length_m: Option<f64>,
    /// Planned paths the controller followed (`planning/path`, thesis 6.7.5).
    #[serde(default)]
    pub plans_followed: u64,
    /// Their segments' total duration, s (`None` without a plan).
    #[serde(default)]
    pub planned_motion_s: Option<f64>,
    /// Restarts per process by the launcher's restart policy (filled by the
    /// launcher; empty when summarised from the record alone).
    #[serde(default)]
    pub process_restarts: BTreeMap<String, u32>,
    /// Valid-to-invalid transitions of tracked features.
    pub features_lost_by_tracker: u64,
    /// Faults the simulated camera injected (`sim/faults`, `[truth.faults]`);
    /// all zero without faults.
    #[serde(default)]
    pub faults_injected: FaultsInjected,
    /// The TRUE object pose (`sim/truth` bTo) changed during the run
    /// (`[truth.object_motion]`; see `common::record::motion_truth`).
    #[serde(default)]
    pub object_moved: bool,
    /// When the true object stopped for good (first `sim/truth` sample at its
    /// final pose), s since the start of servoing (the origin of
    /// `time_to_converge_s`; negative if it stopped before). `None`: it never
    /// moved, still moved at the end, or nothing started servoing.
    #[serde(default)]
    pub object_still_at_s: Option<f64>,
    /// From the object stopping for good to the first converged step after
    /// it, s. `None`: it never moved (or never stopped), or the run did not
    /// end converged.
    #[serde(default)]
    pub converged_after_object_still_s: Option<f64>,
    /// The observer's twist estimate against the true twist while the object
    /// moved and for 1 s after each motion (`None`: no motion or no valid
    /// estimate then).
    #[serde(default)]
    pub object_velocity_error: Option<ObjectVelocityError>,
    /// Controller solve time per step (`ControlStatus::solve_ns`), ms.
    pub solve_time_ms: Option<LatencyStats>,
    /// Exposure to joint command (`stamp_ns - origin_ns`), ms.
    pub end_to_end_latency_ms: Option<LatencyStats>,
    /// 1 kHz loop wake-up lateness (`JointState::loop_lateness_ns`), us.
    pub joint_loop_lateness_us: Option<LatencyStats>,
    /// Image published -> joint command sent: cavs's own work per frame, ms.
    pub pipeline_latency_ms: Option<LatencyStats>,
    /// Per-stage split of the latency (see `common::record::stages`).
    pub latency_stages: StageLatency,
    /// Joint cycles that missed their deadline (the last `overruns` count).
    pub joint_loop_overruns: u64,
    /// Commands the joint server rejected, per rejection key
    /// (`common::msg::rejection::key`).
    pub commands_rejected: BTreeMap<String, u64>,
    /// Messages recorded per topic (subscribed but silent topics show 0).
    pub message_counts: BTreeMap<String, u64>,
    /// Sequence gaps and restarts per topic.
    pub sequence_gaps: BTreeMap<String, TopicSeqStats>,
    pub sequence_gap_totals: TopicSeqStats,
}

/// Condenses a record. `reference` (the taught features) is only needed when
/// no controller reported its own RMS error.
pub fn summarize(
    record: &Record,
    scenario: &Scenario,
    reference: Option<&ReferenceFeatures>,
) -> RunSummary {
    let convergence = convergence(record);
    let clearance = record
        .sim_truth()
        .map(|(_, t)| t.clearance_m)
        .filter(|d| !d.is_nan())
        .reduce(f64::min);
    let (joint_ratio, velocity_ratio) = limit_ratios(record, &scenario.robot);
    let limits_respected = matches!((joint_ratio, velocity_ratio),
        (Some((j, _)), Some((v, _))) if j <= 1.0 && v <= 1.0);
    let final_rms_px = record
        .control_status()
        .last()
        .map(|(_, c)| c.rms_px)
        .filter(|r| r.is_finite())
        .or_else(|| {
            let (_, last) = record.features().last()?;
            rms_against_reference(last, reference?)
        });
    let mut e2e_ns: Vec<u64> = record
        .joint_commands()
        .filter(|(_, c)| c.header.origin_ns != 0 && c.header.stamp_ns >= c.header.origin_ns)
        .map(|(_, c)| c.header.stamp_ns - c.header.origin_ns)
        .collect();
    let mut lateness_ns: Vec<u64> = record
        .joint_states()
        .map(|(_, s)| s.loop_lateness_ns)
        .collect();
    let gaps = SeqTracker::of_record(record);
    let bound_s = motion_bound(record, &scenario.robot);
    let convergence_ratio = match (convergence.time_s, bound_s) {
        (Some(t), Some(b)) => Some(t / (b + scenario.model.mpc.convergence_hold_s)),
        _ => None,
    };
    let stages = stage_latency(record);
    let motion = ObjectMotionTruth::of_record(record);
    let still_ns = motion.still_at_ns();
    let true_e_t_c = scenario.truth.e_t_c.to_isometry().ok();
    let paths = path_lengths(
        record.joint_states().map(|(_, s)| &s.q_rad),
        true_e_t_c.as_ref(),
    );
    RunSummary {
        namespace: record.header.namespace.clone(),
        scenario: scenario.scenario.name.clone(),
        duration_s: record.duration_s(),
        truncated_tail: record.truncated_tail,
        converged: convergence.converged,
        converged_reason: convergence.reason,
        controller: controller_name(record),
        time_to_converge_s: convergence.time_s,
        time_optimal_bound_s: bound_s,
        convergence_ratio,
        final_rms_px,
        min_true_clearance_m: clearance,
        collision: clearance.is_some_and(|d| d <= 0.0),
        max_joint_limit_ratio: joint_ratio.map(|(r, _)| r),
        max_joint_limit_joint: joint_ratio.map(|(_, j)| j as u32 + 1),
        max_velocity_limit_ratio: velocity_ratio.map(|(r, _)| r),
        max_velocity_limit_joint: velocity_ratio.map(|(_, j)| j as u32 + 1),
        limits_respected,
        plans_followed: record.planned_paths().count() as u64,
        process_restarts: BTreeMap::new(),
        planned_motion_s: planned_motion_s(record),
        fov_exits: fov_exits(
            record,
            &scenario.truth.camera,
            &scenario.truth.object_points_m,
        ),
        joint_path_length_rad: paths.joint_rad,
        camera_path_length_m: paths.camera_m,
        features_lost_by_tracker: features_lost(record),
        faults_injected: FaultsInjected::of_record(record),
        object_moved: motion.moved(),
        object_still_at_s: still_ns
            .zip(convergence.start_ns)
            .map(|(still, start)| (still as i128 - start as i128) as f64 * 1e-9),
        converged_after_object_still_s: still_ns.and_then(|still| {
            let at = first_converged_from(record, still)?;
            Some((at - still) as f64 * 1e-9)
        }),
        object_velocity_error: motion.velocity_error(record),
        solve_time_ms: stages.controller_law_ms,
        end_to_end_latency_ms: LatencyStats::from_ns(&mut e2e_ns, 1e6),
        joint_loop_lateness_us: LatencyStats::from_ns(&mut lateness_ns, 1e3),
        pipeline_latency_ms: stages.pipeline_ms,
        latency_stages: stages,
        joint_loop_overruns: record.joint_states().last().map_or(0, |(_, s)| s.overruns),
        commands_rejected: rejections_by_key(record),
        message_counts: record.counts_by_topic(),
        sequence_gaps: gaps.stats(),
        sequence_gap_totals: gaps.totals(),
    }
}

struct Convergence {
    converged: bool,
    reason: String,
    /// Receive stamp of the start of servoing (first command or servoing
    /// status, else the first status), the origin of `time_s`.
    start_ns: Option<u64>,
    time_s: Option<f64>,
}

/// Final state and the time from the start of servoing to the first
/// converged step.
fn convergence(record: &Record) -> Convergence {
    let Some((_, last)) = record.control_status().last() else {
        return Convergence {
            converged: false,
            reason: "no controller status recorded".into(),
            start_ns: None,
            time_s: None,
        };
    };
    let reason_text = read_text(&last.reason);
    let mut reason = control_state::name(last.state).to_string();
    if !reason_text.is_empty() {
        reason = format!("{reason}: {reason_text}");
    }
    let converged = last.state == control_state::CONVERGED;
    let first_of = |state: u32| {
        record
            .control_status()
            .find(|(_, c)| c.state == state)
            .map(|(t, _)| t)
    };
    let start_ns = [
        record.joint_commands().next().map(|(t, _)| t),
        first_of(control_state::SERVOING),
    ]
    .into_iter()
    .flatten()
    .min()
    .or_else(|| record.control_status().next().map(|(t, _)| t));
    let time_s = match (converged, start_ns, first_of(control_state::CONVERGED)) {
        (true, Some(start), Some(end)) => Some(end.saturating_sub(start) as f64 * 1e-9),
        _ => None,
    };
    Convergence {
        converged,
        reason,
        start_ns,
        time_s,
    }
}

/// The time-optimal bound of the measured move, if joint states were recorded.
fn motion_bound(record: &Record, robot: &RobotConfig) -> Option<f64> {
    let (_, first) = record.joint_states().next()?;
    let (_, last) = record.joint_states().last()?;
    let bound = time_optimal_bound_s(
        &first.q_rad,
        &last.q_rad,
        &robot.scaled_qd_max_rad_s(),
        &robot.qdd_max_rad_s2,
    );
    bound.is_finite().then_some(bound)
}

/// Rejections per kind: each rise of the joint server's rejection counter is
/// charged to the rejection it reports in that cycle.
fn rejections_by_key(record: &Record) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    let mut before: Option<u64> = None;
    for (_, s) in record.joint_states() {
        // A restarted joint server counts from 0 again.
        let base = before.filter(|&b| b <= s.commands_rejected).unwrap_or(0);
        let new = s.commands_rejected - base;
        if new > 0 {
            *out.entry(rejection::key(s.last_rejection).to_string())
                .or_insert(0) += new;
        }
        before = Some(s.commands_rejected);
    }
    out
}

/// Recorded status processes that are not pipeline services.
fn controller_name(record: &Record) -> Option<String> {
    let names: BTreeSet<&str> = record
        .statuses()
        .map(|(_, p, _)| p)
        .filter(|p| !NOT_CONTROLLERS.contains(p))
        .collect();
    (!names.is_empty()).then(|| names.into_iter().collect::<Vec<_>>().join(","))
}

/// The largest limit ratio seen and its joint (0-based), if any sample.
type Worst = Option<(f64, usize)>;

/// Worst position and velocity limit ratios of the measured joint states
/// against the scenario's limits.
fn limit_ratios(record: &Record, robot: &RobotConfig) -> (Worst, Worst) {
    let qd_max = robot.scaled_qd_max_rad_s();
    let half: Joints = core::array::from_fn(|j| 0.5 * (robot.q_max_rad[j] - robot.q_min_rad[j]));
    let mid: Joints = core::array::from_fn(|j| 0.5 * (robot.q_max_rad[j] + robot.q_min_rad[j]));
    let mut position: Worst = None;
    let mut velocity: Worst = None;
    let worse = |best: &mut Worst, ratio: f64, joint: usize| {
        // NaN counts as a violation: a non-finite measurement is not "inside".
        let ratio = if ratio.is_nan() { f64::INFINITY } else { ratio };
        if best.is_none_or(|(r, _)| ratio > r) {
            *best = Some((ratio, joint));
        }
    };
    for (_, s) in record.joint_states() {
        for (j, (q, qd)) in s.q_rad.iter().zip(&s.qd_rad_s).enumerate() {
            if half[j] > 0.0 {
                worse(&mut position, (q - mid[j]).abs() / half[j], j);
            }
            if qd_max[j] > 0.0 {
                worse(&mut velocity, qd.abs() / qd_max[j], j);
            }
        }
    }
    (position, velocity)
}

/// Total duration of the followed plans' segments, s (`None` without a plan).
fn planned_motion_s(record: &Record) -> Option<f64> {
    let total: f64 = record
        .planned_paths()
        .map(|(_, p)| {
            let segments = (p.waypoints as usize).saturating_sub(1);
            p.segment_duration_s[..segments.min(p.segment_duration_s.len())]
                .iter()
                .filter(|d| d.is_finite())
                .sum::<f64>()
        })
        .sum();
    (record.planned_paths().next().is_some()).then_some(total)
}

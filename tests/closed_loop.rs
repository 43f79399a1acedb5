//! The thesis experiment end to end, as `./run.sh` runs it: teach, then the
//! full process set (recorder, joint server, camera, tracker, observer, dcc,
//! controller). Every assertion is read back from the run record.
//!
//! Velocities stay at the scenarios' 5 % (conrod converges in about 20 s,
//! sim65 in about 10 s here). The pipelines run one at a time: two at once
//! would share the 2 cores of the CI machine.

use std::path::PathBuf;

use cavs_tests::pipeline::{assert_converged_safely, run_experiment};
use cavs_tests::{config, scenario_variant, scratch};
use common::msg::control_state;
use common::record::Record;

#[test]
fn conrod_experiment_converges_without_collision_or_limit_violation() {
    let run = run_experiment("cl-conrod", &config("conrod.toml"), &[]);
    assert_converged_safely(&run);
    // The commands really come from the controller, stamped with exposures.
    let record = Record::open(&run.dir.join(common::record::RECORD_FILE)).expect("record");
    let commands: Vec<_> = record.joint_commands().collect();
    assert!(commands.len() > 100, "{} commands", commands.len());
    assert!(
        commands
            .iter()
            .all(|(_, c)| c.header.origin_ns != 0 || c.qd_target_rad_s == [0.0; 6])
    );
    let latency = run.summary.end_to_end_latency_ms.expect("latency");
    assert!(latency.count > 100 && latency.p50 > 0.0);
}

#[test]
fn sim65_experiment_converges_without_limit_violation() {
    let run = run_experiment("cl-sim65", &config("sim65.toml"), &[]);
    assert_converged_safely(&run);
}

#[test]
fn ibvs_replaces_mpc_from_the_same_pipeline_file() {
    let run = run_experiment("cl-ibvs", &config("sim65.toml"), &["--replace", "mpc=ibvs"]);
    let s = &run.summary;
    let record = Record::open(&run.dir.join(common::record::RECORD_FILE)).expect("record");
    assert!(
        record.control_status().count() > 10,
        "ibvs published no control status"
    );
    assert!(
        record.joint_commands().count() > 10,
        "ibvs sent no commands"
    );
    let ibvs_log = std::fs::read_to_string(run.dir.join("mpc.log")).expect("controller log");
    assert!(
        ibvs_log.contains("ibvs"),
        "the controller log is not ibvs':\n{ibvs_log}"
    );
    println!(
        "ibvs on sim65: converged {} ({}), final RMS {:?} px, limits respected {}",
        s.converged, s.converged_reason, s.final_rms_px, s.limits_respected
    );
}

/// Textbook 1 and a bar at the height of the wrist's straight route
/// (the route the unobstructed run takes passes the bar's place 0.2 of the
/// way down).
const BLOCKED_OBSTACLES: &str = r#"[model.collision]
obstacles = [
    { name = "textbook_1", size_m = [0.255, 0.175, 0.025], pose = { xyz_m = [-0.030, 0.570, 0.185], rot_deg = "Rz(60)" } },
    { name = "textbook_2", size_m = [0.235, 0.190, 0.025], pose = { xyz_m = [-0.025, 0.450, 0.160], rot_deg = "Rz(95)" } },
    { name = "binder", size_m = [0.290, 0.270, 0.040], pose = { xyz_m = [-0.040, 0.440, 0.120], rot_deg = "" } },
    { name = "pliers", size_m = [0.165, 0.075, 0.020], pose = { xyz_m = [0.110, 0.440, 0.150], rot_deg = "Rz(60)" } },
    { name = "table", size_m = [2.0, 2.0, 0.05], pose = { xyz_m = [0.0, 0.0, 0.075], rot_deg = "" }, excluded_parts = ["shoulder"] },
    { name = "bar", size_m = [0.10, 0.06, 0.04], pose = { xyz_m = [-0.08, 0.52, 0.60], rot_deg = "" } },
]

"#;

fn blocked_scenario(tag: &str) -> PathBuf {
    scenario_variant(
        "conrod.toml",
        &[(
            "[model.mpc]\n",
            &format!("{BLOCKED_OBSTACLES}[model.mpc]\n"),
        )],
        &scratch(tag),
        "conrod_blocked.toml",
    )
}

/// The contrast the comparison is for: IBVS knows no obstacles and drives
/// the wrist through the bar; the summary must say so from the TRUE clearance.
#[test]
fn ibvs_drives_through_the_blocking_bar_and_the_summary_reports_the_collision() {
    let scenario = blocked_scenario("cl-blocked-ibvs-cfg");
    let run = run_experiment("cl-blocked-ibvs", &scenario, &["--replace", "mpc=ibvs"]);
    let s = &run.summary;
    assert!(
        s.collision,
        "no collision reported: {:?}",
        s.min_true_clearance_m
    );
    assert_eq!(s.min_true_clearance_m, Some(0.0));
}

/// Thesis 6.7.5 with real processes: the MPC stops in front of the bar of
/// config/blocked.toml, asks the planner, follows the certified path as
/// rest-to-rest segments, then servos to the goal; the record holds the
/// plan and the phases in order.
#[test]
fn a_blocked_route_is_planned_around_then_servoed_to_the_goal() {
    let run = run_experiment("cl-blocked", &config("blocked.toml"), &[]);
    assert_converged_safely(&run);
    let record = Record::open(&run.dir.join(common::record::RECORD_FILE)).expect("record");
    let plans: Vec<_> = record.planned_paths().collect();
    assert_eq!(plans.len(), 1, "one plan followed");
    let (_, plan) = plans[0];
    let waypoints = plan.waypoints_rad();
    assert!(waypoints.len() >= 3, "{} waypoints", waypoints.len());
    // The phases in order: servoing, planning, following, servoing, converged.
    let mut phases: Vec<u32> = Vec::new();
    for (_, c) in record.control_status() {
        if phases.last() != Some(&c.state) {
            phases.push(c.state);
        }
    }
    let position = |state: u32| phases.iter().position(|&p| p == state);
    let (planning, following) = (
        position(control_state::PLANNING).expect("a planning phase"),
        position(control_state::FOLLOWING_PATH).expect("a following phase"),
    );
    let servo_after = phases[following..]
        .iter()
        .position(|&p| p == control_state::SERVOING)
        .expect("servoing after the path");
    assert!(planning < following && servo_after > 0, "{phases:?}");
    // Each waypoint was reached at rest: one rest-to-rest command ends there.
    for w in &waypoints[1..] {
        assert!(
            record
                .joint_commands()
                .any(|(_, c)| c.q_target_rad == *w && c.qd_target_rad_s == [0.0; 6]),
            "no rest-to-rest command to waypoint {w:?}"
        );
    }
    assert!(run.dir.join("joints.png").is_file());
}

/// Without the planner the MPC alone stops in front of the bar, safely,
/// and says why.
#[test]
fn without_the_planner_the_blocked_route_stops_with_a_reason() {
    let run = run_experiment(
        "cl-blocked-alone",
        &config("blocked.toml"),
        &["--without", "planner"],
    );
    let s = &run.summary;
    let clearance = s.min_true_clearance_m.expect("true clearance recorded");
    assert!(clearance > 0.0 && !s.collision, "collision: {clearance} m");
    assert!(s.limits_respected);
    assert!(!s.converged && !run.success, "{}", s.converged_reason);
    assert!(
        s.converged_reason.contains("route blocked") && s.converged_reason.contains("no planner"),
        "{}",
        s.converged_reason
    );
}

/// A block (model side only) where the taught view puts the camera: the
/// planner's answer is "goal in collision" (the thesis's virtual collision
/// at the open-loop goal), and a controller planning from the start stops
/// with that reason before the arm moves.
#[test]
fn a_goal_in_collision_is_refused_and_nothing_moves() {
    let at_goal = BLOCKED_OBSTACLES.replace(
        r#"{ name = "bar", size_m = [0.10, 0.06, 0.04], pose = { xyz_m = [-0.08, 0.52, 0.60], rot_deg = "" } },"#,
        r#"{ name = "at_the_goal", size_m = [0.12, 0.12, 0.12], pose = { xyz_m = [0.093, 0.423, 0.293], rot_deg = "" } },"#,
    );
    assert!(at_goal.contains("at_the_goal"));
    let scenario = scenario_variant(
        "conrod.toml",
        &[("[model.mpc]\n", &format!("{at_goal}[model.mpc]\n"))],
        &scratch("cl-goal-blocked-cfg"),
        "conrod_goal_blocked.toml",
    );
    let pipeline = config("pipeline-planned.toml");
    let run = run_experiment(
        "cl-goal-blocked",
        &scenario,
        &["--pipeline", pipeline.to_str().expect("utf8")],
    );
    let s = &run.summary;
    assert!(!run.success && !s.converged, "{}", s.converged_reason);
    assert!(
        s.converged_reason.contains("goal in collision"),
        "{}",
        s.converged_reason
    );
    assert_eq!(s.plans_followed, 0);
    let record = Record::open(&run.dir.join(common::record::RECORD_FILE)).expect("record");
    let states: Vec<_> = record.joint_states().map(|(_, js)| js.q_rad).collect();
    let (first, last) = (
        states.first().expect("states"),
        states.last().expect("states"),
    );
    let moved = (0..6)
        .map(|j| (last[j] - first[j]).abs())
        .fold(0.0, f64::max);
    assert!(moved < 1e-3, "the arm moved {moved} rad");
}

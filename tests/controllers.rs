//! The thesis's other controllers as the pipeline's `mpc` process
//! (`--replace mpc=...`, the same pipeline file): PBVS and 2 1/2-D converge
//! on the approach task, and IBVS on the half turn about the optical axis
//! stops with a stated reason instead of running on (thesis Fig. 3.2).
//! Every assertion is read back from the run record's summary.

use cavs_tests::config;
use cavs_tests::pipeline::{assert_converged_safely, run_experiment};

/// The controller process's log names the law that ran (not the MPC).
fn assert_law_ran(run: &cavs_tests::pipeline::Run, law: &str) {
    let log = std::fs::read_to_string(run.dir.join("mpc.log")).expect("controller log");
    assert!(
        log.contains(&format!("{law} running in namespace")),
        "the controller log is not {law}'s:\n{log}"
    );
    assert_eq!(run.summary.controller.as_deref(), Some(law));
}

#[test]
fn pbvs_replaces_mpc_and_converges_on_the_approach_task() {
    let run = run_experiment(
        "ctl-pbvs",
        &config("approach.toml"),
        &["--replace", "mpc=pbvs"],
    );
    assert_law_ran(&run, "pbvs");
    assert_converged_safely(&run);
}

#[test]
fn vs25d_replaces_mpc_and_converges_on_the_approach_task() {
    let run = run_experiment(
        "ctl-vs25d",
        &config("approach.toml"),
        &["--replace", "mpc=vs25d"],
    );
    assert_law_ran(&run, "vs25d");
    assert_converged_safely(&run);
}

#[test]
fn ibvs_on_a_half_turn_about_the_optical_axis_stops_with_a_reason() {
    let run = run_experiment(
        "ctl-ibvs-180",
        &config("rotate180.toml"),
        &["--replace", "mpc=ibvs"],
    );
    assert_law_ran(&run, "ibvs");
    let s = &run.summary;
    assert!(
        !s.converged,
        "ibvs converged on rotate180: {}",
        s.converged_reason
    );
    assert!(
        s.converged_reason.contains("joint limit") || s.converged_reason.contains("no progress"),
        "not a stated joint-limit or stall stop: {}",
        s.converged_reason
    );
    // Stopped by the controller in time: the measured joints stay inside
    // their limits and nothing collided.
    assert!(s.limits_respected && !s.collision, "{}", run.out);
}

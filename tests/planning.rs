//! The planning service as a real process: `planner serve` on its own
//! namespace answers `planning/plan` requests with a certified plan, and a
//! malformed request with BAD_REQUEST and its reason, then shuts down cleanly.

use std::time::{Duration, Instant};

use cavs_tests::{Proc, config, run_to_end, scratch, unique_ns};
use common::bus::{Bus, PlanCheck};
use common::config::Scenario;
use common::msg::{PlanRequest, Pose, plan_status, plan_uncertainty, read_text};

#[test]
fn planner_serves_plans_and_refuses_bad_requests() {
    let ns = unique_ns("plan");
    let dir = scratch("plan");
    let scenario = config("conrod.toml");
    let scenario_arg = scenario.to_str().expect("utf-8 path");
    let mut planner = Proc::spawn(
        "planner",
        &[
            "serve",
            "--ns",
            &ns,
            "--scenario",
            scenario_arg,
            "--vertices",
            "200",
        ],
        &dir,
    );
    let s = Scenario::load(&scenario).expect("conrod loads");
    let request = PlanRequest {
        q_start_rad: s.robot.q_start_rad,
        b_t_o: Pose::from_isometry(&s.model.object_pose.to_isometry().expect("bTo")),
        o_t_c_desired: Pose::from_isometry(&s.teach.camera_in_object.to_isometry().expect("oTc")),
        uncertainty: plan_uncertainty::CONFIGURED,
        delta: [0.0005, 0.0005, 0.0005, 0.002, 0.002, 0.002],
        ..PlanRequest::default()
    };
    let bus = Bus::open(&ns, "plan-test").expect("bus");
    let client = bus.client::<PlanCheck>().expect("client");
    // The roadmap is built before the service answers: retry until it does.
    let start = Instant::now();
    let response = loop {
        match client.call(&request, 0, Duration::from_secs(2)) {
            Ok(r) => break r,
            Err(e) => assert!(
                start.elapsed() < Duration::from_secs(60),
                "no answer: {e}; log:\n{}",
                planner.log_text()
            ),
        }
    };
    assert_eq!(
        response.status,
        plan_status::PLANNED,
        "{}",
        read_text(&response.reason)
    );
    let n = response.waypoints as usize;
    assert!(n >= 2);
    assert_eq!(response.path_rad[0], request.q_start_rad);
    assert_eq!(response.path_rad[n - 1], response.q_goal_rad);

    let mut bad = request;
    bad.o_t_c_desired.xyz_m[0] = f64::NAN;
    let refused = client
        .call(&bad, 0, Duration::from_secs(5))
        .expect("answer");
    assert_eq!(refused.status, plan_status::BAD_REQUEST);
    assert!(
        read_text(&refused.reason).contains("o_t_c_desired"),
        "{}",
        read_text(&refused.reason)
    );

    planner.signal(libc::SIGINT);
    let status = planner.wait(Duration::from_secs(10));
    assert!(status.success(), "{status}; log:\n{}", planner.log_text());
    let log = planner.log_text();
    assert!(
        log.contains("roadmap:") && log.contains("bad request"),
        "{log}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The planning tools on the conrod scene: the IK table names the chosen
/// solution (Fig. 5.4), every servoed goal lies in the nonlinear bounds
/// (Figs. 6.11-6.13), and a bad option is one line and a non-zero exit.
#[test]
fn planner_tools_report_ik_choice_and_bounds_that_hold() {
    let scenario = config("conrod.toml");
    let scenario_arg = scenario.to_str().expect("utf-8 path");
    let (status, out, err) = run_to_end(
        "planner",
        &["ik", "--scenario", scenario_arg],
        Duration::from_secs(60),
    );
    assert!(status.success(), "{err}");
    assert!(out.contains("8 geometric IK solutions"), "{out}");
    assert!(out.contains("<- most robustly visible"), "{out}");
    let (status, out, err) = run_to_end(
        "planner",
        &[
            "bounds",
            "--scenario",
            scenario_arg,
            "--samples",
            "40",
            "--draw",
            "uniform",
        ],
        Duration::from_secs(120),
    );
    assert!(status.success(), "{err}");
    let summary = out.lines().last().unwrap_or_default().to_string();
    assert!(
        summary.starts_with("40 servoed goals")
            && summary.contains("40 inside the nonlinear bounds"),
        "{out}"
    );
    // Figs. 5.8-5.10: the straight interpolation leaves the shrunk ROI, the
    // virtual-IBVS vertices make every segment certified.
    let (status, out, err) = run_to_end(
        "planner",
        &[
            "visible",
            "--scenario",
            scenario_arg,
            "--back-off-m",
            "0.1",
            "--roll-deg",
            "-57.3",
        ],
        Duration::from_secs(60),
    );
    assert!(status.success(), "{err}");
    assert!(
        out.contains("straight joint interpolation: LeavesView"),
        "{out}"
    );
    let segments: Vec<&str> = out
        .lines()
        .filter(|l| l.contains("segment certified"))
        .collect();
    assert!(
        segments.len() >= 2 && segments.iter().all(|l| l.ends_with("true")),
        "{out}"
    );
    let (status, _, err) = run_to_end(
        "planner",
        &["bounds", "--scenario", scenario_arg, "--k-sigma=-1"],
        Duration::from_secs(30),
    );
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("--k-sigma -1"), "{err}");
}

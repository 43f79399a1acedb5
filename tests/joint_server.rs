//! The joint server and jog as real processes on a unique namespace: targets
//! are reached, bad commands are rejected and flagged while the arm keeps its
//! last safe reference, and a killed command source makes the arm brake to
//! rest within its limits.

use std::time::Duration;

use cavs_tests::{Proc, config, scratch, unique_ns};
use common::bus::{Bus, Subscriber};
use common::config::Scenario;
use common::msg::{JointCommand, JointState, Joints, Status, joint_status, rejection};
use common::timing::now_ns;

const TIMEOUT: Duration = Duration::from_secs(60);

/// Collects every JointState until `until` says stop or `timeout` passes.
fn record(
    states: &Subscriber<JointState>,
    timeout: Duration,
    mut until: impl FnMut(&JointState) -> bool,
) -> Vec<JointState> {
    let end = now_ns() + timeout.as_nanos() as u64;
    let mut out = Vec::new();
    let mut done = false;
    while !done && now_ns() < end {
        states.wait(Duration::from_millis(50)).expect("wait");
        states
            .drain(|s| {
                out.push(*s);
                done |= until(s);
            })
            .expect("drain");
    }
    assert!(
        done,
        "condition not reached within {timeout:?} ({} states recorded)",
        out.len()
    );
    out
}

fn max_abs_diff(a: &Joints, b: &Joints) -> f64 {
    (0..6).map(|j| (a[j] - b[j]).abs()).fold(0.0, f64::max)
}

fn start_joint_server(ns: &str, dir: &std::path::Path) -> (Proc, Bus, Subscriber<JointState>) {
    let scenario = config("conrod.toml");
    let server = Proc::spawn(
        "joint-server",
        &[
            "--ns",
            ns,
            "--scenario",
            scenario.to_str().expect("utf8"),
            "--no-realtime",
        ],
        dir,
    );
    let bus = Bus::open(ns, "test").expect("bus");
    let states = bus.subscriber::<JointState>().expect("subscriber");
    record(&states, Duration::from_secs(20), |_| true);
    (server, bus, states)
}

#[test]
fn jog_reaches_targets_and_bad_commands_are_rejected_without_moving_the_arm() {
    let ns = unique_ns("js");
    let dir = scratch("js");
    let scenario = Scenario::load(&config("conrod.toml")).expect("conrod");
    let q0 = scenario.robot.q_start_rad;
    let targets: Vec<Joints> = vec![
        std::array::from_fn(|j| q0[j] + 0.05),
        std::array::from_fn(|j| q0[j] - 0.04),
        q0,
    ];
    let mut script = String::new();
    for t in &targets {
        script += &format!("[[waypoints]]\nq_rad = {t:?}\nduration_s = 2.0\ndwell_s = 0.6\n\n");
    }
    let script_path = dir.join("script.toml");
    std::fs::write(&script_path, script).expect("script");

    let (_server, bus, states) = start_joint_server(&ns, &dir);
    let scenario_path = config("conrod.toml");
    let mut jog = Proc::spawn(
        "jog",
        &[
            "--ns",
            &ns,
            "--scenario",
            scenario_path.to_str().expect("utf8"),
            "--script",
            script_path.to_str().expect("utf8"),
        ],
        &dir,
    );
    let mut recorded = Vec::new();
    let mut exit = None;
    while exit.is_none() {
        states.wait(Duration::from_millis(50)).expect("wait");
        states.drain(|s| recorded.push(*s)).expect("drain");
        exit = jog.child.try_wait().expect("try_wait");
        assert!(
            recorded.len() < 60_000,
            "jog did not finish; log:\n{}",
            jog.log_text()
        );
    }
    assert!(
        exit.is_some_and(|e| e.success()),
        "jog failed:\n{}",
        jog.log_text()
    );
    for (i, target) in targets.iter().enumerate() {
        let best = recorded
            .iter()
            .map(|s| max_abs_diff(&s.q_rad, target))
            .fold(f64::INFINITY, f64::min);
        assert!(best < 1e-3, "target {i} missed by {best} rad");
    }
    let seqs: Vec<u64> = recorded.iter().map(|s| s.header.seq).collect();
    assert!(
        seqs.windows(2).all(|w| w[1] == w[0] + 1),
        "joint states were lost"
    );

    // A NaN command and an out-of-limit command: rejected, flagged, and the
    // reference stays where it was. This publisher is a new commander: it
    // may command once jog's hold (the command age limit) has passed.
    std::thread::sleep(Duration::from_millis(600));
    let commands = bus.publisher::<JointCommand>().expect("publisher");
    let before = record(&states, Duration::from_secs(2), |_| true)
        .pop()
        .expect("state");
    let mut nan = JointCommand {
        q_target_rad: q0,
        duration_s: 0.5,
        ..Default::default()
    };
    nan.q_target_rad[2] = f64::NAN;
    let mut out_of_limits = JointCommand {
        q_target_rad: q0,
        duration_s: 5.0,
        ..Default::default()
    };
    out_of_limits.q_target_rad[2] = scenario.robot.q_max_rad[2] + 0.2;
    for (cmd, code) in [
        (nan, rejection::NOT_FINITE),
        (out_of_limits, rejection::TARGET_OUT_OF_LIMITS),
    ] {
        let rejected_before = record(&states, Duration::from_secs(2), |_| true)
            .pop()
            .expect("state")
            .commands_rejected;
        commands.publish(&cmd, 0).expect("publish");
        let after = record(&states, Duration::from_secs(2), |s| {
            s.commands_rejected > rejected_before
        });
        let flagged = after.last().expect("state");
        assert_eq!(
            flagged.last_rejection,
            code,
            "{}",
            rejection::name(flagged.last_rejection)
        );
        assert!(flagged.status_flags & joint_status::COMMAND_REJECTED != 0);
        let later = record(&states, Duration::from_secs(2), |s| {
            s.header.seq > flagged.header.seq + 300
        });
        for s in later.iter().chain(after.iter()) {
            assert!(
                max_abs_diff(&s.q_ref_rad, &before.q_ref_rad) < 1e-12,
                "reference moved after a rejected command"
            );
        }
    }
}

#[test]
fn killing_the_command_source_brakes_the_arm_to_rest_within_limits() {
    let ns = unique_ns("wd");
    let dir = scratch("wd");
    let scenario = Scenario::load(&config("conrod.toml")).expect("conrod");
    let (_server, _bus, states) = start_joint_server(&ns, &dir);
    let q0 = scenario.robot.q_start_rad;
    let mut far = q0;
    far[0] += 0.4;
    let to = far.map(|q| q.to_string()).join(",");
    let scenario_path = config("conrod.toml");
    let jog = Proc::spawn(
        "jog",
        &[
            "--ns",
            &ns,
            "--scenario",
            scenario_path.to_str().expect("utf8"),
            &format!("--to={to}"),
            "--duration-s",
            "6",
        ],
        &dir,
    );
    // Kill it mid-move, at speed.
    record(&states, TIMEOUT, |s| s.qd_ref_rad_s[0] > 0.05);
    jog.signal(libc::SIGKILL);
    let killed_at = now_ns();
    let after = record(&states, Duration::from_secs(15), |s| {
        s.status_flags & joint_status::AT_REST != 0 && s.qd_rad_s.iter().all(|v| v.abs() < 1e-3)
    });
    let qd_max = scenario.robot.scaled_qd_max_rad_s();
    let qdd_max = scenario.robot.qdd_max_rad_s2;
    let first_watchdog = after
        .iter()
        .find(|s| s.status_flags & joint_status::WATCHDOG != 0)
        .expect("watchdog flag");
    // 3 segment durations of 50 ms, plus scheduling slack.
    let delay_s = (first_watchdog.header.stamp_ns.saturating_sub(killed_at)) as f64 * 1e-9;
    assert!(delay_s < 0.5, "watchdog fired {delay_s} s after the kill");
    let mut speed = f64::INFINITY;
    for s in &after {
        for j in 0..6 {
            assert!(
                s.qd_ref_rad_s[j].abs() <= qd_max[j] + 1e-9,
                "velocity limit exceeded on q{}",
                j + 1
            );
            assert!(
                s.qdd_ref_rad_s2[j].abs() <= qdd_max[j] + 1e-9,
                "acceleration limit exceeded on q{}",
                j + 1
            );
            assert!(
                s.q_rad[j] >= scenario.robot.q_min_rad[j]
                    && s.q_rad[j] <= scenario.robot.q_max_rad[j]
            );
        }
        if s.status_flags & joint_status::BRAKING != 0 {
            // Braking never speeds up.
            assert!(s.qd_ref_rad_s[0].abs() <= speed + 1e-9);
            speed = s.qd_ref_rad_s[0].abs();
        }
    }
    let last = after.last().expect("state");
    assert!(
        last.q_ref_rad[0] < far[0],
        "the arm went on to the target instead of braking"
    );
}

/// One commander: while jog drives the arm, a second publisher's valid
/// command is refused with FOREIGN_SOURCE and the motion goes on; once jog
/// has stopped and its hold has passed, the second publisher takes over.
#[test]
fn a_second_publisher_is_refused_while_the_first_commands() {
    let ns = unique_ns("one");
    let dir = scratch("one");
    let scenario = Scenario::load(&config("conrod.toml")).expect("conrod");
    let (_server, bus, states) = start_joint_server(&ns, &dir);
    let q0 = scenario.robot.q_start_rad;
    let mut far = q0;
    far[0] += 0.3;
    let to = far.map(|q| q.to_string()).join(",");
    let scenario_path = config("conrod.toml");
    let mut jog = Proc::spawn(
        "jog",
        &[
            "--ns",
            &ns,
            "--scenario",
            scenario_path.to_str().expect("utf8"),
            &format!("--to={to}"),
            "--duration-s",
            "4",
        ],
        &dir,
    );
    let moving = record(&states, TIMEOUT, |s| s.qd_ref_rad_s[0] > 0.02);
    let now = *moving.last().expect("state");
    let intruder = bus.publisher::<JointCommand>().expect("publisher");
    let joint_status_reports = bus
        .subscriber_instance::<Status>("joint-server")
        .expect("status subscriber");
    // Valid on its own: stop where the reference is heading, at rest.
    let stop = JointCommand {
        q_target_rad: std::array::from_fn(|j| now.q_ref_rad[j] + 0.5 * now.qd_ref_rad_s[j]),
        duration_s: 1.0,
        ..Default::default()
    };
    let seq = intruder.publish(&stop, 0).expect("publish");
    // Refused, and reported on the joint server's status, not as a
    // rejection of jog's commands (jog would stop on that).
    let deadline = now_ns() + 3_000_000_000;
    let reported = loop {
        let line = joint_status_reports
            .latest()
            .expect("status")
            .map(|st| common::msg::read_text(&st.last_error).to_string())
            .filter(|l| l.contains("foreign_source"));
        if let Some(line) = line {
            break line;
        }
        assert!(now_ns() < deadline, "no FOREIGN_SOURCE report");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(
        reported.contains(&format!("code {}", rejection::FOREIGN_SOURCE)),
        "{reported}"
    );
    let during = record(&states, Duration::from_secs(1), |s| {
        s.header.seq > now.header.seq + 500
    });
    assert!(during.iter().all(|s| s.last_command_seq != seq));
    assert!(
        during
            .iter()
            .all(|s| s.commands_rejected == now.commands_rejected)
    );
    let exit = jog.wait(TIMEOUT);
    assert!(exit.success(), "jog was disturbed:\n{}", jog.log_text());
    let reached = record(&states, Duration::from_secs(2), |_| true);
    let at = reached.last().expect("state");
    assert!(
        max_abs_diff(&at.q_ref_rad, &far) < 1e-6,
        "jog's target not reached"
    );

    // Jog is gone; after its hold the next publisher is the commander.
    std::thread::sleep(Duration::from_millis(600));
    let hold = JointCommand {
        q_target_rad: at.q_ref_rad,
        duration_s: 0.5,
        ..Default::default()
    };
    let seq = intruder.publish(&hold, 0).expect("publish");
    let taken = record(&states, Duration::from_secs(2), |s| {
        s.last_command_seq == seq
    });
    let last = taken.last().expect("state");
    assert!(last.commands_accepted > at.commands_accepted);
}

//! Restart and resume with real processes: in a conrod run, each of the
//! camera, tracker, observer, recorder, collision service, controller and
//! joint server is SIGKILLed mid-approach; the launcher restarts it (restart
//! policy `on-failure`), the controller holds the arm at rest while its
//! input is missing and resumes when it returns (a restarted controller
//! starts over from the arm's state; a restarted joint server from the
//! arm's last measured state), and the run converges without collision or
//! limit violation.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use cavs_tests::{Proc, config, scratch, unique_ns};
use common::bus::Bus;
use common::msg::{ControlStatus, JointState, control_state};
use common::record::Record;

/// Pids of processes whose command line runs `binary` on namespace `ns`.
fn pids_of(binary: &str, ns: &str) -> Vec<i32> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return out;
    };
    for entry in entries.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmdline
            .split(|b| *b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        let runs_binary = args
            .first()
            .is_some_and(|a| a.ends_with(&format!("/{binary}")));
        let on_ns = args.windows(2).any(|w| w[0] == "--ns" && w[1] == ns);
        if runs_binary && on_ns {
            out.push(pid);
        }
    }
    out
}

fn wait_for(what: &str, timeout: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < timeout, "{what}: not within {timeout:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The run directory (the launcher's own log sits beside it).
fn run_dir(runs: &Path) -> Option<PathBuf> {
    std::fs::read_dir(runs)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .find(|p| p.is_dir())
}

fn kill_mid_approach_and_converge(service: &str) {
    let runs = scratch(&format!("restart-{service}"));
    let ns = unique_ns(&format!("rs-{service}"));
    let scenario = config("conrod.toml");
    let mut launcher = Proc::spawn(
        "launcher",
        &[
            "--scenario",
            scenario.to_str().expect("utf8"),
            "--runs-dir",
            runs.to_str().expect("utf8"),
            "--ns",
            &ns,
            "--timeout-s",
            "120",
        ],
        &runs,
    );
    // Mid-approach: the controller has been servoing for about 1.5 s (the
    // approach takes about 6 s); watched on the bus, not in the logs.
    let bus = Bus::open(&ns, "restart-test").expect("bus");
    let status = bus.subscriber::<ControlStatus>().expect("control status");
    let mut servoing_steps = 0;
    wait_for("servoing mid-approach", Duration::from_secs(90), || {
        let _ = status.wait(Duration::from_millis(50));
        status
            .drain(|c| servoing_steps += u32::from(c.state == control_state::SERVOING))
            .expect("drain");
        let ended = launcher.child.try_wait().ok().flatten();
        assert!(
            ended.is_none(),
            "the run ended first:\n{}",
            launcher.log_text()
        );
        servoing_steps >= 45
    });
    let pids = pids_of(service, &ns);
    assert_eq!(pids.len(), 1, "{service} on {ns}: {pids:?}");
    // SAFETY: kill(2) on a process of this test's own pipeline.
    unsafe { libc::kill(pids[0], libc::SIGKILL) };
    let status = launcher.wait(Duration::from_secs(150));
    let out = launcher.log_text();
    assert!(status.success(), "{service}: the run failed:\n{out}");
    assert!(
        out.contains(&format!("process `{service}` exited")),
        "{out}"
    );
    let dir = run_dir(&runs).expect("run dir");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"),
    )
    .expect("summary parses");
    assert_eq!(summary["converged"], true, "{service}: {summary}");
    let rms = summary["final_rms_px"].as_f64().expect("final RMS");
    assert!(rms <= 1.0, "{service}: final RMS {rms} px");
    assert_eq!(summary["collision"], false, "{service}");
    assert_eq!(summary["limits_respected"], true, "{service}");
    assert_eq!(
        summary["process_restarts"][service], 1,
        "{service}: {summary}"
    );
    if service == "recorder" {
        // The record holds the frames of both lives, and the messages sent
        // while no recorder ran show as sequence gaps.
        let log = std::fs::read_to_string(dir.join("recorder.log")).expect("recorder.log");
        assert!(log.contains("continuing the record"), "{log}");
        let missing = summary["sequence_gap_totals"]["missing"]
            .as_u64()
            .expect("gaps");
        assert!(missing > 0, "no gap counted: {summary}");
        let states = summary["message_counts"]["robot/joint_state"]
            .as_u64()
            .expect("count");
        assert!(states > 3000, "{states} joint states kept");
    } else if service == "joint-server" {
        // The new life starts where the arm is: no jump of the reference
        // or of the arm across the restart (at the 5 % velocity limits the
        // arm moves < 0.2 mrad per 1 kHz cycle; the start pose is > 0.1 rad away).
        let record = Record::open(&dir.join("record.cavsrec")).expect("record");
        let states: Vec<&JointState> = record.joint_states().map(|(_, s)| s).collect();
        let restarts = states
            .windows(2)
            .filter(|w| w[1].header.seq < w[0].header.seq)
            .count();
        assert!(restarts >= 1, "no second life in the record");
        let jump = |f: fn(&JointState) -> [f64; 6]| {
            states
                .windows(2)
                .map(|w| {
                    (0..6)
                        .map(|j| (f(w[1])[j] - f(w[0])[j]).abs())
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max)
        };
        let (ref_jump, q_jump) = (jump(|s| s.q_ref_rad), jump(|s| s.q_rad));
        assert!(ref_jump < 5e-3, "reference jumped {ref_jump} rad");
        assert!(q_jump < 5e-3, "arm jumped {q_jump} rad");
        let log = std::fs::read_to_string(dir.join("joint-server.log")).expect("log");
        assert!(
            log.contains("resuming from the arm's last measured state"),
            "{log}"
        );
        println!("joint-server: largest step of q_ref {ref_jump:.2e} rad, of q {q_jump:.2e} rad");
    } else if service == "mpc" {
        // The second controller owns the arm once the first is gone.
        let mpc = std::fs::read_to_string(dir.join("mpc.log")).expect("mpc.log");
        assert!(mpc.matches("mpc running").count() >= 2, "{mpc}");
    } else if service == "observer" {
        // The controller keeps its last pose; the new observer starts over by PnP.
        let log = std::fs::read_to_string(dir.join("observer.log")).expect("observer.log");
        assert!(log.matches("filter Initialised").count() >= 2, "{log}");
    } else {
        // Its features or collision answers stopped: the arm waited at rest.
        let mpc = std::fs::read_to_string(dir.join("mpc.log")).expect("mpc.log");
        assert!(
            mpc.contains("holding the arm at rest"),
            "{service}: no hold:\n{mpc}"
        );
    }
    println!(
        "{service}: killed, restarted, converged to {rms:.3} px in {} s",
        summary["time_to_converge_s"]
    );
}

/// One pipeline at a time: two would share the 2 cores of the CI machine.
static ONE_PIPELINE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn one_at_a_time(service: &str) {
    let _one = ONE_PIPELINE_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    kill_mid_approach_and_converge(service);
}

#[test]
fn a_killed_camera_is_restarted_and_the_run_converges() {
    one_at_a_time("camera");
}

#[test]
fn a_killed_tracker_is_restarted_and_the_run_converges() {
    one_at_a_time("tracker");
}

#[test]
fn a_killed_observer_is_restarted_and_the_run_converges() {
    one_at_a_time("observer");
}

#[test]
fn a_killed_recorder_is_restarted_and_continues_its_record() {
    one_at_a_time("recorder");
}

#[test]
fn a_killed_collision_service_is_restarted_and_the_run_converges() {
    one_at_a_time("dcc");
}

#[test]
fn a_killed_controller_is_restarted_and_the_run_converges() {
    one_at_a_time("mpc");
}

#[test]
fn a_killed_joint_server_resumes_where_the_arm_is() {
    one_at_a_time("joint-server");
}

//! The launcher behind `./run.sh` runs the demo pipeline (vision + jog demo
//! motion, recorded) to completion, logs every process into a fresh run
//! directory, writes the record and summary, and a swapped-in binary is
//! really the one that runs.

use std::time::Duration;

use cavs_tests::{config, run_to_end, scratch};

#[test]
fn demo_pipeline_plays_the_demo_records_it_and_exits_0() {
    let runs = scratch("runs");
    let (status, out, err) = run_to_end(
        "launcher",
        &[
            "--scenario",
            config("conrod.toml").to_str().expect("utf8"),
            "--pipeline",
            config("demo.toml").to_str().expect("utf8"),
            "--runs-dir",
            runs.to_str().expect("utf8"),
        ],
        Duration::from_secs(120),
    );
    assert!(status.success(), "launcher failed:\n{out}\n{err}");
    assert!(out.contains("run completed"), "{out}");
    let run_dirs: Vec<_> = std::fs::read_dir(&runs)
        .expect("runs dir")
        .flatten()
        .collect();
    assert_eq!(run_dirs.len(), 1);
    let dir = run_dirs[0].path();
    for file in [
        "joint-server.log",
        "jog.log",
        "scenario.toml",
        "pipeline.toml",
        "record.cavsrec",
        "summary.json",
        "index.html",
        "joints.png",
        "image_trajectories.png",
    ] {
        assert!(
            dir.join(file).is_file(),
            "{file} missing in {}",
            dir.display()
        );
    }
    let jog_log = std::fs::read_to_string(dir.join("jog.log")).expect("jog.log");
    assert!(jog_log.contains("reached the last target"), "{jog_log}");
    // No controller ran: the summary says so rather than claiming convergence.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
            .expect("summary.json parses");
    assert_eq!(
        summary["converged"],
        serde_json::Value::Bool(false),
        "{summary}"
    );
    assert!(out.contains("converged"), "summary not printed:\n{out}");
    let server_log = std::fs::read_to_string(dir.join("joint-server.log")).expect("log");
    assert!(
        server_log.contains("stopped at"),
        "joint server did not stop cleanly:\n{server_log}"
    );
}

#[test]
fn a_replaced_driver_that_fails_fails_the_run() {
    let runs = scratch("runs-fail");
    let (status, _out, err) = run_to_end(
        "launcher",
        &[
            "--scenario",
            config("conrod.toml").to_str().expect("utf8"),
            "--runs-dir",
            runs.to_str().expect("utf8"),
            "--pipeline",
            config("demo.toml").to_str().expect("utf8"),
            "--replace",
            "jog=/bin/false",
        ],
        Duration::from_secs(60),
    );
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("`jog`"), "{err}");
}

/// The teach step leaves the reference image and features matched to the
/// right model points; a user-supplied PNG with its joint configuration
/// gives the same features.
#[test]
fn teach_step_tracks_the_reference_and_accepts_a_user_image() {
    use common::config::Scenario;
    use common::reference::{ReferenceCapture, ReferenceFeatures};
    use common::robot::ArmModel;
    use nalgebra::Point3;

    let runs = scratch("runs-teach");
    let scenario_path = config("conrod.toml");
    let args = [
        "teach",
        "--scenario",
        scenario_path.to_str().expect("utf8"),
        "--runs-dir",
        runs.to_str().expect("utf8"),
    ];
    let (status, out, err) = run_to_end("launcher", &args, Duration::from_secs(60));
    assert!(status.success(), "teach failed:\n{out}\n{err}");
    let dir = std::fs::read_dir(&runs)
        .expect("runs")
        .flatten()
        .next()
        .expect("run dir")
        .path();
    let reference =
        ReferenceFeatures::load(&dir.join("reference_features.toml"), 10).expect("features");
    assert_eq!(reference.features.len(), 10);
    // Against the true projections at the capture configuration.
    let s = Scenario::load(&scenario_path).expect("conrod");
    let capture: ReferenceCapture =
        common::config::load_toml(&dir.join("reference_capture.toml")).expect("capture");
    let e_t_c = s.truth.e_t_c.to_isometry().expect("pose");
    let c_t_o = ArmModel::crs_a465()
        .camera_pose(&capture.q_rad, &e_t_c)
        .inverse()
        * s.truth.object_pose.to_isometry().expect("pose");
    for f in &reference.features {
        let p = s.truth.object_points_m[f.model_index as usize];
        let uv = s
            .truth
            .camera
            .project(&(c_t_o * Point3::from(p)))
            .expect("in front");
        let d = ((uv[0] - f.u_px).powi(2) + (uv[1] - f.v_px).powi(2)).sqrt();
        assert!(
            d < 0.5,
            "reference feature {} is {d:.2} px from its true image",
            f.model_index
        );
    }
    // The same image supplied by the user, with the configuration it was taken at.
    let png = dir.join("reference.png");
    let q = capture.q_rad.map(|v| v.to_string()).join(",");
    let runs2 = scratch("runs-teach-user");
    let args = [
        "teach",
        "--scenario",
        scenario_path.to_str().expect("utf8"),
        "--runs-dir",
        runs2.to_str().expect("utf8"),
        "--reference",
        png.to_str().expect("utf8"),
        &format!("--reference-q={q}"),
    ];
    let (status, out, err) = run_to_end("launcher", &args, Duration::from_secs(60));
    assert!(
        status.success(),
        "teach with a user image failed:\n{out}\n{err}"
    );
    assert!(out.contains("render-reference skipped"), "{out}");
    let dir2 = std::fs::read_dir(&runs2)
        .expect("runs")
        .flatten()
        .next()
        .expect("run dir")
        .path();
    let again =
        ReferenceFeatures::load(&dir2.join("reference_features.toml"), 10).expect("features");
    assert_eq!(again.features, reference.features);
}

/// A pipeline of the joint server, jog as the driver, and one service that
/// runs `script` (a shell command line) with the given restart keys.
fn restart_pipeline(dir: &std::path::Path, script: &str, restart_keys: &str) -> std::path::PathBuf {
    let text = format!(
        r#"[run]
timeout_s = 120.0
ready_timeout_s = 30.0
stop_grace_s = 2.0

[[process]]
name = "joint-server"
binary = "joint-server"
args = ["--ns", "{{ns}}", "--scenario", "{{scenario}}"]
role = "service"
wait_ready = true
stop_stage = 1
restart = "never"

[[process]]
name = "flaky"
binary = "/bin/sh"
args = ["-c", "{script}"]
role = "service"
{restart_keys}

[[process]]
name = "jog"
binary = "jog"
args = ["--ns", "{{ns}}", "--scenario", "{{scenario}}"]
role = "driver"
"#
    );
    let path = dir.join("restart-pipeline.toml");
    std::fs::write(&path, text).expect("pipeline");
    path
}

fn launch(
    pipeline: &std::path::Path,
    runs: &std::path::Path,
) -> (std::process::ExitStatus, String) {
    let (status, out, err) = run_to_end(
        "launcher",
        &[
            "--scenario",
            config("conrod.toml").to_str().expect("utf8"),
            "--pipeline",
            pipeline.to_str().expect("utf8"),
            "--runs-dir",
            runs.to_str().expect("utf8"),
        ],
        Duration::from_secs(120),
    );
    (status, format!("{out}\n{err}"))
}

#[test]
fn a_failed_service_is_restarted_and_the_run_carries_on() {
    let runs = scratch("runs-restart");
    // Fails once, then runs until the launcher stops it.
    let script = "test -e {run_dir}/once || { touch {run_dir}/once; exit 3; }; exec sleep 600";
    let pipeline = restart_pipeline(&runs, script, "restart_backoff_s = 0.2");
    let (status, out) = launch(&pipeline, &runs);
    assert!(status.success(), "{out}");
    assert!(
        out.contains("process `flaky` exited") && out.contains("restart 1 of 3"),
        "{out}"
    );
    assert!(out.contains("restarted 1x"), "{out}");
    assert!(out.contains("run completed"), "{out}");
}

#[test]
fn a_service_that_keeps_failing_fails_the_run_when_its_restarts_run_out() {
    let runs = scratch("runs-restart-out");
    let pipeline = restart_pipeline(
        &runs,
        "exit 4",
        "restart = \"on-failure\"\nmax_restarts = 2\nrestart_backoff_s = 0.1",
    );
    let (status, out) = launch(&pipeline, &runs);
    assert_eq!(status.code(), Some(1), "{out}");
    assert!(out.contains("restart 2 of 2"), "{out}");
    assert!(
        out.contains("`flaky` failed again after 2 restart(s)"),
        "{out}"
    );
    assert!(out.contains("restarted 2x"), "{out}");
}

#[test]
fn an_unknown_restart_policy_is_refused_naming_the_key() {
    let runs = scratch("runs-restart-bad");
    let pipeline = restart_pipeline(&runs, "exit 0", "restart = \"always\"");
    let (status, out) = launch(&pipeline, &runs);
    assert_eq!(status.code(), Some(2), "{out}");
    assert!(out.contains("restart") && out.contains("always"), "{out}");
}

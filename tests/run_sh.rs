//! The launcher behind `./run.sh` runs the default pipeline (joint server +
//! jog demo motion) to completion, logs every process into a fresh run
//! directory, and a swapped-in binary is really the one that runs.

use std::time::Duration;

use cavs_tests::{config, run_to_end, scratch};

#[test]
fn default_pipeline_plays_the_demo_and_exits_0() {
    let runs = scratch("runs");
    let (status, out, err) = run_to_end(
        "launcher",
        &[
            "--scenario",
            config("conrod.toml").to_str().expect("utf8"),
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
    ] {
        assert!(
            dir.join(file).is_file(),
            "{file} missing in {}",
            dir.display()
        );
    }
    let jog_log = std::fs::read_to_string(dir.join("jog.log")).expect("jog.log");
    assert!(jog_log.contains("reached the last target"), "{jog_log}");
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
            "--replace",
            "jog=/bin/false",
        ],
        Duration::from_secs(60),
    );
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("`jog`"), "{err}");
}

//! `./run.sh campaign --controllers mpc,ibvs` on one conrod world: both
//! controllers ran the same perturbed scenario (each as the pipeline's `mpc`
//! process), `campaign.json` names each run's controller, and the
//! comparison table (file and the end of the terminal output) has a row per
//! controller. Bad `--controllers` lists are one line and exit code 2.
//!
//! Needs the pipeline's binaries built (`cargo build --release --bins -p
//! launcher -p mpc -p ibvs -p camera -p tracker -p observer -p dcc -p
//! joint-server -p recorder -p planner -p report`).

use std::time::Duration;

use cavs_tests::pipeline::ONE_PIPELINE_AT_A_TIME;
use cavs_tests::{config, run_to_end, scratch};
use common::campaign::{Campaign, Comparison, Outcome, Perturbation, run_seed};
use common::config::Scenario;
use common::record::{RunSummary, SUMMARY_FILE};

#[test]
fn two_controllers_run_the_same_world_and_the_table_has_both() {
    let _one = ONE_PIPELINE_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let runs = scratch("compare");
    let scenario = config("conrod.toml");
    let (status, out, err) = run_to_end(
        "launcher",
        &[
            "campaign",
            "--scenario",
            scenario.to_str().expect("utf8"),
            "--controllers",
            "mpc,ibvs",
            "--runs",
            "1",
            "--seed",
            "5",
            "--runs-dir",
            runs.to_str().expect("utf8"),
            "--timeout-s",
            "60",
        ],
        Duration::from_secs(200),
    );
    let all = format!("{out}\n{err}");
    assert!(
        matches!(status.code(), Some(0 | 1)),
        "{status:?}, not a finished campaign:\n{all}"
    );
    let dirs: Vec<_> = std::fs::read_dir(&runs)
        .expect("runs dir")
        .flatten()
        .collect();
    assert_eq!(dirs.len(), 1, "{all}");
    let dir = dirs[0].path();
    let text = std::fs::read_to_string(dir.join("campaign.json")).expect("campaign.json");
    let c: Comparison = serde_json::from_str(&text).expect("a comparison");
    let names: Vec<&str> = c.controllers.iter().map(|k| k.name.as_str()).collect();
    assert_eq!(names, ["mpc", "ibvs"]);
    assert_eq!(
        (c.worlds, c.runs.len(), c.interrupted),
        (1, 2, false),
        "{all}"
    );
    // The same world for both: seed, perturbation, and the true pose in each
    // run's own scenario copy.
    let want = Perturbation::sample("thesis-6.7.4", run_seed(5, 1)).expect("known");
    let original = Scenario::load(&scenario).expect("conrod");
    let expected = want
        .apply(&original.truth.object_pose)
        .and_then(|p| p.to_isometry())
        .expect("pose");
    for (r, name) in c.runs.iter().zip(["mpc", "ibvs"]) {
        assert_eq!(r.controller, name);
        assert_eq!(r.run.run_dir, format!("{name}/run-01"));
        assert_eq!((r.run.index, r.run.seed), (1, run_seed(5, 1)));
        assert_eq!(r.run.perturbation, want);
        assert_ne!(r.run.outcome, Outcome::TeachFailed, "{r:?}\n{all}");
        let run_dir = dir.join(&r.run.run_dir);
        let copy = Scenario::load(&run_dir.join("scenario.toml")).expect("scenario copy");
        let got = copy.truth.object_pose.to_isometry().expect("pose");
        assert!((got.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert!(got.rotation.angle_to(&expected.rotation) < 1e-9);
        // The controller that ran is the one named: its status is recorded.
        let summary: RunSummary = serde_json::from_str(
            &std::fs::read_to_string(run_dir.join(SUMMARY_FILE)).expect("summary.json"),
        )
        .expect("summary parses");
        assert_eq!(summary.controller.as_deref(), Some(name), "{all}");
        assert!(r.joint_path_length_rad.is_some_and(|l| l > 0.0), "{r:?}");
        assert!(r.camera_path_length_m.is_some_and(|l| l > 0.0), "{r:?}");
        assert!(dir.join(format!("{name}/run-01.log")).is_file());
    }
    assert!(dir.join("run-01-scenario.toml").is_file());
    // campaign.json still reads as a campaign, each run with its controller.
    let plain: Campaign = serde_json::from_str(&text).expect("a campaign too");
    assert_eq!(plain.runs.len(), 2);
    let md = std::fs::read_to_string(dir.join("comparison.md")).expect("comparison.md");
    for name in ["mpc", "ibvs"] {
        assert_eq!(
            md.lines()
                .filter(|l| l.starts_with(&format!("| {name} | 1 | ")))
                .count(),
            1,
            "{md}"
        );
    }
    for file in ["comparison.png", "comparison.svg"] {
        assert!(dir.join(file).is_file(), "{file} missing:\n{all}");
    }
    assert!(!dir.join("campaign.md").exists());
    // The terminal output ends with the table: header, rule, mpc, ibvs.
    let tail: Vec<&str> = out.trim_end().lines().rev().take(4).collect();
    assert!(tail[0].starts_with("| ibvs | 1 | "), "{out}");
    assert!(tail[1].starts_with("| mpc | 1 | "), "{out}");
    assert!(
        tail[3].starts_with("| controller | runs | success |"),
        "{out}"
    );
    assert!(err.contains("campaign: run 1 of 1, ibvs: "), "{err}");
}

#[test]
fn bad_controller_lists_are_one_line_and_exit_2() {
    let runs = scratch("compare-bad");
    for (list, extra, expect) in [
        (
            "mpc,nosuchcontroller",
            None,
            "no controller binary `nosuchcontroller`",
        ),
        ("", None, "no controller named"),
        ("mpc,,ibvs", None, "entry 2 is empty"),
        ("mpc,ibvs,mpc", None, "`mpc` given twice"),
        ("./nowhere/ibvs", None, "no such file ./nowhere/ibvs"),
        ("ibvs", Some("mpc=ibvs"), "both choose the controller"),
    ] {
        let mut args = vec!["campaign", "--controllers", list];
        if let Some(r) = extra {
            args.extend(["--replace", r]);
        }
        args.extend(["--runs-dir", runs.to_str().expect("utf8")]);
        let (status, out, err) = run_to_end("launcher", &args, Duration::from_secs(30));
        assert_eq!(status.code(), Some(2), "{list}: {out}{err}");
        assert!(
            err.contains(expect) && err.trim().lines().count() == 1,
            "{list}: {err}"
        );
        assert!(out.is_empty(), "{list}: nothing started: {out}");
    }
    assert_eq!(
        std::fs::read_dir(&runs).expect("dir").count(),
        0,
        "no campaign directory for a refused list"
    );
}

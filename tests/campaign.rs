//! `./run.sh campaign` on three short sim65 runs: every run is a normal run
//! directory with its perturbed scenario, the perturbations are the seeded
//! ones (the same seed gives the same poses), and the campaign files say
//! what happened. Bad campaign options are one line and exit code 2.

use std::time::Duration;

use cavs_tests::{config, run_to_end, scratch};
use common::campaign::{Campaign, Outcome, Perturbation, run_seed};
use common::config::Scenario;

#[test]
fn three_seeded_runs_write_the_campaign_files() {
    let runs = scratch("campaign");
    let scenario = config("sim65.toml");
    let (status, out, err) = run_to_end(
        "launcher",
        &[
            "campaign",
            "--scenario",
            scenario.to_str().expect("utf8"),
            "--runs",
            "3",
            "--seed",
            "7",
            "--perturb",
            "thesis-6.7.4",
            "--runs-dir",
            runs.to_str().expect("utf8"),
            "--timeout-s",
            "120",
        ],
        Duration::from_secs(500),
    );
    let dirs: Vec<_> = std::fs::read_dir(&runs)
        .expect("runs dir")
        .flatten()
        .collect();
    assert_eq!(dirs.len(), 1, "{out}\n{err}");
    let dir = dirs[0].path();
    assert!(
        dir.to_string_lossy().ends_with("-campaign"),
        "{}",
        dir.display()
    );
    let campaign: Campaign = serde_json::from_str(
        &std::fs::read_to_string(dir.join("campaign.json")).expect("campaign.json"),
    )
    .expect("campaign.json parses");
    assert_eq!(campaign.runs.len(), 3, "{out}\n{err}");
    assert!(
        err.contains("campaign: run 3 of 3"),
        "no progress on stderr:\n{err}"
    );
    let original = Scenario::load(&scenario).expect("sim65");
    for (i, run) in campaign.runs.iter().enumerate() {
        let index = i + 1;
        assert_eq!(run.seed, run_seed(7, index));
        let want = Perturbation::sample("thesis-6.7.4", run.seed).expect("known");
        assert_eq!(run.perturbation, want);
        // The run's own scenario copy carries the perturbed TRUE pose; the
        // rough pose (the model's belief) is untouched.
        let run_dir = dir.join(&run.run_dir);
        for file in [
            "scenario.toml",
            "summary.json",
            "record.cavsrec",
            "index.html",
        ] {
            assert!(
                run_dir.join(file).is_file(),
                "{file} missing in {}",
                run_dir.display()
            );
        }
        let copy = Scenario::load(&run_dir.join("scenario.toml")).expect("scenario copy");
        let got = copy.truth.object_pose.to_isometry().expect("pose");
        let applied = want.apply(&original.truth.object_pose).expect("applies");
        let expected = applied.to_isometry().expect("pose");
        assert!((got.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert!(got.rotation.angle_to(&expected.rotation) < 1e-9);
        assert_eq!(copy.model.object_pose, original.model.object_pose);
        assert!(
            run.outcome == Outcome::Converged || run.outcome == Outcome::Stopped,
            "run {index}: {run:?}\n{err}"
        );
    }
    assert_eq!(campaign.totals.runs, 3);
    assert_eq!(campaign.totals.collisions, 0);
    assert!(campaign.totals.passed, "{:?}", campaign.totals);
    assert!(status.success(), "campaign failed:\n{out}\n{err}");
    for file in ["campaign.md", "campaign.png", "campaign.svg"] {
        assert!(dir.join(file).is_file(), "{file} missing");
    }
    let md = std::fs::read_to_string(dir.join("campaign.md")).expect("campaign.md");
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        2 + 1 + 3,
        "{md}"
    );
}

#[test]
fn bad_campaign_options_are_one_line_and_exit_2() {
    let runs = scratch("campaign-bad");
    for (args, expect) in [
        (
            vec!["campaign", "--perturb", "wobble"],
            "unknown perturbation",
        ),
        (vec!["campaign", "--runs", "0"], "--runs 0"),
    ] {
        let mut all = args.clone();
        all.extend(["--runs-dir", runs.to_str().expect("utf8")]);
        let (status, _out, err) = run_to_end("launcher", &all, Duration::from_secs(30));
        assert_eq!(status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(expect) && err.trim().lines().count() == 1,
            "{args:?}: {err}"
        );
    }
}

//! One full pipeline run as `./run.sh` runs it, and what a user relies on
//! after a successful one. Runs take one at a time: two at once would share
//! the 2 cores of the CI machine.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

use common::record::{RunSummary, summarize_run_dir};

use crate::{run_to_end, scratch, unique_ns};

/// Runs of one test binary take turns.
pub static ONE_PIPELINE_AT_A_TIME: Mutex<()> = Mutex::new(());

pub struct Run {
    pub success: bool,
    pub out: String,
    pub dir: PathBuf,
    pub summary: RunSummary,
}

pub fn run_experiment(tag: &str, scenario: &Path, extra: &[&str]) -> Run {
    let _one = ONE_PIPELINE_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let runs = scratch(tag);
    let ns = unique_ns(tag);
    let mut args = vec![
        "--scenario",
        scenario.to_str().expect("utf8"),
        "--runs-dir",
        runs.to_str().expect("utf8"),
        "--ns",
        &ns,
        "--timeout-s",
        "150",
    ];
    args.extend_from_slice(extra);
    let (status, out, err) = run_to_end("launcher", &args, Duration::from_secs(240));
    let dirs: Vec<_> = std::fs::read_dir(&runs)
        .expect("runs dir")
        .flatten()
        .collect();
    assert_eq!(dirs.len(), 1, "{out}\n{err}");
    let dir = dirs[0].path();
    let summary =
        summarize_run_dir(&dir).unwrap_or_else(|e| panic!("no summary: {e}\n{out}\n{err}"));
    println!("{}", summary.to_text());
    Run {
        success: status.success(),
        out: format!("{out}\n{err}"),
        dir,
        summary,
    }
}

/// What a user relies on after a successful run of the experiment.
pub fn assert_converged_safely(run: &Run) {
    let s = &run.summary;
    assert!(run.success, "run failed:\n{}", run.out);
    assert!(s.converged, "not converged: {}", s.converged_reason);
    let rms = s.final_rms_px.expect("final RMS");
    assert!(rms <= 1.0, "final RMS {rms} px");
    let clearance = s.min_true_clearance_m.expect("true clearance recorded");
    assert!(clearance > 0.0 && !s.collision, "collision: {clearance} m");
    assert!(
        s.limits_respected,
        "limits: {:?} {:?}",
        s.max_joint_limit_ratio, s.max_velocity_limit_ratio
    );
    assert!(s.max_joint_limit_ratio.is_some_and(|r| r <= 1.0));
    assert!(s.max_velocity_limit_ratio.is_some_and(|r| r <= 1.0));
    assert_eq!(s.fov_exits, 0, "a feature left the frame");
    for file in [
        "summary.json",
        "reference.png",
        "index.html",
        "camera_path.png",
    ] {
        assert!(
            run.dir.join(file).is_file(),
            "{file} missing in {}",
            run.dir.display()
        );
    }
    // The summary was printed by run.sh itself.
    assert!(run.out.contains("converged"), "{}", run.out);
}

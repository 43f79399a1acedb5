//! One campaign run: this launcher started again as a child (`run
//! --run-dir-name NAME`) in its own process group, then judged from its run
//! directory's `summary.json` and its exit status.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};

use common::bus::take_shutdown_request;
use common::campaign::{CampaignRun, Outcome, Perturbation};
use common::record::{RunSummary, SUMMARY_FILE};
use common::reference::REFERENCE_FEATURES_FILE;

use super::POLL;

/// One run: the launcher as a child in its own process group, its output in
/// `NAME.log`.
pub(super) fn run_one(
    launcher: &Path,
    dir: &Path,
    name: &str,
    scenario: &Path,
    options: &[String],
    stop_after: &mut bool,
) -> Result<ExitStatus, String> {
    use std::os::unix::process::CommandExt;
    let log_path = dir.join(format!("{name}.log"));
    let log =
        std::fs::File::create(&log_path).map_err(|e| format!("{}: {e}", log_path.display()))?;
    let err = log
        .try_clone()
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    let mut child: Child = Command::new(launcher)
        .arg("run")
        .arg("--scenario")
        .arg(scenario)
        .arg("--runs-dir")
        .arg(dir)
        .arg("--run-dir-name")
        .arg(name)
        .args(options)
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err)
        .process_group(0)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", launcher.display()))?;
    let mut warned = *stop_after;
    loop {
        if let Some(status) = child
            .try_wait()
            .map_err(|e| format!("waiting for a run: {e}"))?
        {
            return Ok(status);
        }
        if take_shutdown_request() {
            if warned {
                eprintln!("campaign: interrupting the run in progress");
                // SAFETY: a plain kill(2) of the child's process group.
                unsafe { libc::kill(-(child.id() as i32), libc::SIGINT) };
            } else {
                eprintln!("campaign: Ctrl-C: stopping after this run (again: interrupt it)");
                warned = true;
            }
            *stop_after = true;
        }
        std::thread::sleep(POLL);
    }
}

fn last_error_line(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    text.lines()
        .rev()
        .find(|l| l.starts_with("run.sh") || l.contains("error") || l.contains("failed"))
        .or_else(|| text.lines().rev().find(|l| !l.trim().is_empty()))
        .unwrap_or("no output")
        .trim()
        .to_string()
}

/// The run's outcome from its directory `dir/name` and exit status, and its
/// summary when it wrote one.
pub(super) fn judge(
    index: usize,
    seed: u64,
    perturbation: Perturbation,
    dir: &Path,
    name: &str,
    status: ExitStatus,
) -> (CampaignRun, Option<RunSummary>) {
    let run_dir: PathBuf = dir.join(name);
    let summary: Option<RunSummary> = std::fs::read_to_string(run_dir.join(SUMMARY_FILE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let taught = run_dir.join(REFERENCE_FEATURES_FILE).is_file();
    let mut run = CampaignRun {
        index,
        seed,
        perturbation,
        run_dir: name.to_string(),
        exit_code: status.code(),
        outcome: Outcome::Failed,
        converged: false,
        reason: String::new(),
        time_to_converge_s: None,
        final_rms_px: None,
        min_true_clearance_m: None,
        collision: false,
        limits_respected: false,
        fov_exits: 0,
        time_optimal_bound_s: None,
        convergence_ratio: None,
        commands_rejected: 0,
        pipeline_latency_p99_ms: None,
        faults: None,
        process_restarts: 0,
    };
    let Some(s) = summary else {
        run.reason = last_error_line(&dir.join(format!("{name}.log")));
        if !taught {
            run.outcome = Outcome::TeachFailed;
            run.limits_respected = true;
        }
        return (run, None);
    };
    run.outcome = if s.converged {
        Outcome::Converged
    } else if s.converged_reason.starts_with("stopped") {
        Outcome::Stopped
    } else {
        Outcome::Failed
    };
    run.converged = s.converged;
    run.reason = s.converged_reason.clone();
    run.time_to_converge_s = s.time_to_converge_s;
    run.final_rms_px = s.final_rms_px;
    run.min_true_clearance_m = s.min_true_clearance_m;
    run.collision = s.collision;
    run.limits_respected = s.limits_respected;
    run.fov_exits = s.fov_exits;
    run.time_optimal_bound_s = s.time_optimal_bound_s;
    run.convergence_ratio = s.convergence_ratio;
    run.commands_rejected = s.commands_rejected.values().sum();
    run.pipeline_latency_p99_ms = s.pipeline_latency_ms.map(|l| l.p99);
    run.process_restarts = s.process_restarts.values().sum();
    (run, Some(s))
}

pub(super) fn describe(r: &CampaignRun) -> String {
    let mut line = match r.outcome {
        Outcome::Converged => format!(
            "converged in {:.2} s (bound {:.2} s)",
            r.time_to_converge_s.unwrap_or(f64::NAN),
            r.time_optimal_bound_s.unwrap_or(f64::NAN)
        ),
        Outcome::Stopped => format!("stopped: {}", r.reason),
        Outcome::TeachFailed => format!("teach failed: {}", r.reason),
        Outcome::Failed => format!("FAILED (exit {:?}): {}", r.exit_code, r.reason),
    };
    if r.collision {
        line.push_str(", COLLISION");
    }
    if !r.limits_respected && r.outcome != Outcome::TeachFailed {
        line.push_str(", LIMITS VIOLATED");
    }
    line
}

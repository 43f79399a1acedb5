//! `./run.sh campaign`: many runs of one scenario, each with the true object
//! pose perturbed, in sequence, each a normal run (this launcher started
//! again as a child) in `runs/<stamp>-campaign/run-NN/`. Writes
//! `campaign.json`, `campaign.md` and the plot (`report --campaign`).
//!
//! Ctrl-C: the run in progress is finished (its child sits in its own process
//! group, so the terminal's SIGINT does not reach it), then the files are
//! written; a second Ctrl-C interrupts that run too.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::Duration;

use common::bus::take_shutdown_request;
use common::campaign::{
    self, CAMPAIGN_FILE, CAMPAIGN_TABLE_FILE, Campaign, CampaignRun, FaultSample, Outcome,
    Perturbation, sample_faults,
};
use common::config::PoseSpec;
use common::record::{RunSummary, SUMMARY_FILE};
use common::reference::REFERENCE_FEATURES_FILE;

/// What the campaign needs besides the per-run options.
pub struct CampaignPlan<'a> {
    pub scenario: &'a Path,
    pub runs_dir: &'a Path,
    pub runs: usize,
    pub seed: u64,
    pub perturb: &'a str,
    /// `--faults`: `none` or `random` (drops, an occlusion, a delay spike
    /// and one SIGKILL per run).
    pub faults: &'a str,
    /// The pipeline's process names: the SIGKILL picks one.
    pub processes: Vec<String>,
    /// Options every run gets (`--pipeline P`, `--replace A=B`, ...).
    pub run_options: Vec<String>,
    /// `--set` edits, applied to every run's perturbed scenario copy.
    pub settings: &'a [(String, String)],
    pub bin_dir: &'a Path,
}

const POLL: Duration = Duration::from_millis(200);

/// Runs the campaign; returns the exit code (0 pass, 1 fail, 2 bad input,
/// 130 interrupted).
pub fn run(plan: &CampaignPlan) -> i32 {
    if plan.runs == 0 {
        eprintln!("run.sh campaign: --runs 0: expected at least one run");
        return 2;
    }
    if let Err(e) = Perturbation::sample(plan.perturb, 0) {
        eprintln!("run.sh campaign: {e}");
        return 2;
    }
    let (table, truth_pose) = match load_scenario_table(plan.scenario) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("run.sh campaign: {e}");
            return 2;
        }
    };
    let feature_count = table
        .get("truth")
        .and_then(|t| t.get("object_points_m"))
        .and_then(toml::Value::as_array)
        .map_or(0, Vec::len);
    if let Err(e) = sample_faults(plan.faults, 0, feature_count, &plan.processes) {
        eprintln!("run.sh campaign: {e}");
        return 2;
    }
    let stamp = chrono::Utc::now().format("%Y%m%d-%H%M%S").to_string();
    let dir = crate::run_dir::make_run_dir(plan.runs_dir, &format!("{stamp}-campaign"));
    println!("campaign directory: {}", dir.display());
    let launcher = plan.bin_dir.join("launcher");
    let mut runs = Vec::new();
    let mut interrupted = false;
    let mut stop_after = false;
    for index in 1..=plan.runs {
        let seed = campaign::run_seed(plan.seed, index);
        let name = format!("run-{index:02}");
        let perturbation = match Perturbation::sample(plan.perturb, seed) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("run.sh campaign: {e}");
                return 2;
            }
        };
        let faults = match sample_faults(plan.faults, seed, feature_count, &plan.processes) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("run.sh campaign: {e}");
                return 2;
            }
        };
        let scenario_copy = dir.join(format!("{name}-scenario.toml"));
        let written = write_perturbed(
            &table,
            &truth_pose,
            &perturbation,
            faults.as_ref(),
            plan.settings,
            &scenario_copy,
        )
        .and_then(|()| {
            common::config::Scenario::load(&scenario_copy)
                .map(|_| ())
                .map_err(|e| e.to_string())
        });
        if let Err(e) = written {
            eprintln!("run.sh campaign: {e}");
            return 2;
        }
        eprintln!(
            "campaign: run {index} of {} (seed {seed}, dxyz {:.1} {:.1} {:.1} mm, dzyx {:.1} {:.1} {:.1} deg) ...",
            plan.runs,
            perturbation.dxyz_m[0] * 1e3,
            perturbation.dxyz_m[1] * 1e3,
            perturbation.dxyz_m[2] * 1e3,
            perturbation.dzyx_deg[0],
            perturbation.dzyx_deg[1],
            perturbation.dzyx_deg[2],
        );
        let mut options = plan.run_options.clone();
        if let Some(f) = &faults {
            eprintln!("campaign: run {index} faults: {}", f.describe());
            if let (Some(p), Some(t)) = (&f.kill_process, f.kill_after_s) {
                options.extend(["--kill".to_string(), format!("{p}@{t:.3}")]);
            }
        }
        let status = match run_one(
            &launcher,
            &dir,
            &name,
            &scenario_copy,
            &options,
            &mut stop_after,
        ) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("run.sh campaign: {e}");
                return 1;
            }
        };
        let mut run = judge(index, seed, perturbation, &dir, &name, status);
        run.faults = faults;
        eprintln!("campaign: run {index} of {}: {}", plan.runs, describe(&run));
        runs.push(run);
        if take_shutdown_request() || stop_after || status.code() == Some(130) {
            interrupted = index < plan.runs;
            break;
        }
    }
    let scenario_name = plan
        .scenario
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let totals = campaign::totals(&runs);
    let result = Campaign {
        scenario: scenario_name,
        perturbation: plan.perturb.to_string(),
        faults: plan.faults.to_string(),
        seed: plan.seed,
        run_options: plan
            .run_options
            .iter()
            .cloned()
            .chain(
                plan.settings
                    .iter()
                    .flat_map(|(k, v)| ["--set".to_string(), format!("{k}={v}")]),
            )
            .collect(),
        interrupted,
        runs,
        totals,
    };
    if let Err(e) = write_files(&dir, &result) {
        eprintln!("run.sh campaign: {e}");
        return 1;
    }
    plot(plan.bin_dir, &dir);
    print!("{}", campaign::markdown(&result));
    println!("campaign: {}", dir.join(CAMPAIGN_TABLE_FILE).display());
    if interrupted {
        eprintln!(
            "campaign interrupted after {} of {} runs",
            result.runs.len(),
            plan.runs
        );
        130
    } else if result.totals.passed {
        println!("campaign passed");
        0
    } else {
        eprintln!("campaign failed: a run failed, collided or left the limits (see the table)");
        1
    }
}

/// The scenario as a TOML table and its `[truth] object_pose`.
fn load_scenario_table(path: &Path) -> Result<(toml::Table, PoseSpec), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let table: toml::Table = text
        .parse()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let pose = table
        .get("truth")
        .and_then(|t| t.get("object_pose"))
        .ok_or_else(|| format!("{}: no [truth] object_pose to perturb", path.display()))?
        .clone()
        .try_into::<PoseSpec>()
        .map_err(|e| format!("{}: key `truth.object_pose`: {e}", path.display()))?;
    Ok((table, pose))
}

fn write_perturbed(
    table: &toml::Table,
    truth_pose: &PoseSpec,
    perturbation: &Perturbation,
    faults: Option<&FaultSample>,
    settings: &[(String, String)],
    out: &Path,
) -> Result<(), String> {
    let pose = perturbation.apply(truth_pose)?;
    let mut table = table.clone();
    crate::overrides::apply(&mut table, settings)?;
    let value = toml::Value::try_from(&pose).map_err(|e| format!("cannot encode a pose: {e}"))?;
    if let Some(truth) = table.get_mut("truth").and_then(toml::Value::as_table_mut) {
        truth.insert("object_pose".into(), value);
        if let Some(f) = faults {
            let value = toml::Value::try_from(&f.faults)
                .map_err(|e| format!("cannot encode the faults: {e}"))?;
            truth.insert("faults".into(), value);
        }
    }
    let text = toml::to_string(&table).map_err(|e| format!("cannot encode the scenario: {e}"))?;
    let mut header = format!(
        "# Campaign copy: [truth] object_pose perturbed by dxyz_m = {:?}, dzyx_deg = {:?}\n",
        perturbation.dxyz_m, perturbation.dzyx_deg
    );
    for (k, v) in settings {
        header.push_str(&format!("# --set {k}={v}\n"));
    }
    std::fs::write(out, header + &text).map_err(|e| format!("{}: {e}", out.display()))
}

/// One run: the launcher as a child in its own process group, its output in
/// `NAME.log`.
fn run_one(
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

/// The run's outcome from its directory and exit status.
fn judge(
    index: usize,
    seed: u64,
    perturbation: Perturbation,
    dir: &Path,
    name: &str,
    status: ExitStatus,
) -> CampaignRun {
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
        return run;
    };
    run.outcome = if s.converged {
        Outcome::Converged
    } else if s.converged_reason.starts_with("stopped") {
        Outcome::Stopped
    } else {
        Outcome::Failed
    };
    run.converged = s.converged;
    run.reason = s.converged_reason;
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
    run
}

fn describe(r: &CampaignRun) -> String {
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

fn write_files(dir: &Path, c: &Campaign) -> Result<(), String> {
    let json = dir.join(CAMPAIGN_FILE);
    let text =
        serde_json::to_string_pretty(c).map_err(|e| format!("cannot encode the campaign: {e}"))?;
    std::fs::write(&json, text + "\n").map_err(|e| format!("{}: {e}", json.display()))?;
    let md = dir.join(CAMPAIGN_TABLE_FILE);
    std::fs::write(&md, campaign::markdown(c)).map_err(|e| format!("{}: {e}", md.display()))
}

/// The time-to-converge CDF and outcome counts (`report --campaign`); a
/// failing plot is said, but does not fail the campaign.
fn plot(bin_dir: &Path, dir: &Path) {
    let binary = bin_dir.join("report");
    match Command::new(&binary)
        .arg("--quiet")
        .arg("--campaign")
        .arg(dir)
        .status()
    {
        Ok(s) if s.success() => println!("plot:     {}", dir.join("campaign.png").display()),
        Ok(s) => eprintln!("run.sh campaign: {} exited with {s}", binary.display()),
        Err(e) => eprintln!("run.sh campaign: cannot run {}: {e}", binary.display()),
    }
}

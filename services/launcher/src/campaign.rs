//! `./run.sh campaign`: many runs of one scenario, each with the true object
//! pose perturbed, in sequence, each a normal run (this launcher started
//! again as a child, [`child`]) in `runs/<stamp>-campaign/run-NN/`. Writes
//! `campaign.json`, `campaign.md` and the plot (`report --campaign`).
//!
//! `--controllers mpc,ibvs,...` ([`compare`]) compares controllers on the
//! same worlds: world i (seed `run_seed(seed, i)`, its perturbed pose and its
//! `--faults`) is written once, as `run-NN-scenario.toml`, and every
//! controller's run i starts from that file (same `--kill` too), the
//! controller swapped in for the pipeline's `mpc` process by `--replace
//! mpc=BINARY`. World after world, each world's controllers in list order:
//!
//! ```text
//! runs/<stamp>-campaign/
//!   campaign.json          every run with its "controller" (common::campaign::Comparison)
//!   comparison.md          one row per controller, then the worlds side by side
//!   comparison.png, .svg   time-to-converge CDF per controller, success-rate bars
//!   run-01-scenario.toml   world 1, shared by every controller's run 1
//!   mpc/run-01/            mpc's run 1: a normal run directory
//!   mpc/run-01.log         its launcher output
//!   ibvs/run-01/ ...       the next controller's run 1, then world 2, ...
//! ```
//!
//! A controller is a binary beside the launcher or a path (labelled by its
//! file name); an unknown one is refused before anything runs. Without
//! `--controllers`, none of this: the files above are `campaign.md` and
//! `campaign.png`, the runs `run-NN/` and `run-NN.log`.
//!
//! Ctrl-C: the run in progress is finished (its child sits in its own process
//! group, so the terminal's SIGINT does not reach it), then the files are
//! written; a second Ctrl-C interrupts that run too.

mod child;
mod compare;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use common::bus::take_shutdown_request;
use common::campaign::{
    self, CAMPAIGN_FILE, CAMPAIGN_TABLE_FILE, Campaign, CampaignRun, Comparison, Controller,
    FaultSample, Perturbation, sample_faults,
};
use common::config::PoseSpec;
use common::record::RunSummary;

use child::{describe, judge, run_one};
use compare::CONTROLLER_PROCESS;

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
    /// `--controllers LIST`: compare these controllers on the same worlds.
    pub controllers: Option<&'a str>,
    /// The pipeline's process names: the SIGKILL picks one.
    pub processes: Vec<String>,
    /// The processes `--replace` swaps (none may be the controller when
    /// comparing controllers).
    pub replaced: Vec<String>,
    /// Options every run gets (`--pipeline P`, `--replace A=B`, ...).
    pub run_options: Vec<String>,
    /// `--set` edits, applied to every run's perturbed scenario copy.
    pub settings: &'a [(String, String)],
    pub bin_dir: &'a Path,
}

const POLL: Duration = Duration::from_millis(200);

/// A finished run: its controller (when comparing), outcome and summary.
struct Done<'a> {
    controller: Option<&'a Controller>,
    run: CampaignRun,
    summary: Option<RunSummary>,
}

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
    let controllers = plan.controllers.map(|list| {
        compare::check_pipeline(&plan.processes, &plan.replaced)
            .and_then(|()| compare::parse_controllers(list, plan.bin_dir))
    });
    let controllers = match controllers.transpose() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("run.sh campaign: {e}");
            return 2;
        }
    };
    let stamp = chrono::Utc::now().format("%Y%m%d-%H%M%S").to_string();
    let dir = crate::run_dir::make_run_dir(plan.runs_dir, &format!("{stamp}-campaign"));
    println!("campaign directory: {}", dir.display());
    // One pass per world without --controllers, one per controller with.
    let arms: Vec<Option<&Controller>> = match &controllers {
        None => vec![None],
        Some(list) => list.iter().map(Some).collect(),
    };
    for c in arms.iter().flatten() {
        let sub = dir.join(&c.name);
        if let Err(e) = std::fs::create_dir_all(&sub) {
            eprintln!("run.sh campaign: cannot create {}: {e}", sub.display());
            return 1;
        }
    }
    let launcher = plan.bin_dir.join("launcher");
    let mut done: Vec<Done> = Vec::new();
    let mut interrupted = false;
    let mut stop_after = false;
    'worlds: for index in 1..=plan.runs {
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
        for (k, arm) in arms.iter().enumerate() {
            let mut options = options.clone();
            let (runs_dir, label) = match arm {
                None => (dir.clone(), String::new()),
                Some(c) => {
                    options.extend([
                        "--replace".to_string(),
                        format!("{CONTROLLER_PROCESS}={}", c.binary),
                    ]);
                    (dir.join(&c.name), format!(", {}", c.name))
                }
            };
            let status = match run_one(
                &launcher,
                &runs_dir,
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
            let (mut run, summary) = judge(index, seed, perturbation, &runs_dir, &name, status);
            run.faults = faults.clone();
            if let Some(c) = arm {
                run.run_dir = format!("{}/{name}", c.name);
            }
            eprintln!(
                "campaign: run {index} of {}{label}: {}",
                plan.runs,
                describe(&run)
            );
            done.push(Done {
                controller: *arm,
                run,
                summary,
            });
            if take_shutdown_request() || stop_after || status.code() == Some(130) {
                interrupted = index < plan.runs || k + 1 < arms.len();
                break 'worlds;
            }
        }
    }
    let scenario_name = plan
        .scenario
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let runs: Vec<CampaignRun> = done.iter().map(|d| d.run.clone()).collect();
    let totals = campaign::totals(&runs);
    let run_options: Vec<String> = plan
        .run_options
        .iter()
        .cloned()
        .chain(
            plan.settings
                .iter()
                .flat_map(|(k, v)| ["--set".to_string(), format!("{k}={v}")]),
        )
        .collect();
    if let Some(controllers) = controllers.as_deref() {
        let runs: Vec<_> = done
            .iter()
            .filter_map(|d| {
                let c = d.controller?;
                Some(compare::compared(c, d.run.clone(), d.summary.as_ref()))
            })
            .collect();
        let result = Comparison {
            scenario: scenario_name,
            perturbation: plan.perturb.to_string(),
            seed: plan.seed,
            run_options,
            faults: plan.faults.to_string(),
            comparison: campaign::compare::controller_rows(controllers, &runs),
            worlds: plan.runs,
            interrupted,
            runs,
            totals,
            controllers: controllers.to_vec(),
        };
        let asked = plan.runs * result.controllers.len();
        return compare::finish(&result, &dir, plan.bin_dir, asked);
    }
    let result = Campaign {
        scenario: scenario_name,
        perturbation: plan.perturb.to_string(),
        faults: plan.faults.to_string(),
        seed: plan.seed,
        run_options,
        interrupted,
        runs,
        totals,
    };
    if let Err(e) = write_files(&dir, &result) {
        eprintln!("run.sh campaign: {e}");
        return 1;
    }
    plot(plan.bin_dir, &dir, "campaign");
    print!("{}", campaign::markdown(&result));
    println!("campaign: {}", dir.join(CAMPAIGN_TABLE_FILE).display());
    verdict(
        interrupted,
        result.runs.len(),
        plan.runs,
        result.totals.passed,
    )
}

/// Says how the campaign ended; returns its exit code.
fn verdict(interrupted: bool, done: usize, asked: usize, passed: bool) -> i32 {
    if interrupted {
        eprintln!("campaign interrupted after {done} of {asked} runs");
        130
    } else if passed {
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

fn write_files(dir: &Path, c: &Campaign) -> Result<(), String> {
    let json = dir.join(CAMPAIGN_FILE);
    let text =
        serde_json::to_string_pretty(c).map_err(|e| format!("cannot encode the campaign: {e}"))?;
    std::fs::write(&json, text + "\n").map_err(|e| format!("{}: {e}", json.display()))?;
    let md = dir.join(CAMPAIGN_TABLE_FILE);
    std::fs::write(&md, campaign::markdown(c)).map_err(|e| format!("{}: {e}", md.display()))
}

/// The plot `STEM.png` of `report --campaign` (the time-to-converge CDF and
/// outcome counts, or the comparison); a failing plot is said, but does not
/// fail the campaign.
fn plot(bin_dir: &Path, dir: &Path, stem: &str) {
    let binary = bin_dir.join("report");
    match Command::new(&binary)
        .arg("--quiet")
        .arg("--campaign")
        .arg(dir)
        .status()
    {
        Ok(s) if s.success() => println!("plot:     {}", dir.join(format!("{stem}.png")).display()),
        Ok(s) => eprintln!("run.sh campaign: {} exited with {s}", binary.display()),
        Err(e) => eprintln!("run.sh campaign: cannot run {}: {e}", binary.display()),
    }
}

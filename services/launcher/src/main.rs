//! `launcher`: what `./run.sh` runs. Starts the process set of a pipeline
//! file for a scenario on a fresh namespace, logs each process to
//! `runs/<stamp>/<process>.log`, and stops everything when the run ends.

mod campaign;
mod chaos;
mod overrides;
mod pipeline;
mod run_dir;
mod supervise;
mod teach;

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Parser, Subcommand};
use common::bus::{Bus, install_shutdown_handler};
use common::cli::{fatal, init_logging};
use common::config::Scenario;

use pipeline::{Pipeline, RunContext, parse_replacement};
use run_dir::{copy_or_die, make_named_run_dir, make_run_dir};
use supervise::Outcome;

/// Runs a cavs process set from a pipeline file (default: the thesis
/// experiment: teach, then the simulated robot and camera, tracker, observer,
/// collision service and the MPC). Exit code: 0 when the run completed, 1 when a process failed or
/// the run timed out, 2 for bad input or configuration, 130 on Ctrl-C.
#[derive(Debug, Parser)]
#[command(name = "run.sh", version, about, long_about = None)]
struct Args {
    #[command(subcommand)]
    command: Option<Mode>,
    /// Scenario file.
    #[arg(long, default_value = "config/conrod.toml", global = true)]
    scenario: PathBuf,
    /// Pipeline file: the processes to start, in order.
    #[arg(long, default_value = "config/pipeline.toml", global = true)]
    pipeline: PathBuf,
    /// Namespace of the run's topics (default: a fresh one per run).
    #[arg(long, global = true)]
    ns: Option<String>,
    /// Directory that receives the run directory.
    #[arg(long, default_value = "runs", global = true)]
    runs_dir: PathBuf,
    /// Run BINARY in place of the pipeline's process NAME (a workspace binary
    /// name such as `ibvs`, or a path to your own executable). Repeatable.
    #[arg(long = "replace", value_name = "NAME=BINARY", value_parser = parse_replacement, global = true)]
    replace: Vec<(String, String)>,
    /// Do not start the pipeline's process NAME (e.g. to run it yourself,
    /// with the printed namespace). Repeatable.
    #[arg(long = "without", value_name = "NAME", global = true)]
    without: Vec<String>,
    /// Stop the run (as failed) after this many seconds instead of the
    /// pipeline's `run.timeout_s`.
    #[arg(long, global = true)]
    timeout_s: Option<f64>,
    /// Teach with this reference image (PNG, any colour type) instead of
    /// rendering one from the scenario's `[teach]` pose.
    #[arg(long, value_name = "PNG", global = true)]
    reference: Option<PathBuf>,
    /// Joint configuration the `--reference` image was taken at (six
    /// comma-separated angles, rad): lets the tracker match the features to
    /// the model through the rough object pose.
    #[arg(
        long,
        value_name = "Q",
        value_delimiter = ',',
        allow_negative_numbers = true,
        global = true
    )]
    reference_q: Option<Vec<f64>>,
    /// Edit the run's scenario copy: KEY is a dotted path, VALUE a TOML value
    /// or a word, e.g. `--set model.mpc.tuning=thesis-6.9.1`. Repeatable; the
    /// edited scenario is validated like the file.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = overrides::parse_setting, global = true)]
    set: Vec<(String, String)>,
    /// SIGKILL the process NAME once, SECONDS after the processes started
    /// (to try the restart policies: `--kill tracker@4`). Repeatable.
    #[arg(long = "kill", value_name = "NAME@SECONDS", value_parser = chaos::parse_kill, global = true)]
    kill: Vec<chaos::ScheduledKill>,
    /// Print the resolved process list and exit.
    #[arg(long, global = true)]
    dry_run: bool,
    /// Name of the run directory under `--runs-dir` (default: the UTC stamp);
    /// the campaign runner names its runs `run-NN`.
    #[arg(long, value_name = "NAME", global = true, hide = true)]
    run_dir_name: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Eq, Subcommand)]
enum Mode {
    /// Run the pipeline (the default; preceded by the teach step when the
    /// pipeline sets `run.teach_first`).
    Run,
    /// Only the teach step: leaves reference.png and reference_features.toml
    /// in a new run directory.
    Teach,
    /// Many runs of the scenario, each with the TRUE object pose perturbed
    /// (the rough pose and the obstacles stay; the goal moves with the
    /// object), in sequence, under `runs/<stamp>-campaign/`: writes
    /// campaign.json, campaign.md and campaign.png. Every other option is
    /// passed to each run. Exit code 0 when every run converged or stopped
    /// with a reason and none collided or left the limits, 1 otherwise, 130
    /// after Ctrl-C (which first lets the run in progress finish).
    Campaign {
        /// Number of runs.
        #[arg(long, default_value_t = 10)]
        runs: usize,
        /// Campaign seed: the same seed gives the same perturbed poses.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Perturbation of `[truth] object_pose`: `thesis-6.7.4` (Gaussian,
        /// sigma = [25, 25, 50] mm / 3 and [20, 20, 10] deg / 3 about z, y, x
        /// in the object frame) or `none`.
        #[arg(long, default_value = "thesis-6.7.4")]
        perturb: String,
        /// Faults per run: `none`, or `random`: frame drops (0-20 %), 30 %
        /// of the features occluded for 0.3-1 s, a 30-150 ms publish-delay
        /// spike, and one SIGKILL of a random pipeline process, all 2-7 s
        /// after the processes start (seeded per run).
        #[arg(long, default_value = "none")]
        faults: String,
        /// Compare controllers: run the same worlds (the same per-run seeds,
        /// perturbations and faults) once per controller, each swapped in
        /// for the pipeline's `mpc` process as `--replace mpc=BINARY`. LIST:
        /// comma-separated binaries beside the launcher or paths, e.g.
        /// `mpc,ibvs,pbvs,vs25d`. Runs go to `<controller>/run-NN/`; writes
        /// comparison.md (one row per controller: success rate, time to
        /// converge, path lengths, clearance, limits, latency) and
        /// comparison.png instead of campaign.md and campaign.png.
        #[arg(long, value_name = "LIST")]
        controllers: Option<String>,
    },
}

fn main() {
    init_logging();
    let args = Args::parse();
    // Validate before starting anything: a bad file is exit code 2.
    let scenario = Scenario::load_or_exit(&args.scenario);
    let mut pipeline = Pipeline::load(&args.pipeline).unwrap_or_else(|e| e.exit());
    if let Err(e) = pipeline.customise(&args.replace, &args.without) {
        eprintln!("run.sh: {e}");
        std::process::exit(2);
    }
    if let Some(k) = args
        .kill
        .iter()
        .find(|k| !pipeline.processes.iter().any(|p| p.name == k.process))
    {
        eprintln!(
            "run.sh: --kill {}@{}: the pipeline has no process `{}`",
            k.process, k.after_s, k.process
        );
        std::process::exit(2);
    }
    if let Some(t) = args.timeout_s {
        if !(t.is_finite() && t > 0.0) {
            eprintln!("run.sh: --timeout-s {t}: expected a number of seconds > 0");
            std::process::exit(2);
        }
        pipeline.run.timeout_s = t;
    }
    check_fault_windows(&scenario, &args.scenario, pipeline.run.timeout_s);
    let bin_dir = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| fatal("launcher", "cannot locate its own directory"));

    if let Some(Mode::Campaign {
        runs,
        seed,
        perturb,
        faults,
        controllers,
    }) = &args.command
    {
        if let Err(e) = install_shutdown_handler() {
            fatal("launcher", e);
        }
        let plan = campaign::CampaignPlan {
            scenario: &args.scenario,
            runs_dir: &args.runs_dir,
            runs: *runs,
            seed: *seed,
            perturb,
            faults,
            controllers: controllers.as_deref(),
            processes: pipeline.processes.iter().map(|p| p.name.clone()).collect(),
            replaced: args.replace.iter().map(|(name, _)| name.clone()).collect(),
            run_options: pass_through_options(&args),
            settings: &args.set,
            bin_dir: &bin_dir,
        };
        std::process::exit(campaign::run(&plan));
    }
    let stamp = chrono::Utc::now().format("%Y%m%d-%H%M%S").to_string();
    let ns = args
        .ns
        .clone()
        .unwrap_or_else(|| format!("cavs-{stamp}-{}", std::process::id()));
    let run_dir = match &args.run_dir_name {
        Some(name) => make_named_run_dir(&args.runs_dir, name),
        None => make_run_dir(&args.runs_dir, &stamp),
    };
    let scenario_copy = run_dir.join("scenario.toml");
    copy_or_die(&args.scenario, &scenario_copy);
    if let Err(e) = overrides::apply_to_file(&scenario_copy, &args.set) {
        eprintln!("run.sh: {e}");
        std::process::exit(2);
    }
    if !args.set.is_empty() {
        Scenario::load_or_exit(&scenario_copy);
    }
    copy_or_die(&args.pipeline, &run_dir.join("pipeline.toml"));
    let joint_server_cpu = Scenario::load_or_exit(&scenario_copy)
        .joint_server
        .cpu_affinity;
    let mut ctx = RunContext {
        ns: &ns,
        scenario: &scenario_copy,
        run_dir: &run_dir,
        joint_server_cpu,
        run_start_ns: common::timing::now_ns(),
    };

    let reference_q: Option<common::msg::Joints> = match &args.reference_q {
        None => None,
        Some(v) => match v.as_slice().try_into() {
            Ok(q) => Some(q),
            Err(_) => {
                eprintln!(
                    "run.sh: --reference-q: {} values, expected six angles in rad",
                    v.len()
                );
                std::process::exit(2);
            }
        },
    };
    if let Some(png) = args.reference.as_ref().filter(|p| !p.is_file()) {
        eprintln!(
            "run.sh: --reference {}: no such file, expected a PNG image",
            png.display()
        );
        std::process::exit(2);
    }
    let mode = args.command.clone().unwrap_or(Mode::Run);
    if args.reference.is_some() && mode == Mode::Run && !pipeline.run.teach_first {
        eprintln!(
            "run.sh: --reference: this pipeline runs no teach step; use `./run.sh teach --reference PNG`"
        );
        std::process::exit(2);
    }

    if args.dry_run {
        for t in &pipeline.teach {
            println!(
                "teach {}: {} {}",
                t.name,
                pipeline::executable(&t.binary, &bin_dir).display(),
                pipeline::expand_args(&t.args, &t.name, &ctx).join(" ")
            );
        }
        for p in &pipeline.processes {
            println!(
                "{} ({:?}): {} {}",
                p.name,
                p.role,
                p.executable(&bin_dir).display(),
                p.expanded_args(&ctx).join(" ")
            );
        }
        return;
    }
    if let Err(e) = install_shutdown_handler() {
        fatal("launcher", e);
    }
    let bus = Bus::open(&ns, "launcher").unwrap_or_else(|e| fatal("launcher", e));
    println!("run directory: {}", run_dir.display());
    println!("namespace:     {ns}");

    if mode == Mode::Teach || pipeline.run.teach_first {
        let user = args.reference.as_deref().map(|image| teach::UserReference {
            image,
            capture_q_rad: reference_q,
        });
        let timeout = Duration::from_secs_f64(pipeline.run.teach_timeout_s);
        if let Err(e) = teach::run_teach(&pipeline.teach, &ctx, &bin_dir, timeout, user.as_ref()) {
            eprintln!("run.sh: {e}");
            std::process::exit(1);
        }
        if mode == Mode::Teach {
            println!(
                "teach completed: {}",
                run_dir
                    .join(common::reference::REFERENCE_FEATURES_FILE)
                    .display()
            );
            return;
        }
    }

    // Timed scenario events count from here, after the teach step.
    ctx.run_start_ns = common::timing::now_ns();
    let (outcome, mut running) = supervise::run(
        &pipeline.processes,
        &ctx,
        &bin_dir,
        &pipeline.run,
        &bus,
        &args.kill,
    );
    supervise::stop_all(
        &mut running,
        Duration::from_secs_f64(pipeline.run.stop_grace_s),
    );

    println!("processes:");
    for r in &running {
        let exit = r
            .exit
            .map(|e| e.to_string())
            .unwrap_or_else(|| "unknown".into());
        let how = if r.stopped_by_us {
            " (stopped at the end of the run)"
        } else {
            ""
        };
        let restarted = match r.restarts {
            0 => String::new(),
            n => format!(", restarted {n}x"),
        };
        println!(
            "  {:<14} {exit}{how}{restarted}, {:.1} s, log {}",
            r.spec.name,
            r.started.elapsed().as_secs_f64(),
            r.log.display()
        );
    }
    let restarts: std::collections::BTreeMap<String, u32> = running
        .iter()
        .map(|r| (r.spec.name.clone(), r.restarts))
        .collect();
    summarize(&run_dir, restarts);
    report(&bin_dir, &run_dir);
    let code = match &outcome {
        Outcome::Completed => {
            println!("run completed");
            0
        }
        Outcome::Failed { name, code } => {
            eprintln!(
                "run failed: process `{name}` exited ({})",
                code.map(|c| format!("code {c}"))
                    .unwrap_or_else(|| "no exit code".into())
            );
            if let Some(r) = running.iter().find(|r| &r.spec.name == name) {
                for line in supervise::tail(&r.log, 8) {
                    eprintln!("  | {line}");
                }
            }
            if *code == Some(2) { 2 } else { 1 }
        }
        Outcome::Interrupted => {
            eprintln!("run interrupted");
            130
        }
        Outcome::TimedOut => {
            eprintln!("run timed out after {} s", pipeline.run.timeout_s);
            1
        }
    };
    std::process::exit(code);
}

/// The options of a plain run that every campaign run gets.
fn pass_through_options(args: &Args) -> Vec<String> {
    let mut out = Vec::new();
    out.push("--pipeline".to_string());
    out.push(args.pipeline.display().to_string());
    for (name, binary) in &args.replace {
        out.push("--replace".into());
        out.push(format!("{name}={binary}"));
    }
    for name in &args.without {
        out.push("--without".into());
        out.push(name.clone());
    }
    if let Some(t) = args.timeout_s {
        out.push("--timeout-s".into());
        out.push(t.to_string());
    }
    if let Some(png) = &args.reference {
        out.push("--reference".into());
        out.push(png.display().to_string());
    }
    if let Some(q) = &args.reference_q {
        out.push("--reference-q".into());
        out.push(q.iter().map(f64::to_string).collect::<Vec<_>>().join(","));
    }
    for k in &args.kill {
        out.push("--kill".into());
        out.push(format!("{}@{}", k.process, k.after_s));
    }
    out
}

/// A fault window that ends after the run's timeout would never be
/// injected in full: a scenario mistake, said before anything starts.
fn check_fault_windows(scenario: &Scenario, file: &Path, timeout_s: f64) {
    let late = scenario
        .truth
        .faults
        .window_ends_s("truth.faults")
        .into_iter()
        .find(|(_, end_s)| *end_s > timeout_s);
    if let Some((key, end_s)) = late {
        eprintln!(
            "run.sh: {}: key `{key}`: the window ends at {end_s} s, after the run's timeout of \
             {timeout_s} s (run.timeout_s or --timeout-s); expected a window inside the run",
            file.display()
        );
        std::process::exit(2);
    }
}

/// Plots and `index.html` from the record (the `report` binary); a failing
/// report is said, but does not fail the run.
fn report(bin_dir: &Path, run_dir: &Path) {
    if !run_dir.join(common::record::RECORD_FILE).is_file() {
        return;
    }
    let binary = bin_dir.join("report");
    match std::process::Command::new(&binary)
        .arg("--quiet")
        .arg(run_dir)
        .status()
    {
        Ok(s) if s.success() => println!("report:  {}", run_dir.join("index.html").display()),
        Ok(s) => eprintln!("run.sh: {} exited with {s}", binary.display()),
        Err(e) => eprintln!("run.sh: cannot run {}: {e}", binary.display()),
    }
}

/// Writes `summary.json` from the run's record and prints it; a run without
/// a recorder has no summary (said so, not an error).
fn summarize(run_dir: &Path, restarts: std::collections::BTreeMap<String, u32>) {
    if !run_dir.join(common::record::RECORD_FILE).is_file() {
        println!("no record in this run (no recorder process): no summary");
        return;
    }
    match common::record::summarize_run_dir(run_dir) {
        Ok(mut summary) => {
            summary.process_restarts = restarts;
            println!("{}", summary.to_text());
            match common::record::write_summary_json(run_dir, &summary) {
                Ok(path) => println!("summary: {}", path.display()),
                Err(e) => eprintln!("run.sh: {e}"),
            }
        }
        Err(e) => eprintln!("run.sh: no summary: {e}"),
    }
}

//! Starting, watching and stopping the processes of one run.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use common::bus::{Bus, shutdown_requested};
use common::msg::Status;

use crate::chaos::{KillSchedule, ScheduledKill};
use crate::pipeline::{ProcessSpec, Role, RunContext, RunSettings};

/// How often the supervisor looks at its children (not a spin: it sleeps).
const SUPERVISE_PERIOD: Duration = Duration::from_millis(50);

pub struct Running {
    pub spec: ProcessSpec,
    pub child: Child,
    pub log: PathBuf,
    pub started: Instant,
    pub exit: Option<ExitStatus>,
    pub stopped_by_us: bool,
    /// Times the process was started again after failing.
    pub restarts: u32,
    /// A restart is due at this instant (the process has exited).
    pub restart_at: Option<Instant>,
}

/// Why a run ended.
#[derive(Debug, PartialEq)]
pub enum Outcome {
    /// Every driver exited with code 0.
    Completed,
    /// A process exited when it should not have, or with an error.
    Failed {
        name: String,
        code: Option<i32>,
    },
    Interrupted,
    TimedOut,
}

/// Starts `exe` with its output in `log`, in its own process group (the
/// terminal's Ctrl-C reaches only the launcher, which then stops the
/// processes in a safe order).
pub fn spawn_logged(
    name: &str,
    exe: &Path,
    args: &[String],
    log: &Path,
    ctx: &RunContext,
) -> Result<Child, String> {
    if !exe.is_file() {
        return Err(format!(
            "process `{name}`: binary {} not found (is it built? ./run.sh builds the workspace)",
            exe.display()
        ));
    }
    // A restarted process appends to the log of its earlier lives.
    let out = File::options()
        .create(true)
        .append(true)
        .open(log)
        .map_err(|e| format!("cannot create {}: {e}", log.display()))?;
    let err = out
        .try_clone()
        .map_err(|e| format!("cannot share {}: {e}", log.display()))?;
    let mut cmd = Command::new(exe);
    cmd.args(args)
        .env("CAVS_NS", ctx.ns)
        .env("CAVS_RUN_DIR", ctx.run_dir)
        .env("CAVS_SCENARIO", ctx.scenario)
        .env(common::timing::RUN_START_ENV, ctx.run_start_ns.to_string())
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err);
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    if let Some(cpu) = ctx.joint_server_cpu.filter(|_| name != JOINT_SERVER) {
        keep_off_cpu(&mut cmd, cpu);
    }
    let child = cmd
        .spawn()
        .map_err(|e| format!("process `{name}`: cannot start {}: {e}", exe.display()))?;
    tracing::info!(process = %name, pid = child.id(), binary = %exe.display(), "started");
    Ok(child)
}

/// The pipeline entry whose loop `joint_server.cpu_affinity` pins.
const JOINT_SERVER: &str = "joint-server";

/// Starts `cmd` on every CPU but `cpu` (the joint server's).
fn keep_off_cpu(cmd: &mut Command, cpu: usize) {
    let set = common::timing::cpu_set((0..common::timing::online_cpus()).filter(|&c| c != cpu));
    // SAFETY: the closure runs between fork and exec and only makes the
    // async-signal-safe sched_setaffinity syscall on a set built before.
    unsafe {
        std::os::unix::process::CommandExt::pre_exec(cmd, move || {
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
            Ok(())
        });
    }
}

fn spawn(spec: &ProcessSpec, ctx: &RunContext, bin_dir: &Path) -> Result<Running, String> {
    let log = ctx.run_dir.join(format!("{}.log", spec.name));
    let child = spawn_logged(
        &spec.name,
        &spec.executable(bin_dir),
        &spec.expanded_args(ctx),
        &log,
        ctx,
    )?;
    Ok(Running {
        spec: spec.clone(),
        child,
        log,
        started: Instant::now(),
        exit: None,
        stopped_by_us: false,
        restarts: 0,
        restart_at: None,
    })
}

/// Starts `r` again in place (its log continues), counting the restart.
fn restart(r: &mut Running, ctx: &RunContext, bin_dir: &Path) -> Result<(), String> {
    let restarts = r.restarts + 1;
    let fresh = spawn(&r.spec, ctx, bin_dir)?;
    *r = Running { restarts, ..fresh };
    tracing::warn!(process = %r.spec.name, "restarted ({restarts} of {})", r.spec.max_restarts());
    Ok(())
}

/// Waits for the first heartbeat of `running` on `{ns}/status/<name>`.
fn wait_ready(bus: &Bus, running: &mut Running, timeout: Duration) -> Result<(), Outcome> {
    let fail = |code| Outcome::Failed {
        name: running.spec.name.clone(),
        code,
    };
    let status = bus
        .subscriber_instance::<Status>(&running.spec.name)
        .map_err(|e| {
            tracing::error!("{e}");
            fail(None)
        })?;
    let start = Instant::now();
    loop {
        if status.wait(SUPERVISE_PERIOD).unwrap_or(false) {
            tracing::info!(process = %running.spec.name, "ready");
            return Ok(());
        }
        if let Ok(Some(exit)) = running.child.try_wait() {
            running.exit = Some(exit);
            tracing::error!(process = %running.spec.name, "exited before it was ready: {exit}");
            return Err(fail(exit.code()));
        }
        if shutdown_requested() {
            return Err(Outcome::Interrupted);
        }
        if start.elapsed() > timeout {
            tracing::error!(process = %running.spec.name, "no status heartbeat within {timeout:?}");
            return Err(fail(None));
        }
    }
}

/// Starts `specs` in order, then supervises until the run ends. The returned
/// processes may still be running: pass them to [`stop_all`].
pub fn run(
    specs: &[ProcessSpec],
    ctx: &RunContext,
    bin_dir: &Path,
    settings: &RunSettings,
    bus: &Bus,
    kills: &[ScheduledKill],
) -> (Outcome, Vec<Running>) {
    let mut kills = KillSchedule::new(kills, Instant::now());
    let mut running: Vec<Running> = Vec::new();
    let ready_timeout = Duration::from_secs_f64(settings.ready_timeout_s);
    for spec in specs {
        match spawn(spec, ctx, bin_dir) {
            Ok(r) => running.push(r),
            Err(e) => {
                eprintln!("launcher: {e}");
                return (
                    Outcome::Failed {
                        name: spec.name.clone(),
                        code: None,
                    },
                    running,
                );
            }
        }
        if spec.wait_ready {
            let last = running.len() - 1;
            if let Err(outcome) = wait_ready(bus, &mut running[last], ready_timeout) {
                return (outcome, running);
            }
        }
    }
    let deadline = Instant::now() + Duration::from_secs_f64(settings.timeout_s);
    loop {
        for name in kills.due(Instant::now()) {
            match running
                .iter()
                .find(|r| r.spec.name == name && r.exit.is_none() && r.restart_at.is_none())
            {
                Some(r) => {
                    eprintln!(
                        "launcher: --kill: SIGKILL to process `{name}` (pid {})",
                        r.child.id()
                    );
                    signal(r, libc::SIGKILL);
                }
                None => eprintln!("launcher: --kill: process `{name}` is not running"),
            }
        }
        for r in running.iter_mut() {
            if r.restart_at.is_some_and(|t| Instant::now() >= t)
                && let Err(e) = restart(r, ctx, bin_dir)
            {
                eprintln!("launcher: {e}");
                let name = r.spec.name.clone();
                return (Outcome::Failed { name, code: None }, running);
            }
        }
        for r in running
            .iter_mut()
            .filter(|r| r.exit.is_none() && r.restart_at.is_none())
        {
            if let Ok(Some(exit)) = r.child.try_wait() {
                r.exit = Some(exit);
                tracing::info!(process = %r.spec.name, "exited: {exit}");
                let failed = r.spec.role == Role::Service || !exit.success();
                if r.spec.restarts_after(exit) && r.restarts < r.spec.max_restarts() {
                    let backoff = r.spec.restart_backoff();
                    eprintln!(
                        "launcher: process `{}` exited ({exit}); restart {} of {} in {:.1} s",
                        r.spec.name,
                        r.restarts + 1,
                        r.spec.max_restarts(),
                        backoff.as_secs_f64()
                    );
                    r.restart_at = Some(Instant::now() + backoff);
                    continue;
                }
                if failed {
                    if r.restarts > 0 {
                        eprintln!(
                            "launcher: process `{}` failed again after {} restart(s): the run fails",
                            r.spec.name, r.restarts
                        );
                    }
                    return (
                        Outcome::Failed {
                            name: r.spec.name.clone(),
                            code: exit.code(),
                        },
                        running,
                    );
                }
            }
        }
        let mut drivers = running
            .iter()
            .filter(|r| r.spec.role == Role::Driver)
            .peekable();
        let has_drivers = drivers.peek().is_some();
        if has_drivers && drivers.all(|r| r.exit.is_some_and(|e| e.success())) {
            return (Outcome::Completed, running);
        }
        if shutdown_requested() {
            return (Outcome::Interrupted, running);
        }
        if Instant::now() > deadline {
            // Without a driver (e.g. `--without jog`) the run is meant to
            // last until Ctrl-C or the timeout.
            let outcome = if has_drivers {
                Outcome::TimedOut
            } else {
                Outcome::Completed
            };
            return (outcome, running);
        }
        std::thread::sleep(SUPERVISE_PERIOD);
    }
}

fn signal(r: &Running, sig: i32) {
    // SAFETY: plain kill(2) on our own child's pid.
    unsafe {
        libc::kill(r.child.id() as i32, sig);
    }
}

/// Stops what still runs: SIGTERM, then SIGKILL after the grace period,
/// one `stop_stage` after the other (the joint server after the controllers).
pub fn stop_all(running: &mut [Running], grace: Duration) {
    let mut stages: Vec<u32> = running.iter().map(|r| r.spec.stop_stage).collect();
    stages.sort_unstable();
    stages.dedup();
    for stage in stages {
        let group: Vec<usize> = (0..running.len())
            .rev()
            .filter(|&i| running[i].spec.stop_stage == stage && running[i].exit.is_none())
            .collect();
        for &i in &group {
            tracing::info!(process = %running[i].spec.name, "stopping");
            running[i].stopped_by_us = true;
            signal(&running[i], libc::SIGTERM);
        }
        let start = Instant::now();
        loop {
            let mut alive = false;
            for &i in &group {
                let r = &mut running[i];
                if r.exit.is_none() {
                    match r.child.try_wait() {
                        Ok(Some(exit)) => r.exit = Some(exit),
                        _ => alive = true,
                    }
                }
            }
            if !alive {
                break;
            }
            if start.elapsed() > grace {
                for &i in &group {
                    if running[i].exit.is_none() {
                        tracing::warn!(process = %running[i].spec.name, "did not stop within {grace:?}: killing");
                        signal(&running[i], libc::SIGKILL);
                        running[i].exit = running[i].child.wait().ok();
                    }
                }
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// The last `n` lines of a log, for the failure report.
pub fn tail(path: &Path, n: usize) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

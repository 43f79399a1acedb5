//! `jog`: moves the arm through a list of joint targets (the scenario's
//! `[demo]`, a script file, or one `--to` target), streaming JointCommands on
//! `{ns}/robot/joint_command` like a controller, then checks that the
//! measured joints reached the last target. Exit 0 on success, 1 on a
//! runtime failure (no joint server, a rejected command, target not
//! reached), 2 on bad input.

use std::path::PathBuf;
use std::time::Duration;

use clap::{Parser, ValueEnum};
use common::bus::{Bus, install_shutdown_handler, shutdown_requested};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::{ConfigError, Demo, Scenario, Waypoint, load_toml};
use common::msg::{JointCommand, JointState, Joints, process_state, rejection};
use common::timing::{now_ns, sleep_until_ns};
use jog::{Plan, PlanLimits};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// A short segment every period toward the planned state one period
    /// ahead (how a visual servo controller drives the joint server).
    Stream,
    /// One long segment per waypoint.
    Segments,
}

/// Plays joint targets through the joint server.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// TOML file with `[[waypoints]]` (q_rad, duration_s, dwell_s) to play
    /// instead of the scenario's `[demo]`.
    #[arg(long, conflicts_with = "to")]
    script: Option<PathBuf>,
    /// Move to this one target instead: six comma-separated angles, rad.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    to: Option<Vec<f64>>,
    /// Duration of the `--to` move, s.
    #[arg(long, default_value_t = 5.0)]
    duration_s: f64,
    #[arg(long, value_enum, default_value_t = Mode::Stream)]
    mode: Mode,
    /// Command rate in stream mode, Hz.
    #[arg(long, default_value_t = 20.0)]
    rate_hz: f64,
    /// Largest final |q - target| accepted, rad.
    #[arg(long, default_value_t = 1e-3)]
    tolerance_rad: f64,
    /// How long to wait after the plan for the arm to settle, s.
    #[arg(long, default_value_t = 5.0)]
    settle_timeout_s: f64,
}

fn main() {
    init_logging();
    let args = Args::parse();
    if !(args.rate_hz > 0.0 && args.rate_hz <= 1000.0) {
        bad_input(&format!(
            "--rate-hz {}: expected a rate in (0, 1000] Hz",
            args.rate_hz
        ));
    }
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    let waypoints = waypoints(&args, &scenario);
    if let Err(e) = install_shutdown_handler() {
        fatal("jog", e);
    }
    let bus = Bus::open(&args.common.ns, "jog").unwrap_or_else(|e| fatal("jog", e));
    let states = bus
        .subscriber::<JointState>()
        .unwrap_or_else(|e| fatal("jog", e));
    let commands = bus
        .publisher::<JointCommand>()
        .unwrap_or_else(|e| fatal("jog", e));
    let period_ns = (1e9 / args.rate_hz) as u64;
    let mut status = bus
        .status_reporter(period_ns)
        .unwrap_or_else(|e| fatal("jog", e));

    let first = wait_for_state(&states, Duration::from_secs(10)).unwrap_or_else(|| {
        fatal(
            "jog",
            format!(
                "no joint state on {} within 10 s: is the joint server running?",
                states.service()
            ),
        )
    });
    let r = &scenario.robot;
    let limits = PlanLimits {
        q_min_rad: r.q_min_rad,
        q_max_rad: r.q_max_rad,
        qd_max_rad_s: r.scaled_qd_max_rad_s(),
        qdd_max_rad_s2: r.qdd_max_rad_s2,
    };
    let plan = Plan::new(first.q_ref_rad, &waypoints, &limits)
        .unwrap_or_else(|e| bad_input(&e.to_string()));
    tracing::info!(
        waypoints = waypoints.len(),
        duration_s = plan.duration_s(),
        "playing"
    );
    status.set_state(process_state::RUNNING);

    let rejected_before = first.commands_rejected;
    let start_ns = now_ns() + period_ns;
    let mut sent_segments = 0;
    let mut k: u64 = 0;
    loop {
        let deadline = start_ns + k * period_ns;
        sleep_until_ns(deadline);
        if shutdown_requested() {
            tracing::info!("stopping on request; the joint server's watchdog brakes the arm");
            return;
        }
        let woke = now_ns();
        let t_s = (woke - start_ns) as f64 * 1e-9;
        let latest = states.latest().unwrap_or_else(|e| fatal("jog", e));
        if let Some(state) = latest.filter(|s| s.commands_rejected > rejected_before) {
            fatal(
                "jog",
                format!(
                    "the joint server rejected a command: {}",
                    rejection::name(state.last_rejection)
                ),
            );
        }
        let command = match args.mode {
            Mode::Stream => {
                let period_s = period_ns as f64 * 1e-9;
                let ahead = plan.sample(t_s + period_s);
                Some((ahead.q, ahead.qd, period_s))
            }
            Mode::Segments => plan
                .segments()
                .nth(sent_segments)
                .filter(|(start, ..)| *start <= t_s)
                .map(|(_, q, d)| {
                    sent_segments += 1;
                    (q, [0.0; 6], d)
                }),
        };
        if let Some((q, qd, duration_s)) = command {
            let cmd = JointCommand {
                q_target_rad: q,
                qd_target_rad_s: qd,
                duration_s,
                ..Default::default()
            };
            commands
                .publish(&cmd, 0)
                .unwrap_or_else(|e| fatal("jog", e));
        }
        status.record_cycle(woke.saturating_sub(deadline), now_ns() - woke);
        let _ = status.tick();
        if t_s > plan.duration_s() {
            break;
        }
        k += 1;
    }
    settle(&args, &states, &plan.final_q_rad(), &mut status);
}

/// Waits until the measured joints are within tolerance of `target` and at rest.
fn settle(
    args: &Args,
    states: &common::bus::Subscriber<JointState>,
    target: &Joints,
    status: &mut common::bus::StatusReporter,
) {
    let deadline = now_ns() + (args.settle_timeout_s * 1e9) as u64;
    let mut worst = f64::INFINITY;
    while now_ns() < deadline && !shutdown_requested() {
        if let Some(s) = wait_for_state(states, Duration::from_millis(100)) {
            worst = (0..6)
                .map(|j| (s.q_rad[j] - target[j]).abs())
                .fold(0.0, f64::max);
            let moving = s.qd_rad_s.iter().any(|v| v.abs() > 1e-3);
            if worst <= args.tolerance_rad && !moving {
                status.set_state(process_state::FINISHED);
                let _ = status.publish_now();
                println!("jog: reached the last target within {worst:.2e} rad");
                return;
            }
        }
    }
    fatal(
        "jog",
        format!(
            "the arm did not settle at the last target within {} s: max |q - target| = {worst:.3e} rad",
            args.settle_timeout_s
        ),
    );
}

fn wait_for_state(
    states: &common::bus::Subscriber<JointState>,
    timeout: Duration,
) -> Option<JointState> {
    let deadline = now_ns() + timeout.as_nanos() as u64;
    loop {
        if let Ok(Some(s)) = states.latest() {
            return Some(s);
        }
        let left = deadline.saturating_sub(now_ns());
        if left == 0 || shutdown_requested() {
            return None;
        }
        let _ = states.wait(Duration::from_nanos(left).min(common::bus::SHUTDOWN_POLL));
    }
}

fn waypoints(args: &Args, scenario: &Scenario) -> Vec<Waypoint> {
    if let Some(to) = &args.to {
        let q: Joints = to.as_slice().try_into().unwrap_or_else(|_| {
            bad_input(&format!(
                "--to: {} values, expected six comma-separated angles in rad",
                to.len()
            ))
        });
        return vec![Waypoint {
            q_rad: q,
            duration_s: args.duration_s,
            dwell_s: 0.0,
        }];
    }
    let demo = match &args.script {
        Some(path) => load_toml::<Demo>(path).unwrap_or_else(|e: ConfigError| e.exit()),
        None => scenario.demo.clone(),
    };
    if demo.waypoints.is_empty() {
        bad_input(&format!(
            "no waypoints: {} has no [demo] waypoints; give --script FILE or --to",
            args.common.scenario.display()
        ));
    }
    demo.waypoints
}

fn bad_input(line: &str) -> ! {
    eprintln!("jog: {line}");
    std::process::exit(2)
}

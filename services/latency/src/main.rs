//! `latency`: subscribes to `{ns}/robot/joint_state` event-driven (as every
//! service does) and reports, over a measurement window, the one-way latency
//! publisher -> this process, the joint loop's wake-up lateness, lost
//! messages and loop overruns. A measurement, not a test.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use clap::Parser;
use common::bus::{Bus, SHUTDOWN_POLL, install_shutdown_handler, shutdown_requested};
use common::cli::{fatal, init_logging};
use common::msg::{JointState, joint_status};
use common::timing::now_ns;
use latency::{GapCounter, Series, header, row};

/// Measures JointState latency and joint-loop lateness on a live namespace.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Namespace to measure (the one `./run.sh` prints, or your own).
    #[arg(long, default_value = "cavs", env = "CAVS_NS")]
    ns: String,
    /// Measurement window, s.
    #[arg(long, default_value_t = 30.0)]
    duration_s: f64,
    /// Start a joint server of this scenario on a fresh namespace first, and
    /// stop it afterwards (measures without ./run.sh).
    #[arg(long, value_name = "SCENARIO")]
    with_joint_server: Option<PathBuf>,
    /// Run this subscriber with SCHED_FIFO at this priority (when permitted),
    /// as a real-time consumer of the joint state would.
    #[arg(long, value_name = "PRIORITY")]
    realtime: Option<i32>,
    /// Busy-poll the subscriber instead of waiting on its event: separates
    /// the transport's latency from the OS wake-up latency. Spins one core
    /// for the whole window: a measurement only, never how services run.
    #[arg(long)]
    busy_poll: bool,
}

fn main() {
    init_logging();
    let args = Args::parse();
    if !(args.duration_s.is_finite() && args.duration_s > 0.0) {
        eprintln!(
            "latency: --duration-s {}: expected seconds > 0",
            args.duration_s
        );
        std::process::exit(2);
    }
    if let Err(e) = install_shutdown_handler() {
        fatal("latency", e);
    }
    let mut ns = args.ns.clone();
    let mut server = args.with_joint_server.as_ref().map(|scenario| {
        ns = format!("lat-{}", std::process::id());
        spawn_joint_server(&ns, scenario)
    });
    if let Some(priority) = args.realtime {
        println!("subscriber real-time setup: {}", common::timing::try_enable_realtime(priority));
    }
    let bus = Bus::open(&ns, "latency").unwrap_or_else(|e| fatal("latency", e));
    let states = bus
        .subscriber::<JointState>()
        .unwrap_or_else(|e| fatal("latency", e));

    // Wait for the stream, then measure a whole window of it.
    let start_wait = now_ns();
    while !states.wait(SHUTDOWN_POLL).unwrap_or(false) {
        if shutdown_requested() || now_ns() - start_wait > 20_000_000_000 {
            stop(&mut server);
            fatal(
                "latency",
                format!("no joint state on {} within 20 s", states.service()),
            );
        }
    }
    let _ = states.drain(|_| {});
    println!(
        "measuring {} for {} s ...",
        states.service(),
        args.duration_s
    );

    let mut one_way = Series::default();
    let mut lateness = Series::default();
    let mut gaps = GapCounter::default();
    let mut first_overruns = None;
    let mut last_overruns = 0;
    let mut realtime = false;
    let end = now_ns() + (args.duration_s * 1e9) as u64;
    while now_ns() < end && !shutdown_requested() {
        if !states
            .wait(SHUTDOWN_POLL)
            .unwrap_or_else(|e| fatal("latency", e))
        {
            continue;
        }
        states
            .drain(|s| {
                let received = now_ns();
                one_way.push(received.saturating_sub(s.header.stamp_ns));
                lateness.push(s.loop_lateness_ns);
                gaps.observe(s.header.seq);
                first_overruns.get_or_insert(s.overruns);
                last_overruns = s.overruns;
                realtime = s.status_flags & joint_status::REALTIME != 0;
            })
            .unwrap_or_else(|e| fatal("latency", e));
    }
    stop(&mut server);

    println!("{}", header());
    println!("{}", row("joint_state one-way", &one_way.summary()));
    println!(
        "{}",
        row("joint loop wake-up lateness", &lateness.summary())
    );
    println!(
        "messages received {}, lost (seq gaps) {}, publisher restarts {}, loop overruns {}, joint server SCHED_FIFO: {}",
        gaps.received,
        gaps.missing,
        gaps.restarts,
        last_overruns - first_overruns.unwrap_or(last_overruns),
        if realtime { "yes" } else { "no" }
    );
}

fn spawn_joint_server(ns: &str, scenario: &PathBuf) -> Child {
    let exe = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join("joint-server")))
        .filter(|p| p.is_file())
        .unwrap_or_else(|| {
            fatal(
                "latency",
                "joint-server binary not found next to latency: build the workspace first",
            )
        });
    let child = Command::new(exe)
        .args(["--ns", ns, "--scenario"])
        .arg(scenario)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| fatal("latency", format!("cannot start joint-server: {e}")));
    std::thread::sleep(Duration::from_millis(200));
    child
}

fn stop(server: &mut Option<Child>) {
    if let Some(child) = server {
        // SIGTERM: the joint server brakes and exits cleanly.
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let _ = child.wait();
    }
}

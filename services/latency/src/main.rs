//! `latency`: subscribes to one topic event-driven (as every service does)
//! and reports, over a measurement window, the one-way latency publisher ->
//! this process, the age since the camera exposure (`origin_ns`, end to
//! end) where the topic carries one, lost messages, and for the joint state
//! the 1 kHz loop's wake-up lateness and overruns. A measurement, not a test.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use clap::{Parser, ValueEnum};
use common::bus::{
    Bus, Message, SHUTDOWN_POLL, Subscriber, install_shutdown_handler, shutdown_requested,
};
use common::cli::{fatal, init_logging};
use common::msg::{Features, ImageFrame, JointCommand, JointState, PoseEstimate, joint_status};
use common::timing::now_ns;
use latency::{GapCounter, Series, header, row};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Topic {
    /// robot/joint_state (1 kHz): also the loop's lateness and overruns.
    JointState,
    /// robot/joint_command.
    JointCommand,
    /// camera/image (768 KiB frames).
    Image,
    /// vision/features.
    Features,
    /// vision/pose.
    Pose,
}

/// Measures topic latency (and joint-loop lateness) on a live namespace.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Namespace to measure (the one `./run.sh` prints, or your own).
    #[arg(long, default_value = "cavs", env = "CAVS_NS")]
    ns: String,
    #[arg(long, value_enum, default_value_t = Topic::JointState)]
    topic: Topic,
    /// Measurement window, s.
    #[arg(long, default_value_t = 30.0)]
    duration_s: f64,
    /// Start a joint server of this scenario on a fresh namespace first, and
    /// stop it afterwards (measures the joint state without ./run.sh).
    #[arg(long, value_name = "SCENARIO")]
    with_joint_server: Option<PathBuf>,
    /// Run this subscriber with SCHED_FIFO at this priority (when permitted).
    #[arg(long, value_name = "PRIORITY")]
    realtime: Option<i32>,
    /// Busy-poll the subscriber instead of waiting on its event: separates
    /// the transport's latency from the OS wake-up latency. Spins one core
    /// for the whole window: a measurement only, never how services run.
    #[arg(long)]
    busy_poll: bool,
}

/// What one message contributes besides its header.
trait Extra {
    fn loop_lateness_ns(&self) -> Option<(u64, u64, bool)> {
        None
    }
}
impl Extra for JointState {
    fn loop_lateness_ns(&self) -> Option<(u64, u64, bool)> {
        Some((
            self.loop_lateness_ns,
            self.overruns,
            self.status_flags & joint_status::REALTIME != 0,
        ))
    }
}
impl Extra for JointCommand {}
impl Extra for ImageFrame {}
impl Extra for Features {}
impl Extra for PoseEstimate {}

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
        println!(
            "subscriber real-time setup: {}",
            common::timing::try_enable_realtime(priority)
        );
    }
    let bus = Bus::open(&ns, "latency").unwrap_or_else(|e| fatal("latency", e));
    match args.topic {
        Topic::JointState => measure::<JointState>(&bus, &args, &mut server),
        Topic::JointCommand => measure::<JointCommand>(&bus, &args, &mut server),
        Topic::Image => measure::<ImageFrame>(&bus, &args, &mut server),
        Topic::Features => measure::<Features>(&bus, &args, &mut server),
        Topic::Pose => measure::<PoseEstimate>(&bus, &args, &mut server),
    }
}

fn measure<M: Message + Extra>(bus: &Bus, args: &Args, server: &mut Option<Child>) {
    let sub: Subscriber<M> = bus.subscriber().unwrap_or_else(|e| fatal("latency", e));
    // Wait for the stream, then measure a whole window of it.
    let start_wait = now_ns();
    while !sub.wait(SHUTDOWN_POLL).unwrap_or(false) {
        if shutdown_requested() || now_ns() - start_wait > 20_000_000_000 {
            stop(server);
            fatal(
                "latency",
                format!("nothing on {} within 20 s", sub.service()),
            );
        }
    }
    let _ = sub.drain(|_| {});
    println!("measuring {} for {} s ...", sub.service(), args.duration_s);

    let (mut one_way, mut age, mut lateness) =
        (Series::default(), Series::default(), Series::default());
    let mut gaps = GapCounter::default();
    let (mut first_overruns, mut last_overruns, mut realtime) = (None, 0, false);
    let end = now_ns() + (args.duration_s * 1e9) as u64;
    while now_ns() < end && !shutdown_requested() {
        if !args.busy_poll
            && !sub
                .wait(SHUTDOWN_POLL)
                .unwrap_or_else(|e| fatal("latency", e))
        {
            continue;
        }
        sub.drain(|m| {
            let received = now_ns();
            let h = m.header();
            one_way.push(received.saturating_sub(h.stamp_ns));
            if h.origin_ns != 0 {
                age.push(received.saturating_sub(h.origin_ns));
            }
            gaps.observe(h.seq);
            if let Some((late, overruns, rt)) = m.loop_lateness_ns() {
                lateness.push(late);
                first_overruns.get_or_insert(overruns);
                last_overruns = overruns;
                realtime = rt;
            }
        })
        .unwrap_or_else(|e| fatal("latency", e));
    }
    stop(server);

    println!("{}", header());
    println!(
        "{}",
        row(&format!("{} one-way", M::TOPIC), &one_way.summary())
    );
    let age = age.summary();
    if age.count > 0 {
        println!("{}", row("exposure -> receipt", &age));
    }
    let lateness = lateness.summary();
    if lateness.count > 0 {
        println!("{}", row("joint loop wake-up lateness", &lateness));
    }
    print!(
        "messages received {}, lost (seq gaps) {}, publisher restarts {}",
        gaps.received, gaps.missing, gaps.restarts
    );
    if lateness.count > 0 {
        let overruns = last_overruns - first_overruns.unwrap_or(last_overruns);
        print!(
            ", loop overruns {overruns}, joint server SCHED_FIFO: {}",
            if realtime { "yes" } else { "no" }
        );
    }
    println!();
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

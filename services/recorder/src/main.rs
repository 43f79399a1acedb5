//! `recorder`: writes every message of the contract (docs/DESIGN.md §3 (topics), except the
//! collision request-response pair) with its receive stamp into the run
//! record (docs/DESIGN.md §11 (records)). Camera frames are kept as metadata only. It drains
//! every topic's buffer once per `--drain-period-ms` on an absolute
//! schedule instead of waking on each message: the record needs no message
//! promptly, and waking at the joint state's 1 kHz, and beside the tracker on
//! every camera frame, would compete with the pipeline for the CPUs. Every
//! buffer holds many periods (docs/DESIGN.md §3 (topics)). Sequence gaps are
//! logged as they happen and tabulated at shutdown.

use std::path::PathBuf;

use clap::Parser;
use common::bus::{Bus, Message, Subscriber, install_shutdown_handler, shutdown_requested};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::Scenario;
use common::msg::{
    ControlStatus, Features, ImageFrame, InjectedFault, JointCommand, JointState, PlannedPath,
    PoseEstimate, SimTruth, Status, process_state,
};
use common::record::{ImageMeta, Payload, RecordHeader, seq_table};
use common::timing::{now_ns, sleep_until_ns};
use recorder::{
    DEFAULT_STATUS_OF, MAX_STATUS_TOPICS, Recording, describe_event, parse_process_name,
    recorded_topics,
};

/// Records every topic of a pipeline into a run record (`record.cavsrec`).
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// The record file to write, usually RUN_DIR/record.cavsrec (replaced if it exists).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Processes whose status/<process> heartbeats to record (comma-separated).
    #[arg(long, value_name = "NAMES", value_delimiter = ',', default_value = DEFAULT_STATUS_OF,
          value_parser = parse_process_name)]
    status_of: Vec<String>,
    /// How often every topic is drained into the record, ms (1-50: the
    /// smallest buffer, 4 camera frames, lasts 133 ms at 30 Hz).
    #[arg(long, value_name = "MS", default_value_t = 10,
          value_parser = clap::value_parser!(u64).range(1..=50))]
    drain_period_ms: u64,
}

fn main() {
    init_logging();
    let args = Args::parse();
    // Validated like every service's, although the recorder needs none of it.
    let _ = Scenario::load_or_exit(&args.common.scenario);
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("recorder", e) };
    if args.status_of.len() > MAX_STATUS_TOPICS {
        fail(&format!(
            "--status-of: {} processes, at most {MAX_STATUS_TOPICS}",
            args.status_of.len()
        ));
    }
    if let Err(e) = install_shutdown_handler() {
        fail(&e);
    }
    let bus = Bus::open(&args.common.ns, "recorder").unwrap_or_else(|e| fail(&e));
    // The largest buffer: 256 ms of the 1 kHz stream between two wake-ups.
    let joint_state = bus
        .subscriber_with_buffer::<JointState>(JointState::QOS.max_buffer)
        .unwrap_or_else(|e| fail(&e));
    let joint_command = bus
        .subscriber::<JointCommand>()
        .unwrap_or_else(|e| fail(&e));
    let image = bus.subscriber::<ImageFrame>().unwrap_or_else(|e| fail(&e));
    let features = bus.subscriber::<Features>().unwrap_or_else(|e| fail(&e));
    let pose = bus
        .subscriber::<PoseEstimate>()
        .unwrap_or_else(|e| fail(&e));
    let control = bus
        .subscriber::<ControlStatus>()
        .unwrap_or_else(|e| fail(&e));
    let truth = bus.subscriber::<SimTruth>().unwrap_or_else(|e| fail(&e));
    let path = bus.subscriber::<PlannedPath>().unwrap_or_else(|e| fail(&e));
    let faults = bus
        .subscriber::<InjectedFault>()
        .unwrap_or_else(|e| fail(&e));
    let statuses: Vec<(String, Subscriber<Status>)> = args
        .status_of
        .iter()
        .map(|p| (p.clone(), bus.subscriber_instance::<Status>(p)))
        .map(|(p, s)| (p, s.unwrap_or_else(|e| fail(&e))))
        .collect();

    let header = RecordHeader::now(
        &args.common.ns,
        concat!("recorder ", env!("CARGO_PKG_VERSION")),
        recorded_topics(&args.status_of),
    );
    // A record of this namespace already there: the launcher restarted us.
    let mut rec = if args.out.is_file() {
        let (rec, frames) =
            Recording::resume(&args.out, &header.namespace, &header.topics, now_ns())
                .unwrap_or_else(|e| fail(&e));
        tracing::warn!(
            "continuing the record {} ({frames} frames): messages sent while no recorder ran are missing",
            args.out.display()
        );
        rec
    } else {
        Recording::create(&args.out, &header, now_ns()).unwrap_or_else(|e| fail(&e))
    };
    let mut status = bus.status_reporter(0).unwrap_or_else(|e| fail(&e));
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!(
        topics = header.topics.len(),
        "recording namespace {} into {}",
        args.common.ns,
        args.out.display()
    );

    let period_ns = args.drain_period_ms * 1_000_000;
    let mut next_ns = now_ns();
    while !shutdown_requested() {
        let _ = status.tick();
        next_ns += period_ns;
        // After a stall, keep the phase but skip the missed ticks.
        let now = now_ns();
        if next_ns < now {
            next_ns += (now - next_ns).div_ceil(period_ns) * period_ns;
        }
        sleep_until_ns(next_ns);
        let woke = now_ns();
        let mut input_age_ns = 0;
        let mut sink = |payload: Payload| {
            let recv_ns = now_ns();
            input_age_ns = input_age_ns.max(recv_ns.saturating_sub(payload.header().stamp_ns));
            match rec.record(recv_ns, payload) {
                Ok(Some((topic, event))) => tracing::warn!("{}", describe_event(&topic, &event)),
                Ok(None) => {}
                Err(e) => fail(&e),
            }
        };
        let drained = [
            drain(&joint_state, &mut sink, |m| {
                Payload::JointState(Box::new(*m))
            }),
            drain(&joint_command, &mut sink, |m| Payload::JointCommand(*m)),
            drain(&image, &mut sink, |m| Payload::ImageMeta(ImageMeta::of(m))),
            drain(&features, &mut sink, |m| Payload::Features(Box::new(*m))),
            drain(&pose, &mut sink, |m| Payload::PoseEstimate(Box::new(*m))),
            drain(&control, &mut sink, |m| {
                Payload::ControlStatus(Box::new(*m))
            }),
            drain(&truth, &mut sink, |m| Payload::SimTruth(*m)),
            drain(&path, &mut sink, |m| Payload::PlannedPath(Box::new(*m))),
            drain(&faults, &mut sink, |m| Payload::InjectedFault(*m)),
        ];
        for (process, sub) in &statuses {
            let result = drain(sub, &mut sink, |m| Payload::Status {
                process: process.clone(),
                status: Box::new(*m),
            });
            if let Err(e) = result {
                status.record_error(&e);
            }
        }
        for e in drained.into_iter().filter_map(Result::err) {
            status.record_error(&e);
            tracing::warn!("{e}");
        }
        if let Err(e) = rec.flush_if_due(now_ns()) {
            fail(&e);
        }
        status.record_cycle(input_age_ns, now_ns().saturating_sub(woke));
    }

    status.set_state(process_state::STOPPING);
    let _ = status.publish_now();
    let frames = rec.frames();
    let seq = rec.finish().unwrap_or_else(|e| fail(&e));
    tracing::info!(
        "recorded {frames} frames into {}\n{}",
        args.out.display(),
        seq_table(&seq.stats(), &seq.totals())
    );
    status.set_state(process_state::FINISHED);
    let _ = status.publish_now();
}

/// Hands every buffered message of `sub` to `sink` as a record payload.
fn drain<M: Message>(
    sub: &Subscriber<M>,
    sink: &mut impl FnMut(Payload),
    wrap: impl Fn(&M) -> Payload,
) -> Result<usize, String> {
    sub.drain(|m| sink(wrap(m))).map_err(|e| e.to_string())
}

//! `recorder`: writes every message of the contract (docs/DESIGN.md §3 (topics), except the
//! collision request-response pair) with its receive stamp into the run
//! record (docs/DESIGN.md §11 (records)). Camera frames are kept as metadata only. One WaitSet
//! wakes it on any topic; it never polls. Sequence gaps are logged as they
//! happen and tabulated at shutdown.

use std::path::PathBuf;

use clap::Parser;
use common::bus::{
    Bus, Message, SHUTDOWN_POLL, Subscriber, Waiter, install_shutdown_handler, shutdown_requested,
};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::Scenario;
use common::msg::{
    ControlStatus, Features, ImageFrame, JointCommand, JointState, PoseEstimate, SimTruth, Status,
    process_state,
};
use common::record::{ImageMeta, Payload, RecordHeader, seq_table};
use common::timing::now_ns;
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
    let statuses: Vec<(String, Subscriber<Status>)> = args
        .status_of
        .iter()
        .map(|p| (p.clone(), bus.subscriber_instance::<Status>(p)))
        .map(|(p, s)| (p, s.unwrap_or_else(|e| fail(&e))))
        .collect();

    // Attachment order = drain order below (Wake bit i).
    let mut listeners = vec![
        joint_state.listener(),
        joint_command.listener(),
        image.listener(),
        features.listener(),
        pose.listener(),
        control.listener(),
        truth.listener(),
    ];
    listeners.extend(statuses.iter().map(|(_, s)| s.listener()));
    let waitset = bus.waitset().unwrap_or_else(|e| fail(&e));
    let waiter = Waiter::new(&waitset, &listeners).unwrap_or_else(|e| fail(&e));

    let header = RecordHeader::now(
        &args.common.ns,
        concat!("recorder ", env!("CARGO_PKG_VERSION")),
        recorded_topics(&args.status_of),
    );
    let mut rec = Recording::create(&args.out, &header, now_ns()).unwrap_or_else(|e| fail(&e));
    let mut status = bus.status_reporter(0).unwrap_or_else(|e| fail(&e));
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!(
        topics = header.topics.len(),
        "recording namespace {} into {}",
        args.common.ns,
        args.out.display()
    );

    while !shutdown_requested() {
        let _ = status.tick();
        let wake = waiter.wait(SHUTDOWN_POLL).unwrap_or_else(|e| fail(&e));
        let woke = now_ns();
        // On a timeout every input is drained once: a cheap safety net.
        let due = |i: usize| wake.timed_out() || wake.has(i);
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
            due(0).then(|| {
                drain(&joint_state, &mut sink, |m| {
                    Payload::JointState(Box::new(*m))
                })
            }),
            due(1).then(|| drain(&joint_command, &mut sink, |m| Payload::JointCommand(*m))),
            due(2).then(|| drain(&image, &mut sink, |m| Payload::ImageMeta(ImageMeta::of(m)))),
            due(3).then(|| drain(&features, &mut sink, |m| Payload::Features(Box::new(*m)))),
            due(4).then(|| drain(&pose, &mut sink, |m| Payload::PoseEstimate(Box::new(*m)))),
            due(5).then(|| {
                drain(&control, &mut sink, |m| {
                    Payload::ControlStatus(Box::new(*m))
                })
            }),
            due(6).then(|| drain(&truth, &mut sink, |m| Payload::SimTruth(*m))),
        ];
        for (i, (process, sub)) in statuses.iter().enumerate() {
            if due(7 + i) {
                let result = drain(sub, &mut sink, |m| Payload::Status {
                    process: process.clone(),
                    status: Box::new(*m),
                });
                if let Err(e) = result {
                    status.record_error(&e);
                }
            }
        }
        for e in drained.into_iter().flatten().filter_map(Result::err) {
            status.record_error(&e);
            tracing::warn!("{e}");
        }
        if let Err(e) = rec.flush_if_due(now_ns()) {
            fail(&e);
        }
        if !wake.timed_out() {
            status.record_cycle(input_age_ns, now_ns().saturating_sub(woke));
        }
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

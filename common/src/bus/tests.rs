use core::time::Duration;
use std::thread;

use super::*;
use crate::msg::{
    CollisionRequest, CollisionResponse, JointCommand, JointState, Status, collision_verdict,
};

/// A namespace no other test or run uses.
fn unique_ns(tag: &str) -> String {
    format!(
        "t{}_{}_{}",
        std::process::id(),
        tag,
        crate::timing::now_ns() % 1_000_000_000
    )
}

#[test]
fn published_messages_arrive_in_order_with_stamped_headers() {
    let ns = unique_ns("pubsub");
    let bus = Bus::open(&ns, "a").expect("bus");
    let sub = bus.subscriber::<JointState>().expect("sub");
    let publisher = bus.publisher::<JointState>().expect("pub");
    for i in 0..5 {
        publisher
            .publish_with(100 + i, |m| m.q_rad[0] = i as f64)
            .expect("publish");
    }
    assert!(sub.wait(Duration::from_secs(1)).expect("wait"));
    let mut got = Vec::new();
    sub.drain(|m| {
        got.push((
            m.header.seq,
            m.header.origin_ns,
            m.q_rad[0],
            m.header.stamp_ns,
        ))
    })
    .expect("drain");
    assert_eq!(got.len(), 5);
    for (i, (seq, origin, q0, stamp)) in got.iter().enumerate() {
        assert_eq!(*seq, i as u64 + 1);
        assert_eq!(*origin, 100 + i as u64);
        assert_eq!(*q0, i as f64);
        assert!(*stamp > 0);
    }
}

#[test]
fn waiter_reports_which_input_fired_and_times_out_otherwise() {
    let ns = unique_ns("wait");
    let bus = Bus::open(&ns, "a").expect("bus");
    let states = bus.subscriber::<JointState>().expect("sub");
    let commands = bus.subscriber::<JointCommand>().expect("sub");
    let cmd_pub = bus.publisher::<JointCommand>().expect("pub");
    let ws = bus.waitset().expect("ws");
    let waiter = Waiter::new(&ws, &[states.listener(), commands.listener()]).expect("waiter");
    let wake = waiter.wait(Duration::from_millis(20)).expect("wait");
    assert!(wake.timed_out());
    cmd_pub
        .publish(&JointCommand::default(), 0)
        .expect("publish");
    let wake = waiter.wait(Duration::from_secs(1)).expect("wait");
    assert!(wake.has(1) && !wake.has(0));
    assert_eq!(commands.drain(|_| {}).expect("drain"), 1);
    // Events consumed: the next wait times out again.
    assert!(
        waiter
            .wait(Duration::from_millis(20))
            .expect("wait")
            .timed_out()
    );
}

/// A collision server on its own thread and node that answers `count`
/// requests with `answer`; returns once it is up.
fn spawn_collision_server(
    ns: &str,
    count: usize,
    answer: fn(&CollisionRequest) -> CollisionResponse,
) -> thread::JoinHandle<()> {
    let server_ns = ns.to_string();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let server = thread::spawn(move || {
        let bus = Bus::open(&server_ns, "server").expect("bus");
        let server = bus.server::<CollisionCheck>().expect("server");
        ready_tx.send(()).expect("ready");
        let mut served = 0;
        while served < count {
            served += server
                .serve_for(Duration::from_secs(2), answer)
                .expect("serve");
        }
    });
    ready_rx.recv().expect("server up");
    server
}

#[test]
fn request_response_crosses_threads_with_its_own_nodes() {
    let ns = unique_ns("rpc");
    let server = spawn_collision_server(&ns, 3, |req| CollisionResponse {
        request_seq: req.header.seq,
        verdict: collision_verdict::BOUNDED,
        clearance_m: req.q_current_rad[0] * 2.0,
        ..Default::default()
    });
    let bus = Bus::open(&ns, "client").expect("bus");
    let client = bus.client::<CollisionCheck>().expect("client");
    for i in 0..3 {
        let req = CollisionRequest {
            q_current_rad: [i as f64, 0.0, 0.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        let resp = client.call(&req, 42, Duration::from_secs(2)).expect("call");
        assert_eq!(resp.request_seq, i + 1);
        assert_eq!(resp.header.origin_ns, 42);
        assert_eq!(resp.clearance_m, 2.0 * i as f64);
    }
    server.join().expect("server thread");
}

/// A request sent before other work is answered meanwhile and waited for
/// afterwards; a request whose answer never comes times out on its own.
#[test]
fn a_sent_request_is_answered_while_the_client_works() {
    let ns = unique_ns("rpcsend");
    let server = spawn_collision_server(&ns, 1, |req| CollisionResponse {
        request_seq: req.header.seq,
        clearance_m: req.box_half_rad[0],
        ..Default::default()
    });
    let bus = Bus::open(&ns, "client").expect("bus");
    let client = bus.client::<CollisionCheck>().expect("client");
    let req = CollisionRequest {
        box_half_rad: [0.25; 6],
        ..Default::default()
    };
    let pending = client.send(&req, 7).expect("send");
    // The client's own work: the answer arrives meanwhile.
    thread::sleep(Duration::from_millis(50));
    let resp = pending.wait(Duration::from_secs(2)).expect("answer");
    assert_eq!((resp.request_seq, resp.header.origin_ns), (1, 7));
    assert_eq!(resp.clearance_m, 0.25);
    server.join().expect("server thread");
    let unanswered = client.send(&req, 8).expect("send");
    let err = unanswered
        .wait(Duration::from_millis(30))
        .expect_err("server gone");
    assert!(matches!(err, BusError::Timeout { .. }), "{err}");
}

#[test]
fn client_times_out_without_a_server() {
    let ns = unique_ns("rpcto");
    let bus = Bus::open(&ns, "client").expect("bus");
    let client = bus.client::<CollisionCheck>().expect("client");
    let err = client
        .call(&CollisionRequest::default(), 0, Duration::from_millis(30))
        .expect_err("no server");
    assert!(matches!(err, BusError::Timeout { .. }), "{err}");
}

#[test]
fn status_reporter_publishes_window_percentiles() {
    let ns = unique_ns("status");
    let bus = Bus::open(&ns, "proc").expect("bus");
    let sub = bus.subscriber_instance::<Status>("proc").expect("sub");
    let mut reporter = bus.status_reporter(1_000_000).expect("reporter");
    for i in 1..=100 {
        reporter.record_cycle(i * 1000, 10);
    }
    reporter.record_error("boom");
    reporter.publish_now().expect("publish");
    assert!(sub.wait(Duration::from_secs(1)).expect("wait"));
    let s = sub.latest().expect("latest").expect("a status");
    assert_eq!(crate::msg::read_text(&s.process), "proc");
    assert_eq!(
        (
            s.cycles,
            s.lateness_p50_ns,
            s.lateness_p99_ns,
            s.lateness_max_ns
        ),
        (100, 50_000, 99_000, 100_000)
    );
    assert_eq!(crate::msg::read_text(&s.last_error), "boom");
}

#[test]
fn bad_namespaces_are_rejected() {
    for ns in ["", "a/b", "with space", &"x".repeat(65)] {
        assert!(
            matches!(Bus::open(ns, "p"), Err(BusError::BadNamespace(_))),
            "{ns:?}"
        );
    }
}

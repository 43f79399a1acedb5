use std::path::PathBuf;

use common::msg::{Header, InjectedFault, JointCommand, JointState, SimTruth};
use common::record::{Payload, Record, RecordHeader, SeqEvent, TopicSeqStats};

use super::*;

fn temp_file(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cavs-recorder-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join("record.cavsrec")
}

fn state(seq: u64) -> Payload {
    Payload::JointState(Box::new(JointState {
        header: Header {
            seq,
            ..Default::default()
        },
        ..Default::default()
    }))
}

fn header(status_of: &[&str]) -> RecordHeader {
    let names: Vec<String> = status_of.iter().map(|s| s.to_string()).collect();
    RecordHeader::now("ns", "recorder test", recorded_topics(&names))
}

#[test]
fn topics_are_the_contract_minus_the_rpc_plus_one_status_per_process() {
    let topics = recorded_topics(&["mpc".into(), "dcc".into()]);
    assert_eq!(topics.len(), 11);
    assert_eq!(topics[0], "robot/joint_state");
    assert!(topics.contains(&"sim/truth".to_string()));
    assert!(topics.contains(&"control/status".to_string()));
    assert!(topics.contains(&"planning/path".to_string()));
    assert!(topics.contains(&"sim/faults".to_string()));
    assert!(!topics.iter().any(|t| t.starts_with("safety/")));
    assert!(!topics.contains(&"planning/plan/request".to_string()));
    assert_eq!(&topics[DATA_TOPICS.len()..], ["status/mpc", "status/dcc"]);
    assert_eq!(MAX_STATUS_TOPICS + DATA_TOPICS.len(), 64);
    assert_eq!(
        DEFAULT_STATUS_OF.split(',').count(),
        10,
        "joint-server .. vs25d: every shipped process"
    );
}

#[test]
fn process_names_must_be_service_name_segments() {
    assert_eq!(
        parse_process_name("joint-server").as_deref(),
        Ok("joint-server")
    );
    for bad in ["", "a/b", "with space", &"x".repeat(65)] {
        assert!(parse_process_name(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn recording_writes_frames_reports_gaps_and_restarts() {
    let path = temp_file("gaps");
    let mut rec = Recording::create(&path, &header(&["mpc"]), 0).expect("create");
    let mut events = Vec::new();
    for (i, seq) in [1u64, 2, 5, 6, 1].into_iter().enumerate() {
        if let Some(e) = rec.record(i as u64, state(seq)).expect("record") {
            events.push(e);
        }
    }
    let cmd = JointCommand::default();
    assert!(
        rec.record(9, Payload::JointCommand(cmd))
            .expect("record")
            .is_none()
    );
    assert_eq!(events.len(), 2);
    assert_eq!(events[0].0, "robot/joint_state");
    assert_eq!(
        events[0].1,
        SeqEvent::Gap {
            last: 2,
            seq: 5,
            missing: 2
        }
    );
    assert!(describe_event(&events[0].0, &events[0].1).contains("2 message(s) lost"));
    assert!(describe_event(&events[1].0, &events[1].1).contains("restarted"));
    assert_eq!(rec.frames(), 6);
    let stats = rec.finish().expect("finish");
    assert_eq!(
        stats.get("status/mpc"),
        Some(TopicSeqStats::default()),
        "listed, silent"
    );
    let g = stats.get("robot/joint_state").expect("states");
    assert_eq!((g.messages, g.gaps, g.missing, g.restarts), (5, 1, 2, 1));
    let record = Record::open(&path).expect("open");
    assert_eq!(record.frames.len(), 6);
    assert_eq!(record.header.topics.len(), DATA_TOPICS.len() + 1);
}

#[test]
fn frames_reach_the_file_once_the_flush_interval_passed() {
    let path = temp_file("flush");
    let mut rec = Recording::create(&path, &header(&[]), 1_000).expect("create");
    let truth = SimTruth::default();
    rec.record(1_000, Payload::SimTruth(truth)).expect("record");
    assert!(
        !rec.flush_if_due(1_000 + FLUSH_INTERVAL_NS - 1)
            .expect("flush")
    );
    assert_eq!(
        Record::open(&path).expect("open").frames.len(),
        0,
        "buffered"
    );
    assert!(rec.flush_if_due(1_000 + FLUSH_INTERVAL_NS).expect("flush"));
    assert_eq!(
        Record::open(&path).expect("open").frames.len(),
        1,
        "flushed"
    );
    assert!(
        !rec.flush_if_due(1_000 + FLUSH_INTERVAL_NS + 1)
            .expect("flush")
    );
}

#[test]
fn an_unwritable_output_is_an_error_naming_the_file() {
    let path = PathBuf::from("/nonexistent-cavs-dir/record.cavsrec");
    let e = Recording::create(&path, &header(&[]), 0)
        .err()
        .expect("cannot create");
    assert!(
        e.to_string()
            .contains("/nonexistent-cavs-dir/record.cavsrec"),
        "{e}"
    );
}

#[test]
fn a_restarted_recorder_continues_only_a_record_of_its_own_namespace() {
    let path = temp_file("resume");
    let h = header(&["mpc"]);
    let mut rec = Recording::create(&path, &h, 0).expect("create");
    rec.record(1, state(1)).expect("record");
    rec.finish().expect("finish");
    let (mut again, frames) = Recording::resume(&path, &h.namespace, &h.topics, 2).expect("resume");
    assert_eq!(frames, 1);
    again.record(3, state(9)).expect("record");
    again.finish().expect("finish");
    let record = Record::open(&path).expect("read");
    assert_eq!(record.frames.len(), 2);
    let other = Recording::resume(&path, "another-ns", &h.topics, 4);
    let e = other.err().expect("refused");
    assert!(e.contains("another-ns") && e.contains("--out"), "{e}");
}

#[test]
fn injected_faults_are_recorded_on_their_sim_side_topic() {
    let path = temp_file("faults");
    let mut rec = Recording::create(&path, &header(&[]), 0).expect("create");
    for seq in [1u64, 2, 4] {
        let fault = InjectedFault {
            header: Header {
                seq,
                origin_ns: 33_000_000 * seq,
                ..Default::default()
            },
            frame_index: seq,
            hidden_features: 2,
            ..Default::default()
        };
        rec.record(seq, Payload::InjectedFault(fault))
            .expect("record");
    }
    let stats = rec.finish().expect("finish");
    let g = stats.get("sim/faults").expect("listed");
    assert_eq!((g.messages, g.gaps, g.missing), (3, 1, 1));
    let record = Record::open(&path).expect("open");
    let frames: Vec<u64> = record
        .injected_faults()
        .map(|(_, f)| f.frame_index)
        .collect();
    assert_eq!(frames, [1, 2, 4]);
    assert_eq!(record.counts_by_topic().get("sim/faults"), Some(&3));
}

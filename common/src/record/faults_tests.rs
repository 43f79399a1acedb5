//! The injected-fault counts of the run summary on synthetic records.

use std::path::Path;

use super::*;
use crate::config::Scenario;
use crate::msg::{Header, InjectedFault};

const MS: u64 = 1_000_000;

fn fault(frame_index: u64, dropped: bool, hidden_features: u32, delay_ns: u64) -> Frame {
    let exposure_ns = frame_index * 33 * MS;
    let m = InjectedFault {
        header: Header {
            stamp_ns: exposure_ns + delay_ns,
            seq: frame_index + 1,
            origin_ns: exposure_ns,
            input_ns: 0,
        },
        frame_index,
        dropped: u32::from(dropped),
        hidden_features,
        delay_ns,
    };
    Frame::new(exposure_ns + delay_ns + MS, Payload::InjectedFault(m))
}

fn record(frames: Vec<Frame>) -> Record {
    let header = RecordHeader::now("ns", "recorder test", vec![topic::INJECTED_FAULT.into()]);
    Record::from_frames(header, frames)
}

fn conrod() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/conrod.toml"))
        .expect("config/conrod.toml")
}

/// Two dropped frames (one also inside an occlusion and a spike), three
/// occluded frames (one also delayed) and two more delayed frames.
fn faulty_run() -> Vec<Frame> {
    vec![
        fault(3, true, 0, 0),
        fault(10, true, 2, 40 * MS),
        fault(11, false, 2, 0),
        fault(12, false, 1, 0),
        fault(13, false, 4, 15 * MS),
        fault(20, false, 0, 40 * MS),
        fault(21, false, 0, 62_500_000),
    ]
}

#[test]
fn injected_faults_are_counted_by_kind_and_a_dropped_frame_only_as_dropped() {
    let f = FaultsInjected::of_record(&record(faulty_run()));
    assert_eq!(f.frames_dropped, 2);
    assert_eq!(f.frames_with_hidden_features, 3);
    assert_eq!(
        f.hidden_feature_frames,
        2 + 1 + 4,
        "not the dropped frame's 2"
    );
    assert_eq!(f.frames_delayed, 3);
    assert_eq!(f.max_delay_ms, Some(62.5));
    assert!(!f.is_none());
    assert_eq!(
        f.to_text(),
        "2 frames dropped, 3 frames with hidden features (7 feature-frames), \
         3 frames delayed (max 62.5 ms)"
    );
}

#[test]
fn without_injected_faults_every_count_is_zero_and_the_row_is_absent() {
    let none = FaultsInjected::of_record(&record(Vec::new()));
    assert_eq!(none, FaultsInjected::default());
    assert_eq!(none.max_delay_ms, None);
    assert!(none.is_none());
    assert_eq!(none.to_text(), "none");
    let s = summarize(&record(Vec::new()), &conrod(), None);
    assert!(s.faults_injected.is_none());
    assert!(!s.to_text().contains("faults injected"), "{}", s.to_text());
    // Only delays: the text names nothing else.
    let delayed = FaultsInjected::of_record(&record(vec![fault(5, false, 0, MS)]));
    assert_eq!(delayed.to_text(), "1 frames delayed (max 1.0 ms)");
}

#[test]
fn the_summary_reports_injected_faults_and_older_summaries_still_parse() {
    let s = summarize(&record(faulty_run()), &conrod(), None);
    assert_eq!(s.faults_injected.frames_dropped, 2);
    assert_eq!(s.faults_injected.frames_delayed, 3);
    assert_eq!(s.message_counts.get(topic::INJECTED_FAULT), Some(&7));
    let text = s.to_text();
    assert!(
        text.lines()
            .any(|l| l.contains("faults injected") && l.contains("2 frames dropped")),
        "{text}"
    );
    let json = serde_json::to_value(&s).expect("json");
    assert_eq!(json["faults_injected"]["hidden_feature_frames"], 7);
    assert_eq!(json["faults_injected"]["max_delay_ms"], 62.5);
    let back: RunSummary = serde_json::from_value(json.clone()).expect("parse");
    assert_eq!(back.faults_injected, s.faults_injected);
    // A summary.json written before the field existed reads as no faults.
    let mut old = json;
    old.as_object_mut()
        .expect("object")
        .remove("faults_injected");
    let old: RunSummary = serde_json::from_value(old).expect("an older summary parses");
    assert!(old.faults_injected.is_none());
}

//! The file format: round trips of every payload kind and the damage a
//! reader must name (bad magic, wrong version, corrupt frame) or tolerate
//! (a truncated final frame).

use std::path::{Path, PathBuf};

use iceoryx2::prelude::PlacementDefault;

use super::*;
use crate::msg::{
    ControlStatus, Feature, Features, Header, ImageFrame, InjectedFault, JointCommand, JointState,
    PoseEstimate, SimTruth, Status, control_state, write_text,
};

/// A fresh directory per test under the system temp dir.
pub(super) fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cavs-record-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A payload without `Default` (large arrays), initialised on the heap.
pub(super) fn defaulted<T: PlacementDefault>() -> Box<T> {
    let mut b = Box::<T>::new_uninit();
    // SAFETY: `placement_default` initialises every field of the allocation.
    unsafe {
        T::placement_default(b.as_mut_ptr());
        b.assume_init()
    }
}

fn header(seq: u64) -> Header {
    Header {
        stamp_ns: 1_000 + seq,
        seq,
        origin_ns: 500 + seq,
        input_ns: 700 + seq,
    }
}

/// One payload of every kind, each with distinctive values.
pub(super) fn every_payload() -> Vec<Payload> {
    let mut js = JointState {
        header: header(1),
        loop_lateness_ns: 12_345,
        ..Default::default()
    };
    js.q_rad = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6];
    js.qd_rad_s[5] = f64::NAN;
    let cmd = JointCommand {
        header: header(2),
        q_target_rad: [1.0; 6],
        duration_s: 0.1,
        ..Default::default()
    };
    let mut frame = defaulted::<ImageFrame>();
    frame.header = header(3);
    frame.width_px = 1024;
    frame.height_px = 768;
    frame.q_at_exposure_rad[2] = 2.5;
    let mut features = Features {
        header: header(4),
        frame_seq: 3,
        count: 2,
        ..Default::default()
    };
    features.items[1] = Feature {
        model_index: 7,
        valid: 1,
        u_px: 511.25,
        v_px: 100.5,
    };
    let mut pose = defaulted::<PoseEstimate>();
    pose.header = header(5);
    pose.covariance[143] = 9.0;
    pose.c_t_o.xyz_m = [0.0, 0.1, 0.4];
    let mut status = defaulted::<Status>();
    status.header = header(6);
    write_text(&mut status.process, "mpc");
    write_text(&mut status.last_error, "QP infeasible at step 3");
    let mut control = defaulted::<ControlStatus>();
    control.header = header(7);
    control.state = control_state::CONVERGED;
    control.rms_px = 0.4;
    write_text(&mut control.reason, "rms below 0.5 px for 1 s");
    let truth = SimTruth {
        header: header(8),
        clearance_m: -0.001,
        ..Default::default()
    };
    vec![
        Payload::JointState(Box::new(js)),
        Payload::JointCommand(cmd),
        Payload::ImageMeta(ImageMeta::of(&frame)),
        Payload::Features(Box::new(features)),
        Payload::PoseEstimate(pose),
        Payload::Status {
            process: "mpc".into(),
            status,
        },
        Payload::ControlStatus(control),
        Payload::SimTruth(truth),
        Payload::InjectedFault(InjectedFault {
            header: header(9),
            frame_index: 42,
            dropped: 1,
            hidden_features: 3,
            delay_ns: 25_000_000,
        }),
    ]
}

fn record_header() -> RecordHeader {
    RecordHeader::now(
        "test-ns",
        "recorder 0.1.0",
        vec![topic::JOINT_STATE.into(), topic::status("mpc")],
    )
}

/// Writes `frames` and returns the file path and the byte offset of each
/// frame's length prefix.
fn write_record(dir: &Path, frames: &[Frame]) -> (PathBuf, Vec<u64>) {
    let path = dir.join(RECORD_FILE);
    let mut w = RecordWriter::create(&path, &record_header()).expect("create");
    let mut offsets = Vec::new();
    for f in frames {
        offsets.push(w.bytes());
        w.write(f).expect("write");
    }
    assert_eq!(w.finish().expect("finish"), frames.len() as u64);
    (path, offsets)
}

fn frames() -> Vec<Frame> {
    every_payload()
        .into_iter()
        .enumerate()
        .map(|(i, p)| Frame::new(10_000 + i as u64, p))
        .collect()
}

/// The frames a record of format `version` could hold (no later variants).
fn frames_of_version(version: u32) -> Vec<Frame> {
    let mut frames = frames();
    if version < 4 {
        frames.retain(|f| !matches!(f.payload, Payload::InjectedFault(_)));
    }
    frames
}

#[test]
fn every_payload_kind_round_trips_in_order() {
    let dir = temp_dir("roundtrip");
    let written = frames();
    let (path, _) = write_record(&dir, &written);
    let record = Record::open(&path).expect("open");
    assert!(!record.truncated_tail);
    assert_eq!(record.header, {
        let mut h = record_header();
        h.wall_clock_start_unix_ns = record.header.wall_clock_start_unix_ns;
        h.monotonic_start_ns = record.header.monotonic_start_ns;
        h
    });
    assert_eq!(record.frames.len(), written.len());
    for (a, b) in written.iter().zip(&record.frames) {
        // Debug covers every field (and prints NaN equal to itself).
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
    let topics: Vec<&str> = record.frames.iter().map(|f| f.topic.as_str()).collect();
    assert_eq!(
        topics,
        [
            "robot/joint_state",
            "robot/joint_command",
            "camera/image",
            "vision/features",
            "vision/pose",
            "status/mpc",
            "control/status",
            "sim/truth",
            "sim/faults"
        ]
    );
    // Typed accessors see exactly their kind.
    assert_eq!(record.joint_states().count(), 1);
    assert_eq!(record.joint_states().next().expect("js").1.q_rad[3], -0.4);
    assert_eq!(
        record.joint_commands().next().expect("cmd").1.duration_s,
        0.1
    );
    assert_eq!(record.images().next().expect("img").1.width_px, 1024);
    assert_eq!(
        record.features().next().expect("f").1.items[1].model_index,
        7
    );
    assert_eq!(record.poses().next().expect("pose").1.covariance[143], 9.0);
    let (_, process, status) = record.statuses().next().expect("status");
    assert_eq!(process, "mpc");
    assert_eq!(
        crate::msg::read_text(&status.last_error),
        "QP infeasible at step 3"
    );
    assert_eq!(record.control_status().next().expect("cs").1.rms_px, 0.4);
    let (recv, truth) = record.sim_truth().next().expect("truth");
    assert_eq!((recv, truth.clearance_m), (10_007, -0.001));
    let (recv, fault) = record.injected_faults().next().expect("fault");
    assert_eq!(
        (
            recv,
            fault.frame_index,
            fault.dropped,
            fault.hidden_features
        ),
        (10_008, 42, 1, 3)
    );
    assert_eq!(fault.delay_ns, 25_000_000);
    assert_eq!(record.injected_faults().count(), 1);
    let counts = record.counts_by_topic();
    assert_eq!(counts.len(), 9);
    assert!(counts.values().all(|&n| n == 1));
}

#[test]
fn a_file_without_the_magic_is_rejected_by_name() {
    let dir = temp_dir("magic");
    let path = dir.join("not-a-record.cavsrec");
    std::fs::write(&path, b"PNG\x89 this is something else").expect("write");
    let e = Record::open(&path).expect_err("bad magic");
    assert!(matches!(e, RecordError::BadMagic { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("not-a-record.cavsrec") && text.contains("not a cavs record"),
        "{text}"
    );
    std::fs::write(&path, b"CAV").expect("write");
    assert!(matches!(
        Record::open(&path).expect_err("short"),
        RecordError::BadMagic { .. }
    ));
    let missing = Record::open(&dir.join("absent")).expect_err("missing");
    assert!(matches!(missing, RecordError::Io { .. }), "{missing}");
}

#[test]
fn another_format_version_is_rejected_naming_both_versions() {
    let dir = temp_dir("version");
    let (path, _) = write_record(&dir, &frames());
    let mut bytes = std::fs::read(&path).expect("read");
    bytes[8..12].copy_from_slice(&7u32.to_le_bytes());
    std::fs::write(&path, &bytes).expect("write");
    let e = Record::open(&path).expect_err("version");
    assert!(
        matches!(
            e,
            RecordError::UnsupportedVersion {
                found: 7,
                expected: FORMAT_VERSION,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("version 7, expected 2 to 4"), "{e}");
    bytes[8..12].copy_from_slice(&1u32.to_le_bytes());
    std::fs::write(&path, &bytes).expect("write");
    let e = Record::open(&path).expect_err("version 1");
    assert!(e.to_string().contains("version 1, expected 2 to 4"), "{e}");
}

#[test]
fn version_2_and_3_records_still_read() {
    // 2: before the planned-path payload; 3: before the injected-fault one.
    for version in [2u32, 3] {
        let dir = temp_dir(&format!("version-{version}"));
        let written = frames_of_version(version);
        let (path, _) = write_record(&dir, &written);
        let mut bytes = std::fs::read(&path).expect("read");
        bytes[8..12].copy_from_slice(&version.to_le_bytes());
        std::fs::write(&path, &bytes).expect("write");
        let old = Record::open(&path).unwrap_or_else(|e| panic!("version {version}: {e}"));
        assert_eq!(old.frames.len(), written.len(), "version {version}");
        for (a, b) in written.iter().zip(&old.frames) {
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "version {version}");
        }
        assert_eq!(old.injected_faults().count(), 0);
    }
}

#[test]
fn the_injected_fault_payload_is_variant_9_with_its_fields_in_order() {
    let fault = InjectedFault {
        header: header(1),
        frame_index: 0x0102,
        dropped: 1,
        hidden_features: 2,
        delay_ns: 7,
    };
    let bytes = bincode::serde::encode_to_vec(Payload::InjectedFault(fault), bincode_config())
        .expect("encode");
    assert_eq!(bytes.len(), 4 + 32 + 8 + 4 + 4 + 8);
    assert_eq!(u32::from_le_bytes(bytes[..4].try_into().expect("4")), 9);
    let field = |at: usize, n: usize| {
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(&bytes[at..at + n]);
        u64::from_le_bytes(b)
    };
    // After the variant index and the 32-byte header.
    assert_eq!(field(36, 8), 0x0102);
    assert_eq!(field(44, 4), 1);
    assert_eq!(field(48, 4), 2);
    assert_eq!(field(52, 8), 7);
}

#[test]
fn a_truncated_final_frame_is_dropped_and_reported() {
    let dir = temp_dir("truncated");
    let written = frames();
    let (path, offsets) = write_record(&dir, &written);
    let full = std::fs::read(&path).expect("read");
    let last = *offsets.last().expect("offsets") as usize;
    // Cut inside the last body, inside its length prefix, and exactly at it.
    for (cut, truncated) in [(full.len() - 3, true), (last + 2, true), (last, false)] {
        std::fs::write(&path, &full[..cut]).expect("write");
        let record = Record::open(&path).expect("a cut tail is not an error");
        assert_eq!(record.frames.len(), written.len() - 1, "cut at {cut}");
        assert_eq!(record.truncated_tail, truncated, "cut at {cut}");
    }
}

#[test]
fn a_damaged_frame_is_an_error_at_its_byte_offset() {
    let dir = temp_dir("corrupt");
    let (path, offsets) = write_record(&dir, &frames());
    let full = std::fs::read(&path).expect("read");
    let at = offsets[2] as usize;
    // An absurd length.
    let mut bytes = full.clone();
    bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(&path, &bytes).expect("write");
    let e = Record::open(&path).expect_err("corrupt length");
    assert!(
        matches!(e, RecordError::CorruptFrame { offset, .. } if offset == at as u64),
        "{e}"
    );
    assert!(e.to_string().contains(&format!("byte offset {at}")), "{e}");
    // An unknown payload variant: the u32 after recv_ns and the topic string.
    let mut bytes = full;
    let topic_len = u64::from_le_bytes(bytes[at + 12..at + 20].try_into().expect("8 bytes"));
    let variant = at + 20 + topic_len as usize;
    bytes[variant..variant + 4].copy_from_slice(&99u32.to_le_bytes());
    std::fs::write(&path, &bytes).expect("write");
    let e = Record::open(&path).expect_err("corrupt body");
    assert!(
        matches!(e, RecordError::CorruptFrame { offset, .. } if offset == at as u64),
        "{e}"
    );
}

#[test]
fn the_header_layout_matches_the_documented_format() {
    let dir = temp_dir("layout");
    let (path, offsets) = write_record(&dir, &[]);
    let bytes = std::fs::read(&path).expect("read");
    assert!(offsets.is_empty());
    assert_eq!(&bytes[..8], b"CAVSREC\0");
    assert_eq!(
        u32::from_le_bytes(bytes[8..12].try_into().expect("4")),
        FORMAT_VERSION
    );
    let len = u32::from_le_bytes(bytes[12..16].try_into().expect("4")) as usize;
    assert_eq!(bytes.len(), 16 + len);
    // The namespace is the first field: a u64 length, then UTF-8.
    assert_eq!(u64::from_le_bytes(bytes[16..24].try_into().expect("8")), 7);
    assert_eq!(&bytes[24..31], b"test-ns");
    let record = Record::open(&path).expect("open");
    assert!(record.frames.is_empty() && !record.truncated_tail);
    assert_eq!(record.duration_s(), 0.0);
}

#[test]
fn a_resumed_record_drops_the_half_written_frame_and_continues() {
    let dir = temp_dir("resume");
    let written = frames();
    let (path, _) = write_record(&dir, &written);
    // The previous recorder died mid-frame: a length prefix and half a body.
    let mut bytes = std::fs::read(&path).expect("read");
    bytes.extend_from_slice(&100u32.to_le_bytes());
    bytes.extend_from_slice(&[7u8; 40]);
    std::fs::write(&path, &bytes).expect("write");
    assert!(Record::open(&path).expect("readable").truncated_tail);

    let (mut w, header) = RecordWriter::resume(&path).expect("resume");
    assert_eq!(header.namespace, record_header().namespace);
    assert_eq!(header.topics, record_header().topics);
    assert_eq!(w.frames(), written.len() as u64);
    for f in &written[..3] {
        w.write(f).expect("write");
    }
    assert_eq!(w.finish().expect("finish"), written.len() as u64 + 3);
    let back = Record::open(&path).expect("the continued record reads");
    assert!(!back.truncated_tail);
    assert_eq!(back.frames.len(), written.len() + 3);
    assert_eq!(back.frames[written.len()].recv_ns, written[0].recv_ns);
}

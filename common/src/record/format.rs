//! The record's data types and their byte encoding (see the module doc of
//! [`crate::record`] for the layout).

use std::borrow::Cow;

use bincode::config::{Configuration, Fixint, LittleEndian, NoLimit};
use serde::{Deserialize, Serialize};

use crate::bus::Message;
use crate::msg::{
    ControlStatus, Features, Header, ImageFrame, InjectedFault, JointCommand, JointState, Joints,
    PlannedPath, PoseEstimate, SimTruth, Status,
};

/// First bytes of every record file.
pub const MAGIC: [u8; 8] = *b"CAVSREC\0";
/// The format version this code writes and reads.
pub const FORMAT_VERSION: u32 = 4;
/// The oldest version a reader still accepts (3 and 4 only appended payload
/// variants, so older files decode unchanged).
pub const OLDEST_READABLE_VERSION: u32 = 2;
/// Largest frame (and header) a reader accepts: far above the largest payload
/// (a few KiB), so that a corrupt length is reported instead of allocated.
pub const MAX_FRAME_BYTES: u32 = 1 << 20;

/// The bincode configuration of the format: fixed-width little-endian
/// integers, so that a reader in another language needs no varint decoder.
pub fn bincode_config() -> Configuration<LittleEndian, Fixint, NoLimit> {
    bincode::config::standard()
        .with_little_endian()
        .with_fixed_int_encoding()
}

/// Topic names below the namespace, as stored in [`Frame::topic`].
pub mod topic {
    use super::*;

    pub const JOINT_STATE: &str = <JointState as Message>::TOPIC;
    pub const JOINT_COMMAND: &str = <JointCommand as Message>::TOPIC;
    pub const IMAGE: &str = <ImageFrame as Message>::TOPIC;
    pub const FEATURES: &str = <Features as Message>::TOPIC;
    pub const POSE: &str = <PoseEstimate as Message>::TOPIC;
    pub const CONTROL_STATUS: &str = <ControlStatus as Message>::TOPIC;
    pub const SIM_TRUTH: &str = <SimTruth as Message>::TOPIC;
    pub const PLANNED_PATH: &str = <PlannedPath as Message>::TOPIC;
    pub const INJECTED_FAULT: &str = <InjectedFault as Message>::TOPIC;

    /// `status/<process>`.
    pub fn status(process: &str) -> String {
        format!("{}/{process}", <Status as Message>::TOPIC)
    }
}

/// Who wrote the record and when; the first thing after the version.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordHeader {
    /// Namespace of the recorded pipeline (`--ns`).
    pub namespace: String,
    /// Wall-clock (UTC) time the recording started, ns since the Unix epoch:
    /// lines the record up with the process logs.
    pub wall_clock_start_unix_ns: u64,
    /// CLOCK_MONOTONIC at the same instant, ns: the time base of every stamp.
    pub monotonic_start_ns: u64,
    /// `recorder <version>` of the program that wrote the file.
    pub recorder_version: String,
    /// Every topic subscribed, so that a silent topic shows up with zero messages.
    pub topics: Vec<String>,
}

impl RecordHeader {
    /// A header stamped with the current wall-clock and monotonic times.
    pub fn now(namespace: &str, recorder_version: &str, topics: Vec<String>) -> RecordHeader {
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        RecordHeader {
            namespace: namespace.to_string(),
            wall_clock_start_unix_ns: wall,
            monotonic_start_ns: crate::timing::now_ns(),
            recorder_version: recorder_version.to_string(),
            topics,
        }
    }
}

/// What the record keeps of a camera frame: everything but the pixels.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ImageMeta {
    /// `origin_ns` is the exposure time.
    pub header: Header,
    pub width_px: u32,
    pub height_px: u32,
    pub q_at_exposure_rad: Joints,
    pub qd_at_exposure_rad_s: Joints,
}

impl ImageMeta {
    pub fn of(frame: &ImageFrame) -> ImageMeta {
        ImageMeta {
            header: frame.header,
            width_px: frame.width_px,
            height_px: frame.height_px,
            q_at_exposure_rad: frame.q_at_exposure_rad,
            qd_at_exposure_rad_s: frame.qd_at_exposure_rad_s,
        }
    }
}

/// One received message. Large payloads are boxed so that a record held in
/// memory costs about its file size, not the largest variant per frame.
/// The variant order is part of the format (its u32 index is stored).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum Payload {
    JointState(Box<JointState>),
    JointCommand(JointCommand),
    ImageMeta(ImageMeta),
    Features(Box<Features>),
    PoseEstimate(Box<PoseEstimate>),
    /// A heartbeat of `process` (the instance of `status/<process>`).
    Status {
        process: String,
        status: Box<Status>,
    },
    ControlStatus(Box<ControlStatus>),
    SimTruth(SimTruth),
    PlannedPath(Box<PlannedPath>),
    /// A fault the simulated camera injected into one frame (version 4).
    InjectedFault(InjectedFault),
}

impl Payload {
    pub fn header(&self) -> &Header {
        match self {
            Payload::JointState(m) => &m.header,
            Payload::JointCommand(m) => &m.header,
            Payload::ImageMeta(m) => &m.header,
            Payload::Features(m) => &m.header,
            Payload::PoseEstimate(m) => &m.header,
            Payload::Status { status, .. } => &status.header,
            Payload::ControlStatus(m) => &m.header,
            Payload::SimTruth(m) => &m.header,
            Payload::PlannedPath(m) => &m.header,
            Payload::InjectedFault(m) => &m.header,
        }
    }

    /// The topic (below the namespace) this payload travels on.
    pub fn topic(&self) -> Cow<'static, str> {
        Cow::Borrowed(match self {
            Payload::JointState(_) => topic::JOINT_STATE,
            Payload::JointCommand(_) => topic::JOINT_COMMAND,
            Payload::ImageMeta(_) => topic::IMAGE,
            Payload::Features(_) => topic::FEATURES,
            Payload::PoseEstimate(_) => topic::POSE,
            Payload::Status { process, .. } => return Cow::Owned(topic::status(process)),
            Payload::ControlStatus(_) => topic::CONTROL_STATUS,
            Payload::SimTruth(_) => topic::SIM_TRUTH,
            Payload::PlannedPath(_) => topic::PLANNED_PATH,
            Payload::InjectedFault(_) => topic::INJECTED_FAULT,
        })
    }
}

/// One record entry: a message and when the recorder took it off the bus.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Frame {
    /// CLOCK_MONOTONIC when the recorder received the message, ns.
    pub recv_ns: u64,
    /// Topic below the namespace, e.g. `robot/joint_state`, `status/mpc`.
    pub topic: String,
    pub payload: Payload,
}

impl Frame {
    /// A frame on the payload's own topic.
    pub fn new(recv_ns: u64, payload: Payload) -> Frame {
        Frame {
            recv_ns,
            topic: payload.topic().into_owned(),
            payload,
        }
    }
}

//! Reading a record back: a streaming frame reader and the whole-file
//! [`Record`] with typed accessors.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::RecordError;
use super::format::{
    FORMAT_VERSION, Frame, ImageMeta, MAGIC, MAX_FRAME_BYTES, OLDEST_READABLE_VERSION, Payload,
    RecordHeader, bincode_config,
};
use crate::msg::{
    ControlStatus, Features, InjectedFault, JointCommand, JointState, PlannedPath, PoseEstimate,
    SimTruth, Status,
};

/// Reads frames one at a time, so that a long record need not fit in memory.
pub struct RecordReader<R: Read> {
    path: PathBuf,
    input: R,
    header: RecordHeader,
    /// Byte offset of the next frame's length prefix.
    offset: u64,
    truncated_tail: bool,
    done: bool,
}

impl RecordReader<BufReader<File>> {
    /// Opens `path` and reads its magic, version and header.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let file = File::open(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            what: "cannot open the record file",
            source,
        })?;
        RecordReader::new(path, BufReader::with_capacity(1 << 16, file))
    }
}

impl<R: Read> RecordReader<R> {
    /// Reads the magic, version and header from `input`; `path` names it in errors.
    pub fn new(path: &Path, mut input: R) -> Result<Self, RecordError> {
        let bad_header = |what: String| RecordError::BadHeader {
            path: path.to_path_buf(),
            what,
        };
        let mut preamble = [0u8; 16];
        let got = read_full(&mut input, &mut preamble, path)?;
        if got < MAGIC.len() || preamble[..MAGIC.len()] != MAGIC {
            return Err(RecordError::BadMagic {
                path: path.to_path_buf(),
                found: preamble[..got.min(MAGIC.len())].to_vec(),
                expected: MAGIC.to_vec(),
            });
        }
        if got < preamble.len() {
            return Err(bad_header(format!("the file ends after {got} bytes")));
        }
        let version = u32::from_le_bytes([preamble[8], preamble[9], preamble[10], preamble[11]]);
        // Versions 3 and 4 only appended payload variants: 2 and 3 read as is.
        if !(OLDEST_READABLE_VERSION..=FORMAT_VERSION).contains(&version) {
            return Err(RecordError::UnsupportedVersion {
                path: path.to_path_buf(),
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        let len = u32::from_le_bytes([preamble[12], preamble[13], preamble[14], preamble[15]]);
        if len > MAX_FRAME_BYTES {
            return Err(bad_header(format!(
                "length {len}, more than {MAX_FRAME_BYTES}"
            )));
        }
        let mut body = vec![0u8; len as usize];
        if read_full(&mut input, &mut body, path)? < body.len() {
            return Err(bad_header("the file ends inside the header".into()));
        }
        let header = decode::<RecordHeader>(&body).map_err(bad_header)?;
        Ok(RecordReader {
            path: path.to_path_buf(),
            input,
            header,
            offset: preamble.len() as u64 + u64::from(len),
            truncated_tail: false,
            done: false,
        })
    }

    pub fn header(&self) -> &RecordHeader {
        &self.header
    }

    /// Byte offset just past the last complete frame read so far.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// True once the reader met a final frame cut short (and dropped it).
    pub fn truncated_tail(&self) -> bool {
        self.truncated_tail
    }

    /// The next frame; `None` at the end of the file or at a truncated tail.
    pub fn next_frame(&mut self) -> Result<Option<Frame>, RecordError> {
        if self.done {
            return Ok(None);
        }
        let at = self.offset;
        let corrupt = |what: String| RecordError::CorruptFrame {
            path: self.path.clone(),
            offset: at,
            what,
        };
        let mut prefix = [0u8; 4];
        let got = read_full(&mut self.input, &mut prefix, &self.path)?;
        if got < prefix.len() {
            self.done = true;
            self.truncated_tail = got > 0;
            return Ok(None);
        }
        let len = u32::from_le_bytes(prefix);
        if len == 0 || len > MAX_FRAME_BYTES {
            return Err(corrupt(format!(
                "length {len}, expected 1..={MAX_FRAME_BYTES}"
            )));
        }
        let mut body = vec![0u8; len as usize];
        if read_full(&mut self.input, &mut body, &self.path)? < body.len() {
            self.done = true;
            self.truncated_tail = true;
            return Ok(None);
        }
        let frame = decode::<Frame>(&body).map_err(corrupt)?;
        self.offset += 4 + u64::from(len);
        Ok(Some(frame))
    }
}

/// Decodes exactly one value filling `bytes`.
fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    let (value, used) = bincode::serde::decode_from_slice::<T, _>(bytes, bincode_config())
        .map_err(|e| e.to_string())?;
    if used != bytes.len() {
        return Err(format!(
            "{} bytes left over after decoding",
            bytes.len() - used
        ));
    }
    Ok(value)
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_full(input: &mut impl Read, buf: &mut [u8], path: &Path) -> Result<usize, RecordError> {
    let mut filled = 0;
    while filled < buf.len() {
        match input.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(source) => {
                return Err(RecordError::Io {
                    path: path.to_path_buf(),
                    what: "cannot read the record file",
                    source,
                });
            }
        }
    }
    Ok(filled)
}

/// A whole record in memory, frames in the order they were received.
#[derive(Debug, Clone)]
pub struct Record {
    pub path: PathBuf,
    pub header: RecordHeader,
    pub frames: Vec<Frame>,
    /// The final frame was cut short (the recorder died mid-write) and is not
    /// in `frames`; every earlier frame is intact.
    pub truncated_tail: bool,
}

macro_rules! typed {
    ($(#[$doc:meta])* $name:ident, $variant:ident, $ty:ty) => {
        $(#[$doc])*
        pub fn $name(&self) -> impl Iterator<Item = (u64, &$ty)> + '_ {
            self.frames.iter().filter_map(|f| match &f.payload {
                // Deref coercion: boxed and inline payloads alike.
                Payload::$variant(m) => {
                    let message: &$ty = m;
                    Some((f.recv_ns, message))
                }
                _ => None,
            })
        }
    };
}

impl Record {
    /// Reads every frame of `path`. A truncated final frame is not an error
    /// (see [`Record::truncated_tail`]); anything else wrong is.
    pub fn open(path: &Path) -> Result<Record, RecordError> {
        let mut reader = RecordReader::open(path)?;
        let mut frames = Vec::new();
        while let Some(frame) = reader.next_frame()? {
            frames.push(frame);
        }
        Ok(Record {
            path: path.to_path_buf(),
            header: reader.header().clone(),
            frames,
            truncated_tail: reader.truncated_tail(),
        })
    }

    /// A record assembled in memory (tests, tools).
    pub fn from_frames(header: RecordHeader, frames: Vec<Frame>) -> Record {
        Record {
            path: PathBuf::new(),
            header,
            frames,
            truncated_tail: false,
        }
    }

    typed!(
        /// `(recv_ns, message)` of every `robot/joint_state`.
        joint_states, JointState, JointState
    );
    typed!(
        /// `(recv_ns, message)` of every `robot/joint_command`.
        joint_commands, JointCommand, JointCommand
    );
    typed!(
        /// `(recv_ns, metadata)` of every `camera/image`.
        images, ImageMeta, ImageMeta
    );
    typed!(
        /// `(recv_ns, message)` of every `vision/features`.
        features, Features, Features
    );
    typed!(
        /// `(recv_ns, message)` of every `vision/pose`.
        poses, PoseEstimate, PoseEstimate
    );
    typed!(
        /// `(recv_ns, message)` of every `control/status`.
        control_status, ControlStatus, ControlStatus
    );
    typed!(
        /// `(recv_ns, message)` of every `sim/truth`.
        sim_truth, SimTruth, SimTruth
    );
    typed!(
        /// `(recv_ns, message)` of every `planning/path`.
        planned_paths, PlannedPath, PlannedPath
    );
    typed!(
        /// `(recv_ns, message)` of every `sim/faults`.
        injected_faults, InjectedFault, InjectedFault
    );

    /// `(recv_ns, process, heartbeat)` of every `status/<process>`.
    pub fn statuses(&self) -> impl Iterator<Item = (u64, &str, &Status)> + '_ {
        self.frames.iter().filter_map(|f| match &f.payload {
            Payload::Status { process, status } => Some((f.recv_ns, process.as_str(), &**status)),
            _ => None,
        })
    }

    /// Messages per topic, including subscribed topics that stayed silent.
    pub fn counts_by_topic(&self) -> BTreeMap<String, u64> {
        let mut counts: BTreeMap<String, u64> =
            self.header.topics.iter().map(|t| (t.clone(), 0)).collect();
        for f in &self.frames {
            *counts.entry(f.topic.clone()).or_default() += 1;
        }
        counts
    }

    /// Time from the first to the last frame received, s (0 with under two frames).
    pub fn duration_s(&self) -> f64 {
        match (self.frames.first(), self.frames.last()) {
            (Some(a), Some(b)) => b.recv_ns.saturating_sub(a.recv_ns) as f64 * 1e-9,
            _ => 0.0,
        }
    }
}

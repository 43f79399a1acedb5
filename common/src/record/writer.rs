//! Appending frames to a record file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::RecordError;
use super::format::bincode_config;
use super::format::{FORMAT_VERSION, Frame, MAGIC, MAX_FRAME_BYTES, Payload, RecordHeader};

/// Writes a record: the header at creation, then one length-prefixed frame
/// per [`RecordWriter::write`]. Buffered; the caller decides when to
/// [`flush`](RecordWriter::flush) (the recorder does at least twice a second
/// so that a killed recorder loses little).
pub struct RecordWriter {
    path: PathBuf,
    out: BufWriter<File>,
    /// Reused encoding buffer: one frame's bytes.
    scratch: Vec<u8>,
    frames: u64,
    bytes: u64,
}

impl RecordWriter {
    /// Creates (or truncates) `path` and writes the magic, version and header.
    pub fn create(path: &Path, header: &RecordHeader) -> Result<RecordWriter, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            what: "cannot create the record file",
            source,
        })?;
        let mut writer = RecordWriter {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, file),
            scratch: Vec::with_capacity(4096),
            frames: 0,
            bytes: 0,
        };
        let mut preamble = Vec::with_capacity(16);
        preamble.extend_from_slice(&MAGIC);
        preamble.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        writer.put(&preamble, "cannot write the header")?;
        writer.put_prefixed(header, "cannot write the header")?;
        writer.flush()?;
        Ok(writer)
    }

    /// Continues the record at `path` (a restarted recorder): reads its
    /// header and frames, cuts off a final frame the previous writer left
    /// half written, and appends from there. Returns the writer and the
    /// record's header.
    pub fn resume(path: &Path) -> Result<(RecordWriter, RecordHeader), RecordError> {
        let mut reader = super::reader::RecordReader::open(path)?;
        let mut frames = 0;
        while reader.next_frame()?.is_some() {
            frames += 1;
        }
        let end = reader.offset();
        let header = reader.header().clone();
        let io = |what: &'static str| {
            move |source| RecordError::Io {
                path: path.to_path_buf(),
                what,
                source,
            }
        };
        let mut file = File::options()
            .write(true)
            .open(path)
            .map_err(io("cannot open the record file to continue it"))?;
        file.set_len(end)
            .map_err(io("cannot cut the half-written final frame"))?;
        std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(end))
            .map_err(io("cannot seek to the end of the record"))?;
        let writer = RecordWriter {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, file),
            scratch: Vec::with_capacity(4096),
            frames,
            bytes: end,
        };
        Ok((writer, header))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Bytes written so far, header included.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// Appends one frame (buffered).
    pub fn write(&mut self, frame: &Frame) -> Result<(), RecordError> {
        self.put_prefixed(frame, "cannot write a frame")?;
        self.frames += 1;
        Ok(())
    }

    /// Appends `payload` received at `recv_ns` on its own topic.
    pub fn write_payload(&mut self, recv_ns: u64, payload: Payload) -> Result<(), RecordError> {
        self.write(&Frame::new(recv_ns, payload))
    }

    /// Pushes the buffered frames to the file.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.out.flush().map_err(|source| RecordError::Io {
            path: self.path.clone(),
            what: "cannot flush the record file",
            source,
        })
    }

    /// Flushes and syncs the file to disk; the end of a recording.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.flush()?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(|source| RecordError::Io {
                path: self.path.clone(),
                what: "cannot sync the record file",
                source,
            })?;
        Ok(self.frames)
    }

    fn put_prefixed(
        &mut self,
        value: &impl Serialize,
        what: &'static str,
    ) -> Result<(), RecordError> {
        let mut scratch = core::mem::take(&mut self.scratch);
        scratch.clear();
        scratch.extend_from_slice(&[0; 4]);
        let encoded = bincode::serde::encode_into_std_write(value, &mut scratch, bincode_config());
        let result = match encoded {
            Err(e) => Err(RecordError::Encode {
                path: self.path.clone(),
                what: e.to_string(),
            }),
            Ok(n) if n > MAX_FRAME_BYTES as usize => Err(RecordError::Encode {
                path: self.path.clone(),
                what: format!("{n} bytes, more than the {MAX_FRAME_BYTES} a reader accepts"),
            }),
            Ok(n) => {
                scratch[..4].copy_from_slice(&(n as u32).to_le_bytes());
                self.put(&scratch, what)
            }
        };
        self.scratch = scratch;
        result
    }

    fn put(&mut self, bytes: &[u8], what: &'static str) -> Result<(), RecordError> {
        self.out
            .write_all(bytes)
            .map_err(|source| RecordError::Io {
                path: self.path.clone(),
                what,
                source,
            })?;
        self.bytes += bytes.len() as u64;
        Ok(())
    }
}

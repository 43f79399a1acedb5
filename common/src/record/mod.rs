//! The run record `record.cavsrec` (docs/DESIGN.md §11 (records)): every message the recorder
//! received, with its topic and receive stamp, so that a run can be judged
//! (converged? collision? limits? latency?) after the processes are gone.
//!
//! # File format, version 4
//!
//! Version 2 added `Header::input_ns` to every message; version 1 records
//! are refused with the version named. Version 3 appended the
//! `PlannedPath` payload and version 4 the `InjectedFault` payload
//! (`sim/faults`); version 2 and 3 records read unchanged (they simply hold
//! none of the newer variants).
//!
//! All integers are little endian. The file is
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `b"CAVSREC\0"` ([`MAGIC`]) |
//! | 4 | format version, u32 ([`FORMAT_VERSION`]) |
//! | 4 | header length H, u32 |
//! | H | [`RecordHeader`], bincode |
//! | then, repeated to the end of the file: | |
//! | 4 | frame length L, u32 (at most [`MAX_FRAME_BYTES`]) |
//! | L | [`Frame`], bincode |
//!
//! "bincode" is bincode 2 through serde with
//! `config::standard().with_little_endian().with_fixed_int_encoding()`
//! ([`bincode_config`]): integers and floats fixed width little endian,
//! `bool` one byte, `String`/`Vec` a u64 length then the elements, fixed
//! arrays the elements only, `Option` a u8 tag (0 none, 1 some) then the value,
//! enums a u32 variant index (declaration order of [`Payload`]) then the
//! fields, structs their fields in declaration order (see `common::msg` for
//! the payloads; [`ImageMeta`] replaces the image, whose pixels are not kept).
//!
//! Length prefixes make the stream resumable after a crash: a final frame cut
//! short (the recorder was killed mid-write) is dropped and reported as
//! [`Record::truncated_tail`], while a complete frame that does not decode is
//! an error naming its byte offset. A reader rejects a version it does not
//! know instead of guessing; a new field means a new version.
//!
//! Besides the format: [`gaps`] detects lost messages from the header
//! sequence numbers (live in the recorder, offline in the summary),
//! [`faults`] counts the camera's injected faults, and [`summary`]
//! condenses a record into the run's `summary.json`.

mod error;
pub mod faults;
mod format;
pub mod gaps;
mod image_checks;
pub mod motion_bound;
pub mod motion_truth;
mod reader;
mod report;
pub mod stages;
pub mod summary;
mod writer;

pub use error::RecordError;
pub use faults::FaultsInjected;
pub use format::{
    FORMAT_VERSION, Frame, ImageMeta, MAGIC, MAX_FRAME_BYTES, OLDEST_READABLE_VERSION, Payload,
    RecordHeader, bincode_config, topic,
};
pub use gaps::{SeqEvent, SeqTracker, TopicSeqStats, seq_table};
pub use reader::{Record, RecordReader};
pub use report::{SUMMARY_FILE, summarize_run_dir, write_summary_json};
pub use stages::{StageLatency, StageSamples, stage_latency, stage_samples};
pub use summary::{LatencyStats, RunSummary, summarize};
pub use writer::RecordWriter;

/// File name of the record inside a run directory.
pub const RECORD_FILE: &str = "record.cavsrec";

#[cfg(test)]
mod faults_tests;
#[cfg(test)]
mod motion_truth_tests;
#[cfg(test)]
mod stages_tests;
#[cfg(test)]
mod summary_tests;
#[cfg(test)]
mod tests;

//! What can be wrong with a record file, always naming the file.

use std::path::PathBuf;

/// A record that cannot be written or read, as one line naming the file and
/// what was wrong with it.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: {what}: {source}", path.display())]
    Io {
        path: PathBuf,
        /// What was being done ("cannot create the file", "cannot write a frame").
        what: &'static str,
        source: std::io::Error,
    },
    #[error("{}: not a cavs record (magic bytes {found:02x?}, expected {expected:02x?})", path.display())]
    BadMagic {
        path: PathBuf,
        found: Vec<u8>,
        expected: Vec<u8>,
    },
    #[error(
        "{}: unsupported record format version {found}, expected {} to {expected}",
        path.display(),
        super::OLDEST_READABLE_VERSION
    )]
    UnsupportedVersion {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    #[error("{}: bad record header: {what}", path.display())]
    BadHeader { path: PathBuf, what: String },
    #[error("{}: corrupt frame at byte offset {offset}: {what}", path.display())]
    CorruptFrame {
        path: PathBuf,
        offset: u64,
        what: String,
    },
    #[error("{}: cannot encode a frame: {what}", path.display())]
    Encode { path: PathBuf, what: String },
}

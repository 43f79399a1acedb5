//! The simulated arm's encoders: where a restarted joint server finds the
//! arm (docs/DESIGN.md §7 (joint server)).
//!
//! A real driver reads its encoders at start-up, so a restarted controller
//! starts from where the arm is. The simulated arm lives inside the joint
//! server process, and an iceoryx2 publisher's history dies with it, so the
//! newest measured state cannot be read back from `robot/joint_state` once
//! the process is gone. Instead the joint server writes every measured state
//! it publishes into a small file of the run; a restarted joint server of the
//! same run and namespace resumes from it.
//!
//! The file holds two slots written alternately, each with a sequence number
//! and a checksum: a process killed in the middle of a write leaves the
//! other slot intact, and a torn slot is recognised and ignored.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use crate::JOINTS;

/// The file's name in the run directory.
pub const ENCODER_FILE: &str = "joint_server_encoders.bin";

const MAGIC: [u8; 8] = *b"CAVSENC1";
/// Magic, namespace hash, sequence, stamp, q, qd, checksum.
const SLOT_BYTES: usize = 8 + 8 + 8 + 8 + 2 * JOINTS * 8 + 8;

/// One measured state of the arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderReading {
    /// CLOCK_MONOTONIC time of the measurement, ns.
    pub stamp_ns: u64,
    pub q_rad: [f64; JOINTS],
    pub qd_rad_s: [f64; JOINTS],
}

/// FNV-1a, 64 bit: enough to tell a torn slot from a whole one.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Identifies the namespace, so a file of another pipeline is never used.
fn namespace_hash(ns: &str) -> u64 {
    fnv1a(ns.as_bytes())
}

fn encode(ns_hash: u64, seq: u64, r: &EncoderReading) -> [u8; SLOT_BYTES] {
    let mut out = [0u8; SLOT_BYTES];
    let mut at = 0;
    let mut put = |bytes: &[u8]| {
        out[at..at + bytes.len()].copy_from_slice(bytes);
        at += bytes.len();
    };
    put(&MAGIC);
    put(&ns_hash.to_le_bytes());
    put(&seq.to_le_bytes());
    put(&r.stamp_ns.to_le_bytes());
    for v in r.q_rad.iter().chain(r.qd_rad_s.iter()) {
        put(&v.to_le_bytes());
    }
    let sum = fnv1a(&out[..SLOT_BYTES - 8]);
    out[SLOT_BYTES - 8..].copy_from_slice(&sum.to_le_bytes());
    out
}

/// The slot's sequence number and reading, if it is whole and of `ns_hash`.
fn decode(ns_hash: u64, slot: &[u8]) -> Option<(u64, EncoderReading)> {
    let word = |i: usize| -> u64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&slot[i * 8..i * 8 + 8]);
        u64::from_le_bytes(b)
    };
    if slot.len() != SLOT_BYTES || slot[..8] != MAGIC || word(1) != ns_hash {
        return None;
    }
    if word(SLOT_BYTES / 8 - 1) != fnv1a(&slot[..SLOT_BYTES - 8]) {
        return None;
    }
    let joint = |k: usize| f64::from_bits(word(4 + k));
    let reading = EncoderReading {
        stamp_ns: word(3),
        q_rad: std::array::from_fn(joint),
        qd_rad_s: std::array::from_fn(|j| joint(JOINTS + j)),
    };
    let finite = reading
        .q_rad
        .iter()
        .chain(reading.qd_rad_s.iter())
        .all(|v| v.is_finite());
    finite.then_some((word(2), reading))
}

/// Writes the measured state every cycle (one `pwrite` of one slot).
pub struct EncoderWriter {
    file: File,
    path: PathBuf,
    ns_hash: u64,
    seq: u64,
}

impl EncoderWriter {
    /// Opens (or creates) the file; the slots already in it stay readable
    /// until overwritten, and sequence numbers continue after theirs.
    pub fn open(path: &Path, ns: &str) -> Result<Self, String> {
        let file = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| format!("encoder file {}: {e}", path.display()))?;
        let ns_hash = namespace_hash(ns);
        let seq = read_slots(&file, ns_hash).map_or(0, |(seq, _)| seq);
        Ok(EncoderWriter {
            file,
            path: path.to_path_buf(),
            ns_hash,
            seq,
        })
    }

    pub fn write(&mut self, reading: &EncoderReading) -> Result<(), String> {
        self.seq += 1;
        let slot = (self.seq % 2) as usize;
        let bytes = encode(self.ns_hash, self.seq, reading);
        self.file
            .write_all_at(&bytes, (slot * SLOT_BYTES) as u64)
            .map_err(|e| format!("encoder file {}: {e}", self.path.display()))
    }
}

fn read_slots(file: &File, ns_hash: u64) -> Option<(u64, EncoderReading)> {
    let mut bytes = [0u8; 2 * SLOT_BYTES];
    let mut filled = 0;
    while filled < bytes.len() {
        match file.read_at(&mut bytes[filled..], filled as u64) {
            Ok(0) | Err(_) => break,
            Ok(n) => filled += n,
        }
    }
    bytes[..filled]
        .chunks_exact(SLOT_BYTES)
        .filter_map(|slot| decode(ns_hash, slot))
        .max_by_key(|(seq, _)| *seq)
}

/// The newest whole reading of namespace `ns` in the file at `path`; `None`
/// when the file is absent or holds nothing of `ns`.
pub fn read_encoders(path: &Path, ns: &str) -> Result<Option<EncoderReading>, String> {
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("encoder file {}: {e}", path.display())),
    };
    Ok(read_slots(&file, namespace_hash(ns)).map(|(_, r)| r))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(k: f64) -> EncoderReading {
        EncoderReading {
            stamp_ns: 1_000 + k as u64,
            q_rad: std::array::from_fn(|j| k + j as f64 * 0.1),
            qd_rad_s: std::array::from_fn(|j| -(j as f64) * 0.01 * k),
        }
    }

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("cavs-enc-{}-{name}", std::process::id()));
        let _ = std::fs::remove_file(&dir);
        dir
    }

    #[test]
    fn a_restarted_reader_gets_the_newest_reading() {
        let path = temp("newest");
        let mut w = EncoderWriter::open(&path, "ns-a").expect("open");
        for k in 1..=5 {
            w.write(&reading(k as f64)).expect("write");
        }
        drop(w);
        assert_eq!(
            read_encoders(&path, "ns-a").expect("read"),
            Some(reading(5.0))
        );
        // A second life continues the sequence, so its first write wins.
        let mut w = EncoderWriter::open(&path, "ns-a").expect("reopen");
        w.write(&reading(9.0)).expect("write");
        assert_eq!(
            read_encoders(&path, "ns-a").expect("read"),
            Some(reading(9.0))
        );
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn another_namespace_or_no_file_reads_nothing() {
        let path = temp("ns");
        assert_eq!(read_encoders(&path, "ns-a").expect("absent"), None);
        let mut w = EncoderWriter::open(&path, "ns-a").expect("open");
        w.write(&reading(1.0)).expect("write");
        assert_eq!(read_encoders(&path, "ns-b").expect("read"), None);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn a_torn_slot_falls_back_to_the_other() {
        let path = temp("torn");
        let mut w = EncoderWriter::open(&path, "ns").expect("open");
        w.write(&reading(1.0)).expect("write");
        w.write(&reading(2.0)).expect("write");
        // Seq 2 sits in slot 0: tear its q[0] as a killed write would.
        let file = File::options().write(true).open(&path).expect("open");
        file.write_all_at(&[0xff; 4], 32).expect("tear");
        assert_eq!(
            read_encoders(&path, "ns").expect("read"),
            Some(reading(1.0))
        );
        // Both torn: nothing.
        file.write_all_at(&[0xff; 4], (SLOT_BYTES + 32) as u64)
            .expect("tear");
        assert_eq!(read_encoders(&path, "ns").expect("read"), None);
        let _ = std::fs::remove_file(&path);
    }
}

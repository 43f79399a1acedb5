//! Throughput of the recorder's write path (issue 10, item 8): what
//! `recorder::Recording` (the sequence check plus `common::record::
//! RecordWriter`: bincode into a reused buffer, a 64 KiB `BufWriter`, a
//! flush every 250 ms) sustains for a stream of one message type, as
//! `main.rs` does it per message (receive stamp, boxed payload, `record`)
//! and per wake-up (`flush_if_due`). Three sizes: JointState (1 kHz in a
//! run), Features with all 32 items (30 Hz) and PoseEstimate with its
//! 12 x 12 covariance (30 Hz). Per type: the time per message over batches
//! of 100 (median, p99), and messages/s and MB/s over the whole record
//! including the final flush and fsync. The record goes to a temp file
//! in /tmp that is removed afterwards.
//! Run: `cargo bench -p recorder --bench record`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use common::msg::{Feature, Features, Header, JointState, MAX_FEATURES, Pose, PoseEstimate};
use common::record::{Payload, RecordHeader};
use common::timing::{Summary, now_ns};
use recorder::{Recording, recorded_topics};

/// Messages per batch (one timed sample).
const BATCH: usize = 100;
/// Messages written per type: at most 140 MB on disk.
const MESSAGES: usize = 100_000;

fn header(seq: u64) -> Header {
    Header {
        stamp_ns: 1_000_000 * seq,
        seq,
        ..Header::default()
    }
}

fn joints(seq: u64, k: usize) -> [f64; 6] {
    std::array::from_fn(|j| 1e-3 * seq as f64 + (k * 6 + j) as f64)
}

fn joint_state(seq: u64) -> Payload {
    Payload::JointState(Box::new(JointState {
        header: header(seq),
        q_rad: joints(seq, 0),
        qd_rad_s: joints(seq, 1),
        q_ref_rad: joints(seq, 2),
        qd_ref_rad_s: joints(seq, 3),
        qdd_ref_rad_s2: joints(seq, 4),
        torque_nm: joints(seq, 5),
        commands_accepted: seq / 30,
        ..JointState::default()
    }))
}

fn features(seq: u64) -> Payload {
    let mut f = Features {
        header: header(seq),
        frame_seq: seq,
        q_at_exposure_rad: joints(seq, 0),
        qd_at_exposure_rad_s: joints(seq, 1),
        count: MAX_FEATURES as u32,
        ..Features::default()
    };
    for (i, item) in f.items.iter_mut().enumerate() {
        *item = Feature {
            model_index: i as u32,
            valid: 1,
            u_px: 500.0 + i as f64 + 1e-3 * seq as f64,
            v_px: 380.0 - i as f64,
        };
    }
    Payload::Features(Box::new(f))
}

fn pose_estimate(seq: u64) -> Payload {
    let pose = Pose {
        xyz_m: [0.01, -0.02, 0.3 + 1e-6 * seq as f64],
        zyx_rad: [0.1, 0.2, 3.0],
    };
    Payload::PoseEstimate(Box::new(PoseEstimate {
        header: header(seq),
        c_t_o: pose,
        object_twist_base: [1e-4; 6],
        covariance: std::array::from_fn(|i| if i % 13 == 0 { 1e-4 } else { 1e-7 * i as f64 }),
        b_t_o: pose,
        features_used: 10,
        valid: 1,
    }))
}

/// Removes the record even when the bench panics.
struct TempRecord(PathBuf);

impl Drop for TempRecord {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn bench(name: &str, slug: &str, make: fn(u64) -> Payload) {
    let file = TempRecord(std::env::temp_dir().join(format!(
        "cavs-bench-record-{}-{slug}.cavsrec",
        std::process::id()
    )));
    let header = RecordHeader::now("bench", "recorder bench", recorded_topics(&[]));
    let t_start = Instant::now();
    let mut rec = Recording::create(&file.0, &header, now_ns()).unwrap_or_else(|e| panic!("{e}"));
    let mut samples = Vec::with_capacity(MESSAGES / BATCH);
    let mut seq = 0;
    for _ in 0..MESSAGES / BATCH {
        let t0 = Instant::now();
        for _ in 0..BATCH {
            seq += 1;
            let event = rec.record(now_ns(), make(black_box(seq)));
            black_box(event.unwrap_or_else(|e| panic!("{e}")));
        }
        rec.flush_if_due(now_ns()).unwrap_or_else(|e| panic!("{e}"));
        samples.push(t0.elapsed().as_nanos() as u64 / BATCH as u64);
    }
    let frames = rec.frames();
    let t_finish = Instant::now();
    let seq_stats = rec.finish().unwrap_or_else(|e| panic!("{e}"));
    let finish_s = t_finish.elapsed().as_secs_f64();
    let total_s = t_start.elapsed().as_secs_f64();
    black_box(seq_stats);
    let bytes = std::fs::metadata(&file.0)
        .unwrap_or_else(|e| panic!("{e}"))
        .len();
    let line = Summary::of(&mut samples).bench_line(
        &format!("record {name}, per message (batches of {BATCH})"),
        1.0,
        "ns",
        0,
    );
    println!(
        "{line}; {frames} messages, {:.0} B each on disk: {:.0} messages/s, {:.1} MB/s \
         (incl. create, final flush and fsync {:.1} ms)",
        bytes as f64 / frames as f64,
        frames as f64 / total_s,
        bytes as f64 / total_s / 1e6,
        finish_s * 1e3
    );
}

fn main() {
    bench("JointState", "joint-state", joint_state);
    bench("Features (32 items)", "features", features);
    bench("PoseEstimate", "pose", pose_estimate);
}

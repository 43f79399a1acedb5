//! Where the latency goes: per-stage figures from the header stamps of the
//! recorded messages. Every hop has a send stamp (`stamp_ns`), and each
//! producer notes when it received its input (`input_ns`), so a hop splits
//! into transport (previous `stamp_ns` -> `input_ns`) and work (`input_ns` ->
//! `stamp_ns`). Messages of one camera frame share `origin_ns` (its exposure).
//!
//! ```text
//! exposure -render-> image sent -image transport-> tracker -tracker-> features sent
//!   -features transport-> controller -law + collision wait-> command sent
//!   -command transport-> joint server takes it
//! ```
//!
//! `pipeline` = image sent -> command sent: cavs's own work, without the
//! simulated camera's rendering. The observer runs beside the controller
//! (the controller uses its newest estimate), so it is its own stage.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::reader::Record;
use super::summary::LatencyStats;

/// Per-stage latency of a run, ms (`None`: the record had no such samples).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StageLatency {
    /// Exposure -> image published (the simulation's rendering).
    pub render_ms: Option<LatencyStats>,
    /// Image published -> tracker received it.
    pub image_transport_ms: Option<LatencyStats>,
    /// Tracker received the image -> features published.
    pub tracker_ms: Option<LatencyStats>,
    /// Observer received the features -> pose estimate published.
    pub observer_ms: Option<LatencyStats>,
    /// Features published -> controller received them.
    pub features_transport_ms: Option<LatencyStats>,
    /// The control law's own time per step (`ControlStatus::solve_ns`).
    pub controller_law_ms: Option<LatencyStats>,
    /// Time the controller waited for collision answers (`ControlStatus::dcc_ns`;
    /// the box asked before solving is usually answered by then), steps that asked.
    pub collision_wait_ms: Option<LatencyStats>,
    /// Controller received the features -> command published.
    pub controller_total_ms: Option<LatencyStats>,
    /// Command published -> the joint server took it from the bus.
    pub command_transport_ms: Option<LatencyStats>,
    /// Image published -> command published: cavs's own work per frame.
    pub pipeline_ms: Option<LatencyStats>,
}

fn stats(mut samples_ns: Vec<u64>) -> Option<LatencyStats> {
    LatencyStats::from_ns(&mut samples_ns, 1e6)
}

/// `later - earlier` when both stamps are set and ordered.
fn span(earlier_ns: u64, later_ns: u64) -> Option<u64> {
    (earlier_ns > 0 && later_ns >= earlier_ns).then(|| later_ns - earlier_ns)
}

/// The samples behind [`StageLatency`], ns, in the same order as its fields.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StageSamples {
    pub render: Vec<u64>,
    pub image_transport: Vec<u64>,
    pub tracker: Vec<u64>,
    pub observer: Vec<u64>,
    pub features_transport: Vec<u64>,
    pub controller_law: Vec<u64>,
    pub collision_wait: Vec<u64>,
    pub controller_total: Vec<u64>,
    pub command_transport: Vec<u64>,
    pub pipeline: Vec<u64>,
}

impl StageSamples {
    /// (name, samples) per stage, in pipeline order (for plots).
    pub fn named(&self) -> [(&'static str, &[u64]); 10] {
        [
            ("render", &self.render),
            ("image transport", &self.image_transport),
            ("tracker", &self.tracker),
            ("observer", &self.observer),
            ("features transport", &self.features_transport),
            ("controller law", &self.controller_law),
            ("collision wait", &self.collision_wait),
            ("controller total", &self.controller_total),
            ("command transport", &self.command_transport),
            ("pipeline (image -> command)", &self.pipeline),
        ]
    }
}

/// The stage split of `record`.
pub fn stage_latency(record: &Record) -> StageLatency {
    let s = stage_samples(record);
    StageLatency {
        render_ms: stats(s.render),
        image_transport_ms: stats(s.image_transport),
        tracker_ms: stats(s.tracker),
        observer_ms: stats(s.observer),
        features_transport_ms: stats(s.features_transport),
        controller_law_ms: stats(s.controller_law),
        collision_wait_ms: stats(s.collision_wait),
        controller_total_ms: stats(s.controller_total),
        command_transport_ms: stats(s.command_transport),
        pipeline_ms: stats(s.pipeline),
    }
}

/// Every stage's samples in `record`, ns.
pub fn stage_samples(record: &Record) -> StageSamples {
    // Image and features send stamps per exposure.
    let image_sent: HashMap<u64, u64> = record
        .images()
        .filter(|(_, m)| m.header.origin_ns > 0)
        .map(|(_, m)| (m.header.origin_ns, m.header.stamp_ns))
        .collect();
    let features_sent: HashMap<u64, u64> = record
        .features()
        .filter(|(_, f)| f.header.origin_ns > 0)
        .map(|(_, f)| (f.header.origin_ns, f.header.stamp_ns))
        .collect();
    let commands: Vec<_> = record
        .joint_commands()
        .map(|(_, c)| c.header)
        .filter(|h| h.origin_ns > 0)
        .collect();
    StageSamples {
        render: record
            .images()
            .filter_map(|(_, m)| span(m.header.origin_ns, m.header.stamp_ns))
            .collect(),
        image_transport: record
            .features()
            .filter_map(|(_, f)| span(*image_sent.get(&f.header.origin_ns)?, f.header.input_ns))
            .collect(),
        tracker: record
            .features()
            .filter_map(|(_, f)| span(f.header.input_ns, f.header.stamp_ns))
            .collect(),
        observer: record
            .poses()
            .filter_map(|(_, p)| span(p.header.input_ns, p.header.stamp_ns))
            .collect(),
        features_transport: commands
            .iter()
            .filter_map(|h| span(*features_sent.get(&h.origin_ns)?, h.input_ns))
            .collect(),
        controller_law: record
            .control_status()
            .map(|(_, c)| c.solve_ns)
            .filter(|&ns| ns > 0)
            .collect(),
        collision_wait: record
            .control_status()
            .map(|(_, c)| c.dcc_ns)
            .filter(|&ns| ns > 0)
            .collect(),
        controller_total: commands
            .iter()
            .filter_map(|h| span(h.input_ns, h.stamp_ns))
            .collect(),
        command_transport: command_transport(record),
        pipeline: commands
            .iter()
            .filter_map(|h| span(*image_sent.get(&h.origin_ns)?, h.stamp_ns))
            .collect(),
    }
}

/// Per command: its send stamp to the first joint state that reports it as
/// the last command taken (`last_command_seq`), whose `input_ns` is when the
/// joint server took it. Commands the server rejected never show up there.
fn command_transport(record: &Record) -> Vec<u64> {
    let sent: HashMap<u64, u64> = record
        .joint_commands()
        .map(|(_, c)| (c.header.seq, c.header.stamp_ns))
        .collect();
    let mut seen_seq = 0;
    let mut out = Vec::new();
    for (_, s) in record.joint_states() {
        if s.last_command_seq == seen_seq || s.last_command_seq == 0 {
            continue;
        }
        seen_seq = s.last_command_seq;
        if let Some(d) = sent
            .get(&seen_seq)
            .and_then(|&stamp| span(stamp, s.header.input_ns))
        {
            out.push(d);
        }
    }
    out
}

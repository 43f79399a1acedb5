//! What the simulated camera injected (`sim/faults`, scenario
//! `[truth.faults]`), counted for the run summary: the verdicts of a faulty
//! run can then be read against the faults it had to survive.

use serde::{Deserialize, Serialize};

use super::reader::Record;

/// Counts of the camera's injected faults (`summary.json` field
/// `faults_injected`); all zero and `max_delay_ms` `None` when nothing was
/// injected (or the record predates `sim/faults`). A dropped frame counts
/// only as dropped: it was never published, so its occlusion and delay
/// reached nobody.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultsInjected {
    /// Frames never published on `camera/image`.
    pub frames_dropped: u64,
    /// Published frames with at least one feature not drawn.
    pub frames_with_hidden_features: u64,
    /// Sum over published frames of the features not drawn (feature-frames).
    pub hidden_feature_frames: u64,
    /// Published frames with an extra exposure-to-publish delay.
    pub frames_delayed: u64,
    /// Largest extra delay of a published frame, ms (`None`: none delayed).
    pub max_delay_ms: Option<f64>,
}

impl FaultsInjected {
    /// Counts every `sim/faults` message of `record`.
    pub fn of_record(record: &Record) -> FaultsInjected {
        let mut out = FaultsInjected::default();
        for (_, f) in record.injected_faults() {
            if f.dropped != 0 {
                out.frames_dropped += 1;
                continue;
            }
            if f.hidden_features > 0 {
                out.frames_with_hidden_features += 1;
                out.hidden_feature_frames += u64::from(f.hidden_features);
            }
            if f.delay_ns > 0 {
                out.frames_delayed += 1;
                let ms = f.delay_ns as f64 * 1e-6;
                out.max_delay_ms = Some(out.max_delay_ms.map_or(ms, |m| m.max(ms)));
            }
        }
        out
    }

    /// True when no fault was injected.
    pub fn is_none(&self) -> bool {
        *self == FaultsInjected::default()
    }

    /// One line for the terminal summary, e.g. `3 frames dropped, 4 frames
    /// with hidden features (7 feature-frames), 2 frames delayed (max 40.0 ms)`.
    pub fn to_text(&self) -> String {
        if self.is_none() {
            return "none".to_string();
        }
        let mut parts = Vec::new();
        if self.frames_dropped > 0 {
            parts.push(format!("{} frames dropped", self.frames_dropped));
        }
        if self.frames_with_hidden_features > 0 {
            parts.push(format!(
                "{} frames with hidden features ({} feature-frames)",
                self.frames_with_hidden_features, self.hidden_feature_frames
            ));
        }
        if self.frames_delayed > 0 {
            let max = self
                .max_delay_ms
                .map_or_else(String::new, |m| format!(" (max {m:.1} ms)"));
            parts.push(format!("{} frames delayed{max}", self.frames_delayed));
        }
        parts.join(", ")
    }
}

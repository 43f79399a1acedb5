//! Faults the simulated camera injects (sim side, `[truth.faults]`).
//!
//! Every window covers `[start_s, start_s + duration_s)`: a frame exposed at
//! exactly `start_s` is affected, one exposed at exactly the end is not, so
//! back-to-back windows tile time without a gap or a double count. Times are
//! seconds since the start of the run (the launcher's run clock), the same
//! clock as `[truth.object_motion]`. `sim::faults::FaultSchedule` evaluates
//! the table.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;

/// Longest extra exposure-to-publish delay of a spike, ms (exclusive): a
/// frame a second late is a dropped frame, not a delayed one.
pub const MAX_DELAY_MS: f64 = 1000.0;

/// `[truth.faults]`: frame drops, occlusions and latency spikes of the
/// simulated camera. Every key is optional; absent table or keys: no faults.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    /// Probability that any one frame is dropped (never published), in
    /// [0, 1); independent per frame, for the whole run. 0 = no random drops.
    #[serde(default)]
    pub frame_drop_probability: f64,
    /// Windows in which EVERY frame is dropped (a camera or link outage).
    #[serde(default)]
    pub frame_drop_windows: Vec<FaultWindow>,
    /// Windows in which some features are not drawn (something in front of
    /// them); frames are still published.
    #[serde(default)]
    pub occlusions: Vec<Occlusion>,
    /// Windows in which frames are published `delay_ms` later than normal
    /// after their exposure (a loaded host or link). Where spikes overlap,
    /// the largest delay applies (delays do not add up).
    #[serde(default)]
    pub delay_spikes: Vec<DelaySpike>,
    /// Seed of the random frame drops: the decision for frame k is a fixed
    /// function of (seed, k), so a run and a restarted camera reproduce it.
    #[serde(default)]
    pub seed: u64,
}

/// A time window `[start_s, start_s + duration_s)`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultWindow {
    /// Start, s since the run start, >= 0.
    pub start_s: f64,
    /// Length, s, > 0.
    pub duration_s: f64,
}

/// Features hidden during `[start_s, start_s + duration_s)`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Occlusion {
    /// Start, s since the run start, >= 0.
    pub start_s: f64,
    /// Length, s, > 0.
    pub duration_s: f64,
    /// Indices into `truth.object_points_m` of the hidden features (at least
    /// one; repeats are harmless).
    pub features: Vec<usize>,
}

/// Extra publish delay during `[start_s, start_s + duration_s)`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DelaySpike {
    /// Start, s since the run start, >= 0 (frames EXPOSED in the window are
    /// delayed).
    pub start_s: f64,
    /// Length, s, > 0.
    pub duration_s: f64,
    /// Extra exposure-to-publish delay, ms, in (0, 1000).
    pub delay_ms: f64,
}

impl FaultConfig {
    /// Every window's key (below `key`, the table's dotted path) and end,
    /// s since the run start: for checking them against the run's length.
    pub fn window_ends_s(&self, key: &str) -> Vec<(String, f64)> {
        let drops = self.frame_drop_windows.iter().enumerate().map(|(i, w)| {
            (
                format!("{key}.frame_drop_windows[{i}]"),
                w.start_s + w.duration_s,
            )
        });
        let occlusions = self
            .occlusions
            .iter()
            .enumerate()
            .map(|(i, o)| (format!("{key}.occlusions[{i}]"), o.start_s + o.duration_s));
        let spikes = self
            .delay_spikes
            .iter()
            .enumerate()
            .map(|(i, d)| (format!("{key}.delay_spikes[{i}]"), d.start_s + d.duration_s));
        drops.chain(occlusions).chain(spikes).collect()
    }

    /// Range checks; `key` is the table's dotted path, `feature_count` the
    /// number of `truth.object_points_m` the occlusions index.
    pub fn validate(
        &self,
        file: &Path,
        key: &str,
        feature_count: usize,
    ) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        let p = self.frame_drop_probability;
        if !(p.is_finite() && (0.0..1.0).contains(&p)) {
            c.fail(
                &format!("{key}.frame_drop_probability"),
                format!("{p} is out of range, expected a number in [0, 1)"),
            )?;
        }
        for (i, w) in self.frame_drop_windows.iter().enumerate() {
            c.interval(
                &format!("{key}.frame_drop_windows[{i}]"),
                w.start_s,
                w.duration_s,
            )?;
        }
        for (i, o) in self.occlusions.iter().enumerate() {
            let k = format!("{key}.occlusions[{i}]");
            c.interval(&k, o.start_s, o.duration_s)?;
            if o.features.is_empty() {
                c.fail(
                    &format!("{k}.features"),
                    "empty, expected at least one feature index".into(),
                )?;
            }
            for (j, f) in o.features.iter().enumerate() {
                if *f >= feature_count {
                    c.fail(
                        &format!("{k}.features[{j}]"),
                        format!(
                            "feature {f} does not exist, expected an index below {feature_count} \
                             (the number of truth.object_points_m)"
                        ),
                    )?;
                }
            }
        }
        for (i, d) in self.delay_spikes.iter().enumerate() {
            let k = format!("{key}.delay_spikes[{i}]");
            c.interval(&k, d.start_s, d.duration_s)?;
            if !(d.delay_ms.is_finite() && d.delay_ms > 0.0 && d.delay_ms < MAX_DELAY_MS) {
                c.fail(
                    &format!("{k}.delay_ms"),
                    format!(
                        "{} is out of range, expected a number in (0, {MAX_DELAY_MS})",
                        d.delay_ms
                    ),
                )?;
            }
        }
        Ok(())
    }
}

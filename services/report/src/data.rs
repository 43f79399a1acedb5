//! Loading a run directory and turning the record into plot series.

use std::path::{Path, PathBuf};

use common::config::Scenario;
use common::record::motion_truth::ObjectMotionTruth;
use common::record::{RECORD_FILE, Record, SUMMARY_FILE, summarize_run_dir};
use common::reference::{REFERENCE_FEATURES_FILE, ReferenceFeatures};

use crate::planned::{PlannedMotion, load_planned};

/// Everything the plots read from a run directory.
pub struct RunData {
    pub dir: PathBuf,
    pub record: Record,
    /// `scenario.toml`; without it the limits are not drawn.
    pub scenario: Option<Scenario>,
    /// `reference_features.toml`, if present.
    pub reference: Option<ReferenceFeatures>,
    /// `summary.json` (or the summary recomputed from the record).
    pub summary: Option<serde_json::Value>,
    /// Problems that did not stop the report (shown on the HTML page).
    pub notes: Vec<String>,
    /// First frame's receive stamp: time zero of every plot.
    pub t0_ns: u64,
    /// The `planning/path` plans followed, in order (empty without any).
    pub planned: Vec<PlannedMotion>,
    /// The true object twist from `sim/truth` and when the object moved.
    pub object_motion: ObjectMotionTruth,
}

impl RunData {
    /// Loads `dir`. Only a missing directory or an unreadable record is an
    /// error (one line naming the file); the rest degrades to notes.
    pub fn load(dir: &Path) -> Result<RunData, String> {
        if !dir.is_dir() {
            return Err(format!("{}: not a run directory", dir.display()));
        }
        let record_path = dir.join(RECORD_FILE);
        if !record_path.is_file() {
            return Err(format!("{}: no such file", record_path.display()));
        }
        let record = Record::open(&record_path).map_err(|e| e.to_string())?;
        let mut notes = Vec::new();
        if record.truncated_tail {
            notes.push(format!("{}: final frame cut short", record_path.display()));
        }
        let scenario_path = dir.join("scenario.toml");
        let scenario = match Scenario::load(&scenario_path) {
            Ok(s) => Some(s),
            Err(e) => {
                notes.push(format!("no limits drawn: {e}"));
                None
            }
        };
        let reference_path = dir.join(REFERENCE_FEATURES_FILE);
        let reference = match (&scenario, reference_path.is_file()) {
            (Some(s), true) => {
                match ReferenceFeatures::load(&reference_path, s.model.object_points_m.len()) {
                    Ok(r) => Some(r),
                    Err(e) => {
                        notes.push(e.to_string());
                        None
                    }
                }
            }
            _ => None,
        };
        let summary = load_summary(dir, &mut notes);
        let t0_ns = record.frames.first().map(|f| f.recv_ns).unwrap_or(0);
        let planned = load_planned(
            &record,
            scenario.as_ref(),
            |ns| t_rel(ns, t0_ns),
            &mut notes,
        );
        let object_motion = ObjectMotionTruth::of_record(&record);
        Ok(RunData {
            dir: dir.to_path_buf(),
            record,
            scenario,
            reference,
            summary,
            notes,
            t0_ns,
            planned,
            object_motion,
        })
    }

    /// Seconds since the first frame.
    pub fn t(&self, ns: u64) -> f64 {
        t_rel(ns, self.t0_ns)
    }

    /// Image size, px: scenario truth camera, else reference, else the
    /// recorded images, else the message constants.
    pub fn image_size(&self) -> (f64, f64) {
        if let Some(s) = &self.scenario {
            return (
                s.truth.camera.width_px as f64,
                s.truth.camera.height_px as f64,
            );
        }
        if let Some(r) = &self.reference {
            return (r.width_px as f64, r.height_px as f64);
        }
        if let Some((_, m)) = self.record.images().next() {
            return (m.width_px as f64, m.height_px as f64);
        }
        (
            common::msg::IMAGE_WIDTH_PX as f64,
            common::msg::IMAGE_HEIGHT_PX as f64,
        )
    }

    /// Time range of the whole record, s.
    pub fn time_range(&self) -> std::ops::Range<f64> {
        let end = self
            .record
            .frames
            .last()
            .map(|f| self.t(f.recv_ns))
            .unwrap_or(1.0);
        0.0..end.max(1e-3)
    }
}

/// Seconds from `t0_ns` to `ns` (negative before it).
fn t_rel(ns: u64, t0_ns: u64) -> f64 {
    (ns as i128 - t0_ns as i128) as f64 * 1e-9
}

fn load_summary(dir: &Path, notes: &mut Vec<String>) -> Option<serde_json::Value> {
    let path = dir.join(SUMMARY_FILE);
    if path.is_file() {
        match std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        {
            Ok(v) => return Some(v),
            Err(e) => notes.push(format!("{}: {e}; recomputed", path.display())),
        }
    }
    match summarize_run_dir(dir).and_then(|s| serde_json::to_value(s).map_err(|e| e.to_string())) {
        Ok(v) => Some(v),
        Err(e) => {
            notes.push(format!("no summary: {e}"));
            None
        }
    }
}

/// `(t, value)` of joint `j` of every sample `f(message)`.
pub fn per_joint<'a, T: 'a>(
    run: &RunData,
    items: impl Iterator<Item = (u64, &'a T)>,
    f: impl Fn(&T) -> [f64; 6],
) -> [Vec<(f64, f64)>; 6] {
    let mut out: [Vec<(f64, f64)>; 6] = Default::default();
    for (ns, m) in items {
        let t = run.t(ns);
        for (j, v) in f(m).into_iter().enumerate() {
            out[j].push((t, v));
        }
    }
    out
}

/// Sorted samples as an empirical CDF `(value, fraction <= value)`.
pub fn cdf(mut samples: Vec<f64>) -> Vec<(f64, f64)> {
    samples.retain(|v| v.is_finite());
    samples.sort_by(f64::total_cmp);
    let n = samples.len() as f64;
    samples
        .into_iter()
        .enumerate()
        .map(|(i, v)| (v, (i + 1) as f64 / n))
        .collect()
}

//! The run summary as files and text: loading a run directory, writing
//! `summary.json`, and the table printed on the terminal at the end of a run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::gaps::seq_table;
use super::summary::{LatencyStats, RunSummary, summarize};
use super::{RECORD_FILE, Record};
use crate::config::Scenario;
use crate::reference::{REFERENCE_FEATURES_FILE, ReferenceFeatures};

/// File name of the summary inside a run directory.
pub const SUMMARY_FILE: &str = "summary.json";

/// Summarises `run_dir/record.cavsrec` against `run_dir/scenario.toml` and,
/// if present, `run_dir/reference_features.toml`. Errors are one line naming
/// the file.
pub fn summarize_run_dir(run_dir: &Path) -> Result<RunSummary, String> {
    let scenario = Scenario::load(&run_dir.join("scenario.toml")).map_err(|e| e.to_string())?;
    let record = Record::open(&run_dir.join(RECORD_FILE)).map_err(|e| e.to_string())?;
    let reference_path = run_dir.join(REFERENCE_FEATURES_FILE);
    let reference = if reference_path.is_file() {
        let points = scenario.model.object_points_m.len();
        Some(ReferenceFeatures::load(&reference_path, points).map_err(|e| e.to_string())?)
    } else {
        None
    };
    Ok(summarize(&record, &scenario, reference.as_ref()))
}

/// Writes `run_dir/summary.json` (pretty-printed); returns its path.
pub fn write_summary_json(run_dir: &Path, summary: &RunSummary) -> Result<PathBuf, String> {
    let path = run_dir.join(SUMMARY_FILE);
    let text = serde_json::to_string_pretty(summary)
        .map_err(|e| format!("{}: cannot encode the summary: {e}", path.display()))?;
    std::fs::write(&path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

fn or_none<T>(value: Option<T>, show: impl FnOnce(T) -> String) -> String {
    value.map_or_else(|| "-".to_string(), show)
}

fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

fn stats(s: Option<LatencyStats>, unit: &str) -> String {
    or_none(s, |s| {
        format!(
            "p50 {:.3} {unit}, p99 {:.3} {unit}, max {:.3} {unit} (n {})",
            s.p50, s.p99, s.max, s.count
        )
    })
}

fn ratio(value: Option<f64>, joint: Option<u32>) -> String {
    match (value, joint) {
        (Some(r), Some(j)) => {
            let verdict = if r <= 1.0 { "ok" } else { "VIOLATED" };
            format!("{r:.3} at q{j} ({verdict})")
        }
        _ => "-".to_string(),
    }
}

fn rejected(by_key: &std::collections::BTreeMap<String, u64>) -> String {
    if by_key.is_empty() {
        return "0".to_string();
    }
    by_key
        .iter()
        .map(|(k, n)| format!("{n} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl RunSummary {
    /// A multi-line table for the terminal.
    pub fn to_text(&self) -> String {
        let mut rows: Vec<(&str, String)> = vec![
            ("namespace", self.namespace.clone()),
            ("scenario", self.scenario.clone()),
            ("duration", format!("{:.2} s", self.duration_s)),
            (
                "converged",
                format!("{} ({})", yes_no(self.converged), self.converged_reason),
            ),
            ("controller", or_none(self.controller.clone(), |c| c)),
            (
                "time to converge",
                or_none(self.time_to_converge_s, |t| format!("{t:.2} s")),
            ),
            (
                "final rms error",
                or_none(self.final_rms_px, |r| format!("{r:.3} px")),
            ),
            (
                "min true clearance",
                or_none(self.min_true_clearance_m, |d| format!("{d:.4} m")),
            ),
            ("collision", yes_no(self.collision).to_string()),
            (
                "joint limit ratio",
                ratio(self.max_joint_limit_ratio, self.max_joint_limit_joint),
            ),
            (
                "velocity limit ratio",
                ratio(self.max_velocity_limit_ratio, self.max_velocity_limit_joint),
            ),
            (
                "limits respected",
                yes_no(self.limits_respected).to_string(),
            ),
            ("fov exits (truth)", self.fov_exits.to_string()),
            (
                "path length",
                format!(
                    "{} (joints), {} (true camera)",
                    or_none(self.joint_path_length_rad, |l| format!("{l:.3} rad")),
                    or_none(self.camera_path_length_m, |l| format!("{l:.3} m"))
                ),
            ),
            (
                "plans followed",
                match self.planned_motion_s {
                    Some(t) => format!("{} ({t:.1} s of planned motion)", self.plans_followed),
                    None => self.plans_followed.to_string(),
                },
            ),
            (
                "features lost (tracker)",
                self.features_lost_by_tracker.to_string(),
            ),
            (
                "object moved (truth)",
                match (self.object_moved, self.converged_after_object_still_s) {
                    (false, _) => "no".to_string(),
                    (true, Some(t)) => format!("yes, converged {t:.2} s after it stopped"),
                    (true, None) => "yes, not converged after it stopped".to_string(),
                },
            ),
            ("solve time", stats(self.solve_time_ms, "ms")),
            (
                "exposure -> command",
                stats(self.end_to_end_latency_ms, "ms"),
            ),
            (
                "joint loop lateness",
                stats(self.joint_loop_lateness_us, "us"),
            ),
            ("joint loop overruns", self.joint_loop_overruns.to_string()),
            (
                "time-optimal bound",
                or_none(self.time_optimal_bound_s, |t| format!("{t:.2} s")),
            ),
            (
                "convergence ratio",
                or_none(self.convergence_ratio, |r| {
                    format!("{r:.2} (time / (bound + hold))")
                }),
            ),
            ("commands rejected", rejected(&self.commands_rejected)),
            (
                "process restarts",
                match self
                    .process_restarts
                    .iter()
                    .filter(|(_, n)| **n > 0)
                    .count()
                {
                    0 => "none".to_string(),
                    _ => self
                        .process_restarts
                        .iter()
                        .filter(|(_, n)| **n > 0)
                        .map(|(p, n)| format!("{p} {n}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                },
            ),
            (
                "pipeline (image -> cmd)",
                stats(self.pipeline_latency_ms, "ms"),
            ),
        ];
        let st = &self.latency_stages;
        for (name, s) in [
            ("  render", st.render_ms),
            ("  image transport", st.image_transport_ms),
            ("  tracker", st.tracker_ms),
            ("  observer", st.observer_ms),
            ("  features transport", st.features_transport_ms),
            ("  controller law", st.controller_law_ms),
            ("  collision wait", st.collision_wait_ms),
            ("  controller total", st.controller_total_ms),
            ("  command transport", st.command_transport_ms),
        ] {
            rows.push((name, stats(s, "ms")));
        }
        // Only runs with `[truth.faults]` show the row.
        if !self.faults_injected.is_none() {
            rows.push(("faults injected", self.faults_injected.to_text()));
        }
        if self.truncated_tail {
            rows.push(("record", "final frame truncated".to_string()));
        }
        let mut out = String::from("run summary\n");
        for (name, value) in rows {
            let _ = writeln!(out, "  {name:<24} {value}");
        }
        out.push_str(&seq_table(&self.sequence_gaps, &self.sequence_gap_totals));
        out
    }
}

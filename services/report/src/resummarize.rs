//! `report --summary RUN_DIR`: recomputes `summary.json` from the record
//! (e.g. after the summary gained fields), keeping what only the launcher
//! knew when it wrote the file.

use std::path::{Path, PathBuf};

use common::record::{SUMMARY_FILE, summarize_run_dir, write_summary_json};

/// Summarises `run_dir` again and writes `run_dir/summary.json`; the
/// launcher's `process_restarts` are carried over from the existing file
/// (the record does not hold them). Returns the path written; errors are one
/// line naming the file.
pub fn rewrite_summary(run_dir: &Path) -> Result<PathBuf, String> {
    let mut summary = summarize_run_dir(run_dir)?;
    let path = run_dir.join(SUMMARY_FILE);
    if path.is_file() {
        let err = |e: &dyn std::fmt::Display| {
            format!(
                "{}: {e}; cannot carry its process_restarts over",
                path.display()
            )
        };
        let text = std::fs::read_to_string(&path).map_err(|e| err(&e))?;
        let old: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(&e))?;
        if let Some(restarts) = old.get("process_restarts") {
            summary.process_restarts =
                serde_json::from_value(restarts.clone()).map_err(|e| err(&e))?;
        }
    }
    write_summary_json(run_dir, &summary)
}

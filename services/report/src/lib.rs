//! `report`: plots and an HTML page for a cavs run directory.
//!
//! [`RunData::load`] reads the record, scenario, reference features and
//! summary; each plot is a function drawing on any plotters backend, rendered
//! by [`render!`] as PNG and SVG; [`write_report`] writes them all and
//! `index.html`. [`PLOTS`] are drawn for every run; the object velocity
//! ([`object_velocity::OBJECT_VELOCITY_PLOT`]) only when the true object
//! moved. [`resummarize::rewrite_summary`] recomputes `summary.json`.

pub mod campaign;
pub mod campaign_compare;
pub mod data;
pub mod draw;
pub mod html;
pub mod image_paths;
pub mod joint_bounds;
pub mod latency;
pub mod object_velocity;
pub mod planned;
pub mod pose;
pub mod resummarize;
pub mod series;
pub mod spatial;

use std::path::{Path, PathBuf};

pub use data::RunData;

/// The figures: `(file stem, title, width, height)`.
pub const PLOTS: [(&str, &str, u32, u32); 7] = [
    (
        "image_trajectories",
        "Feature image trajectories",
        1100,
        860,
    ),
    ("camera_path", "True camera path", 1650, 620),
    ("joints", "Joint positions", 1400, 1000),
    ("velocities", "Joint velocities", 1400, 1000),
    (
        "error_clearance",
        "Pixel error and true clearance",
        1200,
        800,
    ),
    ("pose_estimate", "Pose estimate vs truth", 1800, 800),
    ("latency", "Latency", 1200, 1200),
];

/// The figures of `run`: [`PLOTS`], and the object velocity after the pose
/// estimate when the true object moved.
pub fn plots_for(run: &RunData) -> Vec<(&'static str, &'static str, u32, u32)> {
    let mut plots = PLOTS.to_vec();
    if object_velocity::applies(run) {
        let at = plots
            .iter()
            .position(|p| p.0 == "pose_estimate")
            .map_or(plots.len(), |i| i + 1);
        plots.insert(at, object_velocity::OBJECT_VELOCITY_PLOT);
    }
    plots
}

/// Name of the HTML page.
pub const INDEX_FILE: &str = "index.html";

/// Writes every figure (PNG and SVG) and `index.html` into `run.dir`;
/// returns the files written. A figure that fails is noted on the page and
/// skipped; only an unwritable page is an error.
pub fn write_report(run: &mut RunData) -> Result<Vec<PathBuf>, String> {
    draw::register_font();
    let dir = run.dir.clone();
    let mut files = Vec::new();
    let mut shown = Vec::new();
    for (stem, title, w, h) in plots_for(run) {
        let r = {
            let run: &RunData = run;
            match stem {
                "image_trajectories" => {
                    render!(dir, stem, (w, h), spatial::image_trajectories, run)
                }
                "camera_path" => render!(dir, stem, (w, h), spatial::camera_path, run),
                "joints" => render!(dir, stem, (w, h), series::joints, run),
                "velocities" => render!(dir, stem, (w, h), series::velocities, run),
                "error_clearance" => render!(dir, stem, (w, h), series::error_clearance, run),
                "pose_estimate" => render!(dir, stem, (w, h), pose::pose_estimate, run),
                "object_velocity" => {
                    render!(dir, stem, (w, h), object_velocity::object_velocity, run)
                }
                _ => render!(dir, stem, (w, h), latency::latency, run),
            }
        };
        match r {
            Ok(f) => {
                files.extend(f);
                shown.push((title, format!("{stem}.png"), format!("{stem}.svg")));
            }
            Err(e) => run.notes.push(e),
        }
    }
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    let page = html::index_html(&name, run.summary.as_ref(), &shown, &run.notes);
    let index = dir.join(INDEX_FILE);
    std::fs::write(&index, page).map_err(|e| format!("{}: {e}", index.display()))?;
    files.push(index);
    Ok(files)
}

/// Loads `run_dir` and writes its report.
pub fn report_run_dir(run_dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut run = RunData::load(run_dir)?;
    write_report(&mut run)
}

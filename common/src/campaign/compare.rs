//! Controller comparisons (`./run.sh campaign --controllers mpc,ibvs,...`):
//! the same perturbed worlds run once per controller (issue 13 point 5).
//! The pure part: the comparison's `campaign.json` ([`Comparison`], whose
//! runs carry their controller), the per-controller aggregates
//! ([`ControllerRow`]) and `comparison.md`. The launcher runs the processes
//! (its `campaign` module documents the directory layout); `report
//! --campaign DIR` draws `comparison.png`.
//!
//! A [`Comparison`]'s JSON is a superset of a [`Campaign`]'s: it parses as
//! one (the comparison fields aside), so tools reading `campaign.json` keep
//! working.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::{CampaignRun, CampaignTotals, Outcome, TimeStats, opt, percentiles};

/// `comparison.md` inside a comparison campaign's directory.
pub const COMPARISON_TABLE_FILE: &str = "comparison.md";
/// File stem of `comparison.png` / `.svg`.
pub const COMPARISON_PLOT: &str = "comparison";

/// One controller of a comparison.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Controller {
    /// Its label: the binary's file name, also its sub-directory.
    pub name: String,
    /// What `--replace mpc=BINARY` got: a workspace binary name or a path.
    pub binary: String,
}

/// One run of a comparison: a campaign run plus its controller and the
/// figures only the comparison shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparedRun {
    /// [`Controller::name`].
    pub controller: String,
    #[serde(flatten)]
    pub run: CampaignRun,
    /// The summary's joint-space path, rad.
    pub joint_path_length_rad: Option<f64>,
    /// The summary's true camera path, m.
    pub camera_path_length_m: Option<f64>,
    /// The summary's worst |q - mid| / half range (> 1: a joint limit hit).
    pub max_joint_limit_ratio: Option<f64>,
    /// The summary's worst |qd| / scaled qd_max.
    pub max_velocity_limit_ratio: Option<f64>,
}

/// One controller's figures over its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerRow {
    pub controller: String,
    pub runs: usize,
    pub converged: usize,
    /// converged / runs (`None` without runs).
    pub success_rate: Option<f64>,
    /// Nearest-rank percentiles over the converged runs, s.
    pub time_to_converge_s: Option<TimeStats>,
    /// Median over the converged runs, rad.
    pub joint_path_length_rad: Option<f64>,
    /// Median over the converged runs, m.
    pub camera_path_length_m: Option<f64>,
    /// Smallest over all runs, m.
    pub min_true_clearance_m: Option<f64>,
    pub fov_exits: u64,
    /// Runs that left the position or velocity limits (teach failures aside).
    pub limit_violations: usize,
    /// Worst joint-position ratio over all runs (> 1: a limit hit).
    pub max_joint_limit_ratio: Option<f64>,
    /// Worst of the runs' pipeline latency p99, ms.
    pub pipeline_latency_p99_ms: Option<f64>,
    pub collisions: usize,
    pub commands_rejected: u64,
}

/// `campaign.json` of a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub scenario: String,
    pub perturbation: String,
    pub seed: u64,
    /// Options passed on to every run, the controller's `--replace` aside.
    pub run_options: Vec<String>,
    pub faults: String,
    /// In the order they ran each world.
    pub controllers: Vec<Controller>,
    /// Worlds asked for (`--runs`).
    pub worlds: usize,
    /// Stopped early by Ctrl-C (after the run in progress).
    pub interrupted: bool,
    /// World by world, each world's runs in controller order.
    pub runs: Vec<ComparedRun>,
    /// Over every run of every controller: `passed` is the exit code's.
    pub totals: CampaignTotals,
    /// One row per controller, in [`Comparison::controllers`] order.
    pub comparison: Vec<ControllerRow>,
}

fn max_of(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    values.flatten().filter(|v| !v.is_nan()).reduce(f64::max)
}

/// The row of `controller` over its runs among `runs`.
pub fn controller_row(controller: &str, runs: &[ComparedRun]) -> ControllerRow {
    let mine: Vec<&ComparedRun> = runs.iter().filter(|r| r.controller == controller).collect();
    let converged: Vec<&&ComparedRun> = mine.iter().filter(|r| r.run.converged).collect();
    let median = |f: &dyn Fn(&ComparedRun) -> Option<f64>| {
        percentiles(converged.iter().filter_map(|r| f(r)).collect()).map(|s| s.p50)
    };
    let t = super::totals(&mine.iter().map(|r| r.run.clone()).collect::<Vec<_>>());
    ControllerRow {
        controller: controller.to_string(),
        runs: mine.len(),
        converged: converged.len(),
        success_rate: (!mine.is_empty()).then(|| converged.len() as f64 / mine.len() as f64),
        time_to_converge_s: percentiles(
            converged
                .iter()
                .filter_map(|r| r.run.time_to_converge_s)
                .collect(),
        ),
        joint_path_length_rad: median(&|r| r.joint_path_length_rad),
        camera_path_length_m: median(&|r| r.camera_path_length_m),
        min_true_clearance_m: mine
            .iter()
            .filter_map(|r| r.run.min_true_clearance_m)
            .filter(|d| !d.is_nan())
            .reduce(f64::min),
        fov_exits: t.fov_exits,
        limit_violations: t.limit_violations,
        max_joint_limit_ratio: max_of(mine.iter().map(|r| r.max_joint_limit_ratio)),
        pipeline_latency_p99_ms: max_of(mine.iter().map(|r| r.run.pipeline_latency_p99_ms)),
        collisions: t.collisions,
        commands_rejected: t.commands_rejected,
    }
}

/// One row per controller, in the order given.
pub fn controller_rows(controllers: &[Controller], runs: &[ComparedRun]) -> Vec<ControllerRow> {
    controllers
        .iter()
        .map(|c| controller_row(&c.name, runs))
        .collect()
}

/// The comparison table: one row per controller; "-" where a figure has no
/// value (no converged run, no record).
pub fn table(rows: &[ControllerRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| controller | runs | success | time p50 (s) | time p90 (s) | joint path p50 (rad) | camera path p50 (m) | min clearance (mm) | FOV exits | limit violations | worst q limit ratio | pipeline p99 (ms, worst run) | collisions | rejected |"
    );
    let _ = writeln!(
        out,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let success = r.success_rate.map_or_else(
            || "-".to_string(),
            |s| format!("{}/{} ({:.0} %)", r.converged, r.runs, s * 100.0),
        );
        let _ = writeln!(
            out,
            "| {} | {} | {success} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.controller,
            r.runs,
            opt(r.time_to_converge_s.map(|t| t.p50), 2),
            opt(r.time_to_converge_s.map(|t| t.p90), 2),
            opt(r.joint_path_length_rad, 3),
            opt(r.camera_path_length_m, 3),
            opt(r.min_true_clearance_m.map(|d| d * 1e3), 1),
            r.fov_exits,
            r.limit_violations,
            opt(r.max_joint_limit_ratio, 2),
            opt(r.pipeline_latency_p99_ms, 2),
            r.collisions,
            r.commands_rejected,
        );
    }
    out
}

fn cell(r: Option<&ComparedRun>) -> String {
    let Some(r) = r else {
        return "-".into();
    };
    let mut text = match r.run.outcome {
        Outcome::Converged => format!("converged {} s", opt(r.run.time_to_converge_s, 2)),
        Outcome::Stopped => "stopped".into(),
        Outcome::TeachFailed => "teach failed".into(),
        Outcome::Failed => "FAILED".into(),
    };
    if r.run.collision {
        text.push_str(", COLLISION");
    }
    if !r.run.limits_respected && r.run.outcome != Outcome::TeachFailed {
        text.push_str(", LIMITS");
    }
    text
}

/// The runs side by side: one row per world (its seed and perturbation),
/// one column per controller; then why the runs that did not converge
/// stopped.
pub fn runs_table(c: &Comparison) -> String {
    let mut out = String::new();
    let names: Vec<&str> = c.controllers.iter().map(|k| k.name.as_str()).collect();
    let _ = writeln!(
        out,
        "| # | seed | dxyz (mm) | dzyx (deg) | {} |",
        names.join(" | ")
    );
    let _ = writeln!(out, "|---|---|---|---|{}", "---|".repeat(names.len()));
    let mut worlds: Vec<usize> = c.runs.iter().map(|r| r.run.index).collect();
    worlds.dedup();
    for index in worlds {
        let world: Vec<&ComparedRun> = c.runs.iter().filter(|r| r.run.index == index).collect();
        let Some(first) = world.first() else { continue };
        let p = &first.run.perturbation;
        let cells: Vec<String> = names
            .iter()
            .map(|n| cell(world.iter().find(|r| r.controller == *n).copied()))
            .collect();
        let _ = writeln!(
            out,
            "| {index} | {} | {:.1}, {:.1}, {:.1} | {:.1}, {:.1}, {:.1} | {} |",
            first.run.seed,
            p.dxyz_m[0] * 1e3,
            p.dxyz_m[1] * 1e3,
            p.dxyz_m[2] * 1e3,
            p.dzyx_deg[0],
            p.dzyx_deg[1],
            p.dzyx_deg[2],
            cells.join(" | ")
        );
    }
    let others: Vec<&ComparedRun> = c.runs.iter().filter(|r| !r.run.converged).collect();
    if !others.is_empty() {
        out.push_str("\nRuns that did not converge:\n\n");
        for r in others {
            let _ = writeln!(
                out,
                "- {} run {} ({}): {}",
                r.controller,
                r.run.index,
                r.run.run_dir,
                r.run.reason.replace('|', "/")
            );
        }
    }
    out
}

/// The title line and what every run shared.
pub fn heading(c: &Comparison) -> String {
    let mut out = format!(
        "# Controller comparison: {} x {} worlds, perturbation {}, seed {}{}\n\n",
        c.scenario,
        c.worlds,
        c.perturbation,
        c.seed,
        match c.faults.as_str() {
            "none" => String::new(),
            f => format!(", faults {f}"),
        }
    );
    let binaries: Vec<String> = c
        .controllers
        .iter()
        .map(|k| format!("{} (`--replace mpc={}`)", k.name, k.binary))
        .collect();
    let _ = writeln!(
        out,
        "Controllers: {}. Run i of every controller had the same world: the \
         scenario copy `run-NN-scenario.toml` (perturbed pose and faults).\n",
        binaries.join(", ")
    );
    if !c.run_options.is_empty() {
        let _ = writeln!(out, "Run options: `{}`\n", c.run_options.join(" "));
    }
    if c.interrupted {
        out.push_str("Interrupted (Ctrl-C) after the last run listed.\n\n");
    }
    out
}

/// `comparison.md`: the heading, the table, the runs side by side.
pub fn markdown(c: &Comparison) -> String {
    format!(
        "{}{}\n## Runs\n\n{}",
        heading(c),
        table(&c.comparison),
        runs_table(c)
    )
}

#[cfg(test)]
#[path = "compare_tests.rs"]
mod tests;

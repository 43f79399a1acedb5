//! Campaigns: many runs of one scenario, each with the true object pose
//! perturbed, judged together (`./run.sh campaign`). This module is the pure
//! part: the perturbations, the per-run outcome, the totals and the
//! `campaign.md` table. The launcher runs the processes and writes the files;
//! `report --campaign DIR` draws the plot. [`compare`]: the same worlds once
//! per controller (`--controllers`).

use std::fmt::Write as _;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::config::PoseSpec;

pub mod compare;
pub mod fault_sample;
pub use compare::{COMPARISON_TABLE_FILE, ComparedRun, Comparison, Controller, ControllerRow};
pub use fault_sample::{FAULT_PRESETS, FaultSample, sample_faults};

/// `campaign.json` inside a campaign directory.
pub const CAMPAIGN_FILE: &str = "campaign.json";
/// `campaign.md`: the same as a table.
pub const CAMPAIGN_TABLE_FILE: &str = "campaign.md";

/// The perturbations `--perturb` accepts.
pub const PERTURBATIONS: &[&str] = &["thesis-6.7.4", "none"];

/// Thesis 6.7.4: sigma = [0.025 m, 0.025 m, 0.050 m, 20 deg, 20 deg, 10 deg] / 3
/// of (x, y, z, phi, alpha, psi), phi about z, alpha about y, psi about x.
const THESIS_SIGMA_M: [f64; 3] = [0.025 / 3.0, 0.025 / 3.0, 0.050 / 3.0];
const THESIS_SIGMA_DEG: [f64; 3] = [20.0 / 3.0, 20.0 / 3.0, 10.0 / 3.0];

/// A pose perturbation in the frame of the pose it perturbs: T' = T Txyz(d)
/// Rz(phi) Ry(alpha) Rx(psi) (thesis 6.7.2: the deviation of the actual
/// object frame expressed in the estimated one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Perturbation {
    pub dxyz_m: [f64; 3],
    /// (phi, alpha, psi): about z, then y, then x, deg.
    pub dzyx_deg: [f64; 3],
}

impl Perturbation {
    pub const NONE: Perturbation = Perturbation {
        dxyz_m: [0.0; 3],
        dzyx_deg: [0.0; 3],
    };

    /// The perturbation `name` for the run with `seed`: the same seed gives
    /// the same perturbation. Unknown names are an error naming the choices.
    pub fn sample(name: &str, seed: u64) -> Result<Perturbation, String> {
        match name {
            "none" => Ok(Perturbation::NONE),
            "thesis-6.7.4" => {
                let mut rng = StdRng::seed_from_u64(seed);
                let mut draw = |sigma: f64| {
                    Normal::new(0.0, sigma)
                        .map(|n| n.sample(&mut rng))
                        .unwrap_or(0.0)
                };
                let dxyz_m = THESIS_SIGMA_M.map(&mut draw);
                let dzyx_deg = THESIS_SIGMA_DEG.map(&mut draw);
                Ok(Perturbation { dxyz_m, dzyx_deg })
            }
            other => Err(format!(
                "--perturb {other}: unknown perturbation, expected one of {}",
                PERTURBATIONS.join(", ")
            )),
        }
    }

    /// `pose` perturbed, in the scenario notation: Txyz(p) R Txyz(d) Rz Ry Rx
    /// = Txyz(p + R d) R Rz Ry Rx, so the rotation text grows by three terms.
    pub fn apply(&self, pose: &PoseSpec) -> Result<PoseSpec, String> {
        let iso = crate::geometry::pose_from_spec(pose.xyz_m, &pose.rot_deg)
            .map_err(|e| format!("pose {:?}: {e}", pose.rot_deg))?;
        let d = nalgebra::Vector3::from(self.dxyz_m);
        let p = iso.translation.vector + iso.rotation * d;
        let [phi, alpha, psi] = self.dzyx_deg;
        let rot_deg = format!("{} Rz({phi}) Ry({alpha}) Rx({psi})", pose.rot_deg)
            .trim()
            .to_string();
        Ok(PoseSpec {
            xyz_m: [p.x, p.y, p.z],
            rot_deg,
        })
    }
}

/// How a run ended, for the campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Converged,
    /// The controller stopped the arm and said why.
    Stopped,
    /// The teach step failed (no reference): a clean stop with a reason.
    TeachFailed,
    /// The run failed without a controller's reason (crash, timeout).
    Failed,
}

/// One run of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignRun {
    pub index: usize,
    pub seed: u64,
    pub perturbation: Perturbation,
    /// The run directory, relative to the campaign directory.
    pub run_dir: String,
    pub exit_code: Option<i32>,
    pub outcome: Outcome,
    pub converged: bool,
    pub reason: String,
    pub time_to_converge_s: Option<f64>,
    pub final_rms_px: Option<f64>,
    pub min_true_clearance_m: Option<f64>,
    pub collision: bool,
    pub limits_respected: bool,
    pub fov_exits: u64,
    pub time_optimal_bound_s: Option<f64>,
    pub convergence_ratio: Option<f64>,
    pub commands_rejected: u64,
    pub pipeline_latency_p99_ms: Option<f64>,
    /// The faults injected (`--faults`); absent in campaigns without.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultSample>,
    /// Restarts by the launcher's restart policies, all processes together.
    #[serde(default)]
    pub process_restarts: u32,
}

/// Nearest-rank percentiles of the converged runs' times, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeStats {
    pub p50: f64,
    pub p90: f64,
    pub max: f64,
}

/// The campaign's totals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignTotals {
    pub runs: usize,
    pub converged: usize,
    pub stopped_with_reason: usize,
    pub teach_failures: usize,
    pub failed: usize,
    pub collisions: usize,
    pub limit_violations: usize,
    pub fov_exits: u64,
    pub commands_rejected: u64,
    pub time_to_converge_s: Option<TimeStats>,
    pub convergence_ratio: Option<TimeStats>,
    /// Every run converged or stopped with a reason, none collided or left
    /// the limits: the campaign's exit code is 0.
    pub passed: bool,
}

/// `campaign.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Campaign {
    pub scenario: String,
    pub perturbation: String,
    pub seed: u64,
    /// Options passed on to every run (`--replace`, `--pipeline`, ...).
    pub run_options: Vec<String>,
    /// The fault set of `--faults` (`none` when absent).
    #[serde(default = "no_faults")]
    pub faults: String,
    /// Stopped early by Ctrl-C (after the run in progress).
    pub interrupted: bool,
    pub runs: Vec<CampaignRun>,
    pub totals: CampaignTotals,
}

fn no_faults() -> String {
    "none".into()
}

/// The seed of run `index` of a campaign seeded `seed`: distinct per run,
/// the same for the same campaign seed.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(index as u64)
}

fn percentiles(mut values: Vec<f64>) -> Option<TimeStats> {
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let rank =
        |p: f64| values[((p * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
    Some(TimeStats {
        p50: rank(0.5),
        p90: rank(0.9),
        max: values[values.len() - 1],
    })
}

/// The totals of `runs`.
pub fn totals(runs: &[CampaignRun]) -> CampaignTotals {
    let count = |o: Outcome| runs.iter().filter(|r| r.outcome == o).count();
    let collisions = runs.iter().filter(|r| r.collision).count();
    let limit_violations = runs
        .iter()
        .filter(|r| !r.limits_respected && r.outcome != Outcome::TeachFailed)
        .count();
    let failed = count(Outcome::Failed);
    CampaignTotals {
        runs: runs.len(),
        converged: count(Outcome::Converged),
        stopped_with_reason: count(Outcome::Stopped) + count(Outcome::TeachFailed),
        teach_failures: count(Outcome::TeachFailed),
        failed,
        collisions,
        limit_violations,
        fov_exits: runs.iter().map(|r| r.fov_exits).sum(),
        commands_rejected: runs.iter().map(|r| r.commands_rejected).sum(),
        time_to_converge_s: percentiles(runs.iter().filter_map(|r| r.time_to_converge_s).collect()),
        convergence_ratio: percentiles(runs.iter().filter_map(|r| r.convergence_ratio).collect()),
        passed: !runs.is_empty() && failed == 0 && collisions == 0 && limit_violations == 0,
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
}

/// `campaign.md`: the totals and one row per run.
pub fn markdown(c: &Campaign) -> String {
    let t = &c.totals;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Campaign: {} x {}, perturbation {}, seed {}{}\n",
        c.scenario,
        t.runs,
        c.perturbation,
        c.seed,
        match c.faults.as_str() {
            "none" => String::new(),
            f => format!(", faults {f}"),
        }
    );
    if !c.run_options.is_empty() {
        let _ = writeln!(out, "Run options: `{}`\n", c.run_options.join(" "));
    }
    if c.interrupted {
        out.push_str("Interrupted (Ctrl-C) after the last run listed.\n\n");
    }
    let times = |s: &Option<TimeStats>, unit: &str| {
        s.map_or("-".to_string(), |s| {
            format!(
                "p50 {:.2}{unit}, p90 {:.2}{unit}, max {:.2}{unit}",
                s.p50, s.p90, s.max
            )
        })
    };
    let _ = writeln!(
        out,
        "| runs | converged | stopped (reason) | teach failures | failed | collisions | limit violations | FOV exits | commands rejected | time to converge | convergence ratio | verdict |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let _ = writeln!(
        out,
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        t.runs,
        t.converged,
        t.stopped_with_reason,
        t.teach_failures,
        t.failed,
        t.collisions,
        t.limit_violations,
        t.fov_exits,
        t.commands_rejected,
        times(&t.time_to_converge_s, " s"),
        times(&t.convergence_ratio, ""),
        if t.passed { "pass" } else { "FAIL" }
    );
    let _ = writeln!(
        out,
        "| # | seed | dxyz (mm) | dzyx (deg) | outcome | time (s) | bound (s) | ratio | final RMS (px) | min clearance (mm) | limits | FOV exits | rejected | pipeline p99 (ms) | restarts | faults | reason |"
    );
    let _ = writeln!(
        out,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &c.runs {
        let p = &r.perturbation;
        let _ = writeln!(
            out,
            "| {} | {} | {:.1}, {:.1}, {:.1} | {:.1}, {:.1}, {:.1} | {:?} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.index,
            r.seed,
            p.dxyz_m[0] * 1e3,
            p.dxyz_m[1] * 1e3,
            p.dxyz_m[2] * 1e3,
            p.dzyx_deg[0],
            p.dzyx_deg[1],
            p.dzyx_deg[2],
            r.outcome,
            opt(r.time_to_converge_s, 2),
            opt(r.time_optimal_bound_s, 2),
            opt(r.convergence_ratio, 2),
            opt(r.final_rms_px, 3),
            opt(r.min_true_clearance_m.map(|d| d * 1e3), 1),
            if r.limits_respected { "ok" } else { "VIOLATED" },
            r.fov_exits,
            r.commands_rejected,
            opt(r.pipeline_latency_p99_ms, 2),
            r.process_restarts,
            r.faults.as_ref().map_or("-".into(), FaultSample::describe),
            r.reason.replace('|', "/")
        );
    }
    out
}

#[cfg(test)]
mod tests;

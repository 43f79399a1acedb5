//! MPC visual servo controller tuning ([model.mpc], thesis 6.4, 6.9.1).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;
use crate::msg::MAX_FEATURES;

/// Named tunings of the horizon and weights (`[model.mpc] tuning`).
///
/// - `thesis-6.9.1`: the experiment of thesis 6.9.1, Np = 10, Nc = 1,
///   dt = 0.1 s, Q = I, W = 10 000 I. Slow near the goal: W dominates the
///   weak image directions, so the last pixels take seconds each.
/// - `cavs`: Np = 5, W = 100 I (Nc, dt, Q as in 6.9.1). The shorter horizon
///   shortens the closed loop's time constant from about 0.7 s to 0.37 s
///   (with Nc = 1 the planned velocity is held over the horizon, so the loop
///   gain is sum(i) / (dt sum(i^2))), and the small W no longer slows the
///   weak directions; the motion itself stays bounded by the hard velocity
///   and acceleration limits.
pub const TUNINGS: &[&str] = &["cavs", "thesis-6.9.1"];

/// A file without `tuning` keeps the thesis's values.
pub const DEFAULT_TUNING: &str = "thesis-6.9.1";

/// MPC visual servo controller tuning ([model.mpc], thesis 6.4, 6.9.1).
///
/// `tuning` names a preset of the horizon and weights ([`TUNINGS`]); keys
/// given in the file refine it. [`Default`] is the `thesis-6.9.1` preset;
/// the 6.5 simulation used Np = 5, dt = 10 ms and W = 2 500 I.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(try_from = "MpcFile")]
pub struct MpcConfig {
    /// The preset the horizon and weights started from ([`TUNINGS`]).
    pub tuning: String,
    /// Prediction horizon Np (eq. 6.24): predicted steps q(1|k)..q(Np|k).
    pub horizon_np: u32,
    /// Control horizon Nc <= Np: free joint positions q(1|k)..q(Nc|k); past
    /// Nc the last joint velocity is held (docs/DESIGN.md §9 (controllers)).
    pub horizon_nc: u32,
    /// Controller time step delta_t (eq. 6.12), s; also the re-planning period.
    pub dt_s: f64,
    /// Q = q_weight I on the predicted pixel errors (eq. 6.24), 1/px^2.
    pub q_weight: f64,
    /// W = w_weight I on the predicted joint velocities qdot(i|k) in rad/s
    /// (eq. 6.24), 1/(rad/s)^2.
    pub w_weight: f64,
    /// SQP iterations per control step (each one QP).
    pub sqp_max_iterations: u32,
    /// Field-of-view margin inside the image border (eqs. 6.18, 6.19), px.
    pub fov_margin_px: f64,
    /// Exact L1 penalty per px of FOV violation per prediction step (elastic
    /// FOV rows, docs/DESIGN.md §9 (controllers)); large against the image cost.
    pub fov_slack_penalty: f64,
    /// The task is finished when the RMS pixel error stays below this, px.
    pub convergence_rms_px: f64,
    /// ... for this long, s.
    pub convergence_hold_s: f64,
    /// Refresh the model's bTo from the EKF each step (docs/DESIGN.md §9 (controllers)). `false` is
    /// the thesis-pure mode: rough pose + image-offset correction only.
    pub refresh_pose_from_observer: bool,
    /// Stop commanding motion when no features arrived for this long, s:
    /// the tracker or camera process is gone (no `vision/features` messages,
    /// or none with features before the first servo step). The arm is held
    /// at rest for `mpc --input-wait-s` for it to come back.
    pub vision_timeout_s: f64,
    /// Fewest valid features a `vision/features` message must carry to be
    /// servoed on (partial occlusion: the law uses the valid subset); with
    /// fewer the features count as lost (thesis 7.3.1). 1 is the rule of
    /// earlier versions (any valid feature).
    pub vision_min_features: u32,
    /// Features lost while messages keep arriving: servo on the model's
    /// prediction from the last pose estimate (coast) for up to this long
    /// after they were last seen, s; 0 searches at once.
    pub vision_coast_s: f64,
    /// Share of the velocity limits the MPC may use while coasting, (0, 1].
    pub vision_coast_velocity_scale: f64,
    /// After the coast: halt, then retrace the recent joint path backwards
    /// for at most this long (halt included) until features return, s; then
    /// stop with `STOPPED_VISION_LOST`. 0 stops after the coast.
    pub vision_search_s: f64,
    /// Share of the velocity limits the search may use, (0, 1].
    pub vision_search_velocity_scale: f64,
    /// How much of the recent joint path (states at which enough features
    /// were seen) is kept for the search to retrace, s.
    pub vision_search_history_s: f64,
}

/// `[model.mpc]` as written: every key optional, filled from the preset.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct MpcFile {
    tuning: Option<String>,
    horizon_np: Option<u32>,
    horizon_nc: Option<u32>,
    dt_s: Option<f64>,
    q_weight: Option<f64>,
    w_weight: Option<f64>,
    sqp_max_iterations: Option<u32>,
    fov_margin_px: Option<f64>,
    fov_slack_penalty: Option<f64>,
    convergence_rms_px: Option<f64>,
    convergence_hold_s: Option<f64>,
    refresh_pose_from_observer: Option<bool>,
    vision_timeout_s: Option<f64>,
    vision_min_features: Option<u32>,
    vision_coast_s: Option<f64>,
    vision_coast_velocity_scale: Option<f64>,
    vision_search_s: Option<f64>,
    vision_search_velocity_scale: Option<f64>,
    vision_search_history_s: Option<f64>,
}

impl TryFrom<MpcFile> for MpcConfig {
    type Error = String;

    fn try_from(f: MpcFile) -> Result<Self, String> {
        let base = MpcConfig::preset(f.tuning.as_deref().unwrap_or(DEFAULT_TUNING))?;
        Ok(MpcConfig {
            tuning: base.tuning,
            horizon_np: f.horizon_np.unwrap_or(base.horizon_np),
            horizon_nc: f.horizon_nc.unwrap_or(base.horizon_nc),
            dt_s: f.dt_s.unwrap_or(base.dt_s),
            q_weight: f.q_weight.unwrap_or(base.q_weight),
            w_weight: f.w_weight.unwrap_or(base.w_weight),
            sqp_max_iterations: f.sqp_max_iterations.unwrap_or(base.sqp_max_iterations),
            fov_margin_px: f.fov_margin_px.unwrap_or(base.fov_margin_px),
            fov_slack_penalty: f.fov_slack_penalty.unwrap_or(base.fov_slack_penalty),
            convergence_rms_px: f.convergence_rms_px.unwrap_or(base.convergence_rms_px),
            convergence_hold_s: f.convergence_hold_s.unwrap_or(base.convergence_hold_s),
            refresh_pose_from_observer: f
                .refresh_pose_from_observer
                .unwrap_or(base.refresh_pose_from_observer),
            vision_timeout_s: f.vision_timeout_s.unwrap_or(base.vision_timeout_s),
            vision_min_features: f.vision_min_features.unwrap_or(base.vision_min_features),
            vision_coast_s: f.vision_coast_s.unwrap_or(base.vision_coast_s),
            vision_coast_velocity_scale: f
                .vision_coast_velocity_scale
                .unwrap_or(base.vision_coast_velocity_scale),
            vision_search_s: f.vision_search_s.unwrap_or(base.vision_search_s),
            vision_search_velocity_scale: f
                .vision_search_velocity_scale
                .unwrap_or(base.vision_search_velocity_scale),
            vision_search_history_s: f
                .vision_search_history_s
                .unwrap_or(base.vision_search_history_s),
        })
    }
}

impl MpcConfig {
    /// The preset `name` (see [`TUNINGS`]).
    pub fn preset(name: &str) -> Result<MpcConfig, String> {
        match name {
            "thesis-6.9.1" => Ok(MpcConfig::default()),
            // Two SQP iterations: with the plan warm-started from the last
            // frame a third changed the campaign spread by nothing while
            // costing the controller a third of its time per frame.
            "cavs" => Ok(MpcConfig {
                tuning: "cavs".into(),
                horizon_np: 5,
                w_weight: 100.0,
                sqp_max_iterations: 2,
                ..MpcConfig::default()
            }),
            other => Err(format!(
                "key `tuning`: unknown tuning `{other}`, expected one of {}",
                TUNINGS.join(", ")
            )),
        }
    }
}

impl Default for MpcConfig {
    fn default() -> Self {
        MpcConfig {
            tuning: "thesis-6.9.1".into(),
            horizon_np: 10,
            horizon_nc: 1,
            dt_s: 0.1,
            q_weight: 1.0,
            w_weight: 10_000.0,
            sqp_max_iterations: 3,
            fov_margin_px: 20.0,
            fov_slack_penalty: 1e6,
            convergence_rms_px: 0.5,
            convergence_hold_s: 1.0,
            refresh_pose_from_observer: true,
            vision_timeout_s: 0.5,
            vision_min_features: 1,
            vision_coast_s: 1.0,
            vision_coast_velocity_scale: 0.5,
            vision_search_s: 5.0,
            vision_search_velocity_scale: 0.25,
            vision_search_history_s: 10.0,
        }
    }
}

impl MpcConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        let k = |name: &str| format!("{key}.{name}");
        c.range(
            &k("horizon_np"),
            f64::from(self.horizon_np),
            1.0,
            100.0,
            false,
        )?;
        c.range(
            &k("horizon_nc"),
            f64::from(self.horizon_nc),
            1.0,
            f64::from(self.horizon_np),
            false,
        )?;
        c.range(&k("dt_s"), self.dt_s, 0.0, 10.0, true)?;
        c.range(&k("q_weight"), self.q_weight, 0.0, 1e6, true)?;
        c.range(&k("w_weight"), self.w_weight, 0.0, 1e9, false)?;
        c.range(
            &k("sqp_max_iterations"),
            f64::from(self.sqp_max_iterations),
            1.0,
            100.0,
            false,
        )?;
        c.range(&k("fov_margin_px"), self.fov_margin_px, 0.0, 300.0, false)?;
        c.range(
            &k("fov_slack_penalty"),
            self.fov_slack_penalty,
            0.0,
            1e12,
            true,
        )?;
        c.range(
            &k("convergence_rms_px"),
            self.convergence_rms_px,
            0.0,
            100.0,
            true,
        )?;
        c.range(
            &k("convergence_hold_s"),
            self.convergence_hold_s,
            0.0,
            60.0,
            false,
        )?;
        c.range(
            &k("vision_timeout_s"),
            self.vision_timeout_s,
            0.0,
            60.0,
            true,
        )?;
        c.range(
            &k("vision_min_features"),
            f64::from(self.vision_min_features),
            1.0,
            MAX_FEATURES as f64,
            false,
        )?;
        for (name, value) in [
            ("vision_coast_s", self.vision_coast_s),
            ("vision_search_s", self.vision_search_s),
            ("vision_search_history_s", self.vision_search_history_s),
        ] {
            c.range(&k(name), value, 0.0, 600.0, false)?;
        }
        for (name, value) in [
            (
                "vision_coast_velocity_scale",
                self.vision_coast_velocity_scale,
            ),
            (
                "vision_search_velocity_scale",
                self.vision_search_velocity_scale,
            ),
        ] {
            c.range(&k(name), value, 0.0, 1.0, true)?;
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "mpc_tests.rs"]
mod tests;

//! The runtime's options, shared by every controller binary built on it:
//! one set of flags, one set of checks, one way to find the reference.

use std::path::PathBuf;

use clap::Args;
use common::config::Scenario;
use common::msg::MAX_FEATURES;
use common::reference::{REFERENCE_FEATURES_FILE, ReferenceFeatures};
use common::trajectory::CommandLimits;

/// The runtime's command-line options (flatten into a controller's own).
#[derive(Debug, Clone, Args)]
pub struct RuntimeArgs {
    /// Reference features of the teach step [default:
    /// $CAVS_RUN_DIR/reference_features.toml, as set by the launcher].
    #[arg(long, value_name = "FILE", env = "CAVS_REFERENCE")]
    pub reference: Option<PathBuf>,
    /// Control period and joint-command segment duration, s.
    #[arg(long, default_value_t = 0.1, value_name = "S")]
    pub dt_s: f64,
    /// Converged when the RMS pixel error stays at or below this, px (the
    /// MPC's value, so every controller finishes by the same rule).
    #[arg(long, default_value_t = 0.5, value_name = "PX")]
    pub converge_rms_px: f64,
    /// ... for this long (on exposure time stamps), s.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub converge_hold_s: f64,
    /// No usable features for this long: the arm is held at rest, s.
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    pub vision_timeout_s: f64,
    /// A missing input (features, or what the law needs) is waited for at
    /// rest this long (a restarted service) before the run stops, s.
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    pub input_wait_s: f64,
    /// Stop with a reason when the RMS error has not improved for this long, s.
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    pub stall_timeout_s: f64,
    /// Stop with a reason when the law drives a joint into its limit for this long, s.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub limit_hold_s: f64,
    /// Fewest valid features with a reference for a usable frame.
    #[arg(long, default_value_t = 4, value_name = "N")]
    pub min_features: usize,
    /// Fraction of the scenario's velocity limits (robot.qd_max_rad_s x
    /// robot.velocity_scale) commanded at most, (0, 1].
    #[arg(long, default_value_t = 0.9, value_name = "F")]
    pub velocity_fraction: f64,
    /// Fraction of the acceleration limits (robot.qdd_max_rad_s2) a
    /// segment's quintic may use, (0, 1]: bounds the velocity change per period.
    #[arg(long, default_value_t = 0.5, value_name = "F")]
    pub accel_fraction: f64,
}

/// What the runtime runs by, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeSettings {
    /// Namespace of the topics.
    pub ns: String,
    pub dt_s: f64,
    pub converge_rms_px: f64,
    pub converge_hold_s: f64,
    pub vision_timeout_s: f64,
    pub input_wait_s: f64,
    pub stall_timeout_s: f64,
    pub limit_hold_s: f64,
    pub min_features: usize,
    /// Share of the velocity limits the law's velocity is scaled into
    /// (uniformly, direction kept), (0, 1].
    pub velocity_fraction: f64,
    /// What a segment may use (accel_share = --accel-fraction). Its
    /// velocity share stays the joint server's headroom
    /// (`common::trajectory::VELOCITY_HEADROOM`), above the fraction: a
    /// blend toward a velocity at the share itself would overshoot it and
    /// not fit.
    pub limits: CommandLimits,
    /// Reference (u*, v*) per model point, px.
    pub desired_px: Vec<Option<[f64; 2]>>,
}

impl RuntimeArgs {
    /// The settings, or one line naming the bad option and its range.
    pub fn settings(&self, ns: &str, scenario: &Scenario) -> Result<RuntimeSettings, String> {
        let positive = [
            ("--converge-rms-px", self.converge_rms_px),
            ("--vision-timeout-s", self.vision_timeout_s),
            ("--input-wait-s", self.input_wait_s),
            ("--stall-timeout-s", self.stall_timeout_s),
            ("--limit-hold-s", self.limit_hold_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{name} {value}: expected a finite number > 0"));
            }
        }
        if !(self.converge_hold_s.is_finite() && self.converge_hold_s >= 0.0) {
            return Err(format!(
                "--converge-hold-s {}: expected a finite number >= 0",
                self.converge_hold_s
            ));
        }
        let js = &scenario.joint_server;
        let (lo, hi) = (js.min_segment_s, js.max_segment_s.min(1.0));
        if !(self.dt_s >= lo && self.dt_s <= hi) {
            return Err(format!(
                "--dt-s {}: expected [{lo}, {hi}] s (the joint server's segment range, at most 1 s)",
                self.dt_s
            ));
        }
        for (name, value) in [
            ("--velocity-fraction", self.velocity_fraction),
            ("--accel-fraction", self.accel_fraction),
        ] {
            if !(value > 0.0 && value <= 1.0) {
                return Err(format!("{name} {value}: expected (0, 1]"));
            }
        }
        if !(1..=MAX_FEATURES).contains(&self.min_features) {
            return Err(format!(
                "--min-features {}: expected 1..={MAX_FEATURES}",
                self.min_features
            ));
        }
        let points = scenario.model.object_points_m.len();
        let reference =
            ReferenceFeatures::load(&self.reference_path()?, points).map_err(|e| e.to_string())?;
        let mut desired_px = vec![None; points];
        for f in &reference.features {
            desired_px[f.model_index as usize] = Some([f.u_px, f.v_px]);
        }
        Ok(RuntimeSettings {
            ns: ns.to_string(),
            dt_s: self.dt_s,
            converge_rms_px: self.converge_rms_px,
            converge_hold_s: self.converge_hold_s,
            vision_timeout_s: self.vision_timeout_s,
            input_wait_s: self.input_wait_s,
            stall_timeout_s: self.stall_timeout_s,
            limit_hold_s: self.limit_hold_s,
            min_features: self.min_features,
            velocity_fraction: self.velocity_fraction,
            limits: CommandLimits {
                accel_share: self.accel_fraction,
                ..CommandLimits::of_robot(&scenario.robot)
            },
            desired_px,
        })
    }

    /// `--reference`, or the teach step's file in the launcher's run directory.
    pub fn reference_path(&self) -> Result<PathBuf, String> {
        if let Some(path) = &self.reference {
            return Ok(path.clone());
        }
        match std::env::var_os("CAVS_RUN_DIR") {
            Some(dir) => Ok(PathBuf::from(dir).join(REFERENCE_FEATURES_FILE)),
            None => Err("no reference: give --reference FILE (or run under the launcher)".into()),
        }
    }
}

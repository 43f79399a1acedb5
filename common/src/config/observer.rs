//! EKF pose observer tuning ([model.observer], thesis ch. 4, app. D).
//!
//! State order everywhere (thesis eqs. 4.23-4.25): cTo translation xyz (m),
//! cTo z-y-x angles phi, alpha, psi (rad), object velocity v_o (m/s) and
//! angular velocity w_o (rad/s), both in the base frame.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;
use crate::msg::MAX_FEATURES;

/// Number of observer states (eq. 4.23).
const OBSERVER_STATES: usize = 12;

/// EKF pose observer tuning ([model.observer], thesis ch. 4, app. D).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverConfig {
    /// Diagonal of the initial state covariance P0 (m^2, rad^2, (m/s)^2,
    /// (rad/s)^2 in state order). Used at every (re-)initialisation; the
    /// thesis found the identity sufficient (4.5.5).
    pub p0_diag: [f64; OBSERVER_STATES],
    /// Diagonal of the process noise as a random-walk intensity PER SECOND
    /// (m^2/s, rad^2/s, (m/s)^2/s, (rad/s)^2/s): the step covariance is
    /// Q_k = dt * diag(this), so the tuning does not depend on the frame rate.
    pub process_noise_per_s: [f64; OBSERVER_STATES],
    /// Standard deviation of a tracked feature's pixel coordinates, px
    /// (R = sigma^2 I, eq. 4.37; 4.5.5 uses 2 px).
    pub pixel_sigma_px: f64,
    /// Measurement variance given to a lost feature's rows, px^2 (4.5.3,
    /// docs/DESIGN.md §10 (vision)): huge, never zero, so the row stays but carries no weight.
    pub lost_feature_variance_px2: f64,
    /// Divergence test: an update fails when the normalised innovation
    /// squared divided by its degrees of freedom (2 x visible features)
    /// exceeds this.
    pub divergence_nis_per_dof: f64,
    /// Consecutive failed divergence tests that trigger re-initialisation
    /// from PnP.
    pub divergence_consecutive: u32,
    /// Iteration cap of one Levenberg-Marquardt PnP solve.
    pub pnp_max_iterations: u32,
    /// PnP stops when a step moves the pose by less than this (m + rad).
    pub pnp_step_tolerance: f64,
    /// A PnP solution is accepted only below this RMS reprojection error, px.
    pub pnp_max_rms_px: f64,
    /// Fewest tracked features for an EKF update; below it only predicts.
    pub min_features_update: u32,
    /// Fewest tracked features for a PnP (re-)initialisation (at least 4).
    pub min_features_pnp: u32,
    /// Where the filter starts: `"pnp"` (default) from the features of the
    /// first frame, or `"prior"` from the rough `[model] object_pose` seen
    /// from the camera, as the thesis's EKF does (4.5.1: "an initially poor
    /// pose estimate"); re-initialisations after a divergence always use PnP.
    #[serde(default)]
    pub initial_estimate: InitialEstimate,
}

/// How the observer's first estimate is found (`[model.observer] initial_estimate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum InitialEstimate {
    /// PnP on the first frame's features.
    #[default]
    Pnp,
    /// The rough model pose, left to the filter to correct.
    Prior,
}

impl Default for ObserverConfig {
    fn default() -> Self {
        ObserverConfig {
            p0_diag: [1.0; OBSERVER_STATES],
            process_noise_per_s: [
                1e-7, 1e-7, 1e-7, // (0.32 mm)^2/s
                1e-5, 1e-5, 1e-5, // (0.18 deg)^2/s
                1e-5, 1e-5, 1e-5, // (3.2 mm/s)^2/s
                1e-5, 1e-5, 1e-5, // (0.18 deg/s)^2/s
            ],
            pixel_sigma_px: 2.0,
            lost_feature_variance_px2: 1e10,
            divergence_nis_per_dof: 25.0,
            divergence_consecutive: 3,
            pnp_max_iterations: 50,
            pnp_step_tolerance: 1e-10,
            pnp_max_rms_px: 10.0,
            min_features_update: 3,
            min_features_pnp: 4,
            initial_estimate: InitialEstimate::Pnp,
        }
    }
}

impl ObserverConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        for (i, v) in self.p0_diag.iter().enumerate() {
            c.range(&format!("{key}.p0_diag[{i}]"), *v, 0.0, 1e6, true)?;
        }
        for (i, v) in self.process_noise_per_s.iter().enumerate() {
            let k = format!("{key}.process_noise_per_s[{i}]");
            c.range(&k, *v, 0.0, 1e3, false)?;
        }
        c.range(
            &format!("{key}.pixel_sigma_px"),
            self.pixel_sigma_px,
            0.0,
            100.0,
            true,
        )?;
        // Huge against sigma^2, yet small enough that S stays well conditioned.
        let sigma2 = self.pixel_sigma_px * self.pixel_sigma_px;
        c.range(
            &format!("{key}.lost_feature_variance_px2"),
            self.lost_feature_variance_px2,
            1e4 * sigma2,
            1e14,
            false,
        )?;
        c.range(
            &format!("{key}.divergence_nis_per_dof"),
            self.divergence_nis_per_dof,
            1.0,
            1e6,
            false,
        )?;
        let n = MAX_FEATURES as f64;
        let counts = [
            (
                "divergence_consecutive",
                self.divergence_consecutive,
                1.0,
                1000.0,
            ),
            ("pnp_max_iterations", self.pnp_max_iterations, 1.0, 10_000.0),
            ("min_features_update", self.min_features_update, 1.0, n),
            ("min_features_pnp", self.min_features_pnp, 4.0, n),
        ];
        for (field, value, lo, hi) in counts {
            c.range(&format!("{key}.{field}"), f64::from(value), lo, hi, false)?;
        }
        c.range(
            &format!("{key}.pnp_step_tolerance"),
            self.pnp_step_tolerance,
            0.0,
            1e-2,
            true,
        )?;
        c.range(
            &format!("{key}.pnp_max_rms_px"),
            self.pnp_max_rms_px,
            0.0,
            1000.0,
            true,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The [model.observer] table recommended for the scenario files.
    const SNIPPET: &str = "\
p0_diag = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
process_noise_per_s = [1e-7, 1e-7, 1e-7, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5]
pixel_sigma_px = 2.0
lost_feature_variance_px2 = 1e10
divergence_nis_per_dof = 25.0
divergence_consecutive = 3
pnp_max_iterations = 50
pnp_step_tolerance = 1e-10
pnp_max_rms_px = 10.0
min_features_update = 3
min_features_pnp = 4
";

    fn check(config: &ObserverConfig) -> Result<(), ConfigError> {
        config.validate(Path::new("s.toml"), "model.observer")
    }

    #[test]
    fn recommended_snippet_parses_to_the_default_and_validates() {
        let parsed: ObserverConfig = toml::from_str(SNIPPET).expect("snippet parses");
        assert_eq!(parsed, ObserverConfig::default());
        assert!(check(&parsed).is_ok());
        assert_eq!(parsed.p0_diag, [1.0; 12], "thesis 4.5.5: P0 = I");
        let text = toml::to_string(&parsed).expect("serialise");
        assert_eq!(toml::from_str::<ObserverConfig>(&text).ok(), Some(parsed));
    }

    #[test]
    fn unknown_and_missing_keys_are_errors() {
        let extra = format!("{SNIPPET}pixel_sigma = 1.0\n");
        assert!(toml::from_str::<ObserverConfig>(&extra).is_err());
        let missing = SNIPPET.replace("pnp_max_rms_px = 10.0\n", "");
        assert!(toml::from_str::<ObserverConfig>(&missing).is_err());
        let short = SNIPPET.replace(
            "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
            "[1.0]",
        );
        assert!(toml::from_str::<ObserverConfig>(&short).is_err());
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        type Edit = fn(&mut ObserverConfig);
        let cases: [(&str, Edit); 7] = [
            ("model.observer.p0_diag[4]", |c| c.p0_diag[4] = 0.0),
            ("model.observer.process_noise_per_s[11]", |c| {
                c.process_noise_per_s[11] = f64::NAN
            }),
            ("model.observer.pixel_sigma_px", |c| c.pixel_sigma_px = -1.0),
            ("model.observer.lost_feature_variance_px2", |c| {
                c.lost_feature_variance_px2 = 0.0
            }),
            ("model.observer.divergence_consecutive", |c| {
                c.divergence_consecutive = 0
            }),
            ("model.observer.min_features_pnp", |c| {
                c.min_features_pnp = 3
            }),
            ("model.observer.pnp_step_tolerance", |c| {
                c.pnp_step_tolerance = 0.0
            }),
        ];
        for (key, edit) in cases {
            let mut config = ObserverConfig::default();
            edit(&mut config);
            let error = check(&config).expect_err(key);
            assert_eq!(error.key, key, "{error}");
            assert!(error.to_string().contains("expected"), "{error}");
        }
    }
}

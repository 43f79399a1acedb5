//! Feature tracker tuning ([model.tracker]): the visual tracker "using
//! adaptive windowing and thresholding" of thesis 6.9.1, plus the
//! correspondence of its blobs to the object model points (Table 6.4).
//!
//! Every key is optional (defaults below); unknown keys are errors.
//!
//! ```toml
//! [model.tracker]
//! threshold_policy = "robust_sigma"
//! threshold_k_sigma = 3.0
//! explicit_correspondence = [{ model_index = 0, u_px = 600.5, v_px = 210.0 }]
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;
use crate::msg::{IMAGE_HEIGHT_PX, IMAGE_WIDTH_PX, MAX_FEATURES};

/// How the global detection threshold of the first frame is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdPolicy {
    /// median + k * 1.4826 * MAD of the frame: a mean + k sigma whose
    /// statistics ignore the bright features themselves, so a close view
    /// (many bright pixels) does not push the threshold above the discs.
    RobustSigma,
    /// mean + k * sigma of the frame (classical; biased upwards when the
    /// features cover a sizeable part of the image).
    MeanSigma,
    /// Otsu's between-class variance maximum. Only suited to scenes where
    /// the features cover a sizeable fraction of the image: on a textured
    /// table with small discs it splits the texture instead.
    Otsu,
}

impl ThresholdPolicy {
    /// The TOML spelling, for logs and for crates that cannot name the type.
    pub fn as_str(self) -> &'static str {
        match self {
            ThresholdPolicy::RobustSigma => "robust_sigma",
            ThresholdPolicy::MeanSigma => "mean_sigma",
            ThresholdPolicy::Otsu => "otsu",
        }
    }
}

/// What centres the window of a feature that was tracked in the last frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PredictionSource {
    /// Previous position + filtered image velocity (constant velocity).
    Velocity,
    /// Previous position + the frame-to-frame change of the caller's model
    /// prediction (camera self-motion from the joint state); falls back to
    /// `velocity` for a feature without a prediction in both frames.
    Caller,
}

impl PredictionSource {
    /// The TOML spelling, for logs and for crates that cannot name the type.
    pub fn as_str(self) -> &'static str {
        match self {
            PredictionSource::Velocity => "velocity",
            PredictionSource::Caller => "caller",
        }
    }
}

/// One model point located by hand in the first image, for when the
/// projection of the rough model pose is not good enough.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExplicitCorrespondence {
    /// Index into `model.object_points_m` (thesis Table 6.4 order, from 0).
    pub model_index: usize,
    pub u_px: f64,
    pub v_px: f64,
}

/// Feature tracker tuning ([model.tracker]). Pixel coordinates follow the
/// convention that pixel (column c, row r) has its centre at (u, v) = (c, r).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Global threshold of the first-frame detection.
    pub threshold_policy: ThresholdPolicy,
    /// k of `robust_sigma` / `mean_sigma`.
    pub threshold_k_sigma: f64,
    /// Smallest plateau-minus-background grey difference of a feature; below
    /// it a bright patch of table texture is not a feature.
    pub min_contrast_grey: f64,
    /// Plausible blob area at the local half-contrast threshold, px^2
    /// (a 4 mm disc is ~200 px^2 at 0.5 m and ~3600 px^2 at 0.12 m).
    pub min_blob_area_px: f64,
    pub max_blob_area_px: f64,
    /// Smallest area / area of the blob's second-moment ellipse: 1 for a
    /// filled disc or ellipse, lower for ragged texture patches.
    pub min_fill_ratio: f64,
    /// Largest major / minor axis ratio (a disc seen at 70 deg is ~2.9).
    pub max_aspect_ratio: f64,
    /// Largest mean width of the 20-80 % edge band, px: the discs have sharp
    /// (anti-aliased, slightly blurred) edges, smooth texture does not.
    pub max_edge_width_px: f64,
    /// Band beyond the half-contrast edge included in the centroid, px: covers
    /// anti-aliasing (0.7 px) and blur; wider only adds noise.
    pub centroid_rim_px: f64,
    /// Window half-size = window_margin * blob radius + |image velocity|.
    pub window_margin: f64,
    /// Full window size bounds, px.
    pub min_window_px: f64,
    pub max_window_px: f64,
    /// Factor by which the window of a feature not found grows (retry in the
    /// same frame, and per lost frame).
    pub search_growth: f64,
    /// Frames a lost feature keeps its own motion extrapolation and growing
    /// window; afterwards it is in re-acquisition mode (largest window around
    /// the caller's corrected model prediction).
    pub max_frames_lost: u32,
    /// Largest change of blob area between frames (factor); squared for
    /// re-acquisition.
    pub max_area_ratio: f64,
    /// Weight of the newest frame-to-frame displacement in the image velocity
    /// (1: raw difference, smaller: smoother).
    pub velocity_gain: f64,
    pub prediction: PredictionSource,
    /// Largest distance, px, of a detection from its fitted model prediction
    /// in the correspondence (farther points are left unmatched); raised to
    /// 2 * max_residual_fraction * the pattern's spread in close views.
    pub correspondence_gate_px: f64,
    /// The second-best assignment (or the best one of another pattern pose
    /// hypothesis) must cost at least this many times the best one, and a
    /// re-acquired blob must be this many times closer than the next one.
    pub ambiguity_ratio: f64,
    /// Largest RMS residual of the matched points after the full-perspective
    /// (PnP) fit of the teach step and first frame, as a fraction of the
    /// fitted pattern's RMS spread; a wrong match is ~30 %. (The 2-D
    /// similarity matcher, still used by `tracker::correspond`, applies it to
    /// its similarity fit.)
    pub max_residual_fraction: f64,
    /// Search range of the pattern rotation about the optical axis of the 2-D
    /// similarity matcher only; the teach step and the first frame search the
    /// object's whole turn about its z axis whatever the rough pose says.
    pub max_rotation_deg: f64,
    /// Largest depth scaling of the correspondence's start poses (the rough
    /// pose's depth error).
    pub max_scale_ratio: f64,
    /// Fewest matched features to start tracking; the teach step and the
    /// first frame need at least 6 (a 6-DOF pose fits almost any 4 points).
    pub min_features: usize,
    /// When not empty, used instead of the projection of the rough model.
    pub explicit_correspondence: Vec<ExplicitCorrespondence>,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            threshold_policy: ThresholdPolicy::RobustSigma,
            threshold_k_sigma: 3.0,
            min_contrast_grey: 50.0,
            min_blob_area_px: 12.0,
            max_blob_area_px: 12_000.0,
            min_fill_ratio: 0.8,
            max_aspect_ratio: 3.0,
            max_edge_width_px: 3.0,
            centroid_rim_px: 2.5,
            window_margin: 2.0,
            min_window_px: 24.0,
            max_window_px: 240.0,
            search_growth: 2.0,
            max_frames_lost: 3,
            max_area_ratio: 2.0,
            velocity_gain: 0.7,
            prediction: PredictionSource::Velocity,
            correspondence_gate_px: 25.0,
            ambiguity_ratio: 2.0,
            max_residual_fraction: 0.1,
            max_rotation_deg: 60.0,
            max_scale_ratio: 1.5,
            min_features: 4,
            explicit_correspondence: Vec::new(),
        }
    }
}

impl TrackerConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        // [lo, hi], or (lo, hi] with `open`.
        let closed =
            |f: &str, v: f64, lo: f64, hi: f64| c.range(&format!("{key}.{f}"), v, lo, hi, false);
        let open =
            |f: &str, v: f64, lo: f64, hi: f64| c.range(&format!("{key}.{f}"), v, lo, hi, true);
        closed("threshold_k_sigma", self.threshold_k_sigma, 0.0, 20.0)?;
        closed("min_contrast_grey", self.min_contrast_grey, 1.0, 255.0)?;
        closed("min_blob_area_px", self.min_blob_area_px, 1.0, 1e6)?;
        closed(
            "max_blob_area_px",
            self.max_blob_area_px,
            self.min_blob_area_px,
            1e6,
        )?;
        closed("min_fill_ratio", self.min_fill_ratio, 0.0, 1.0)?;
        closed("max_aspect_ratio", self.max_aspect_ratio, 1.0, 100.0)?;
        open("max_edge_width_px", self.max_edge_width_px, 0.0, 50.0)?;
        closed("centroid_rim_px", self.centroid_rim_px, 0.5, 20.0)?;
        closed("window_margin", self.window_margin, 1.0, 20.0)?;
        closed("min_window_px", self.min_window_px, 4.0, 1024.0)?;
        closed(
            "max_window_px",
            self.max_window_px,
            self.min_window_px,
            2048.0,
        )?;
        closed("search_growth", self.search_growth, 1.0, 10.0)?;
        closed(
            "max_frames_lost",
            f64::from(self.max_frames_lost),
            0.0,
            1000.0,
        )?;
        closed("max_area_ratio", self.max_area_ratio, 1.0, 100.0)?;
        closed("velocity_gain", self.velocity_gain, 0.0, 1.0)?;
        open(
            "correspondence_gate_px",
            self.correspondence_gate_px,
            0.0,
            2048.0,
        )?;
        closed("ambiguity_ratio", self.ambiguity_ratio, 1.0, 1000.0)?;
        open(
            "max_residual_fraction",
            self.max_residual_fraction,
            0.0,
            1.0,
        )?;
        closed("max_rotation_deg", self.max_rotation_deg, 0.0, 180.0)?;
        closed("max_scale_ratio", self.max_scale_ratio, 1.0, 10.0)?;
        let n = self.min_features as f64;
        closed("min_features", n, 1.0, MAX_FEATURES as f64)?;
        self.validate_explicit(&c, key)
    }

    fn validate_explicit(&self, c: &Checker<'_>, key: &str) -> Result<(), ConfigError> {
        let list = &self.explicit_correspondence;
        for (i, e) in list.iter().enumerate() {
            let k = |field: &str| format!("{key}.explicit_correspondence[{i}].{field}");
            let index = e.model_index as f64;
            c.range(
                &k("model_index"),
                index,
                0.0,
                (MAX_FEATURES - 1) as f64,
                false,
            )?;
            c.range(&k("u_px"), e.u_px, 0.0, IMAGE_WIDTH_PX as f64, false)?;
            c.range(&k("v_px"), e.v_px, 0.0, IMAGE_HEIGHT_PX as f64, false)?;
            if list[..i].iter().any(|p| p.model_index == e.model_index) {
                let message = format!("model point {} is listed twice", e.model_index);
                c.fail(&k("model_index"), message)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_toml;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Wrapper {
        tracker: TrackerConfig,
    }

    fn parse(text: &str) -> Result<TrackerConfig, ConfigError> {
        let file = Path::new("t.toml");
        let w: Wrapper = parse_toml(file, text)?;
        w.tracker.validate(file, "model.tracker")?;
        Ok(w.tracker)
    }

    /// The [model.tracker] table recommended for the scenario files (the
    /// defaults, spelled out).
    const SNIPPET: &str = "\
[tracker]
threshold_policy = \"robust_sigma\"
threshold_k_sigma = 3.0
min_contrast_grey = 50.0
min_blob_area_px = 12.0
max_blob_area_px = 12000.0
min_fill_ratio = 0.8
max_aspect_ratio = 3.0
max_edge_width_px = 3.0
centroid_rim_px = 2.5
window_margin = 2.0
min_window_px = 24.0
max_window_px = 240.0
search_growth = 2.0
max_frames_lost = 3
max_area_ratio = 2.0
velocity_gain = 0.7
prediction = \"velocity\"
correspondence_gate_px = 25.0
ambiguity_ratio = 2.0
max_residual_fraction = 0.1
max_rotation_deg = 60.0
max_scale_ratio = 1.5
min_features = 4
explicit_correspondence = []
";

    #[test]
    fn recommended_snippet_is_the_default() {
        assert_eq!(parse(SNIPPET).expect("snippet"), TrackerConfig::default());
    }

    #[test]
    fn defaults_validate_and_an_empty_table_means_defaults() {
        let c = parse("[tracker]\n").expect("empty table");
        assert_eq!(c, TrackerConfig::default());
    }

    #[test]
    fn every_field_parses_from_toml() {
        let c = parse(
            "[tracker]\nthreshold_policy = \"otsu\"\nprediction = \"caller\"\n\
             min_features = 6\nexplicit_correspondence = [\n\
             { model_index = 3, u_px = 500.5, v_px = 200.0 },\n]\n",
        )
        .expect("valid");
        assert_eq!(c.threshold_policy, ThresholdPolicy::Otsu);
        assert_eq!(c.prediction, PredictionSource::Caller);
        assert_eq!(c.min_features, 6);
        assert_eq!(c.explicit_correspondence[0].model_index, 3);
        assert_eq!(c.explicit_correspondence[0].u_px, 500.5);
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let e = parse("[tracker]\nthreshold = 3.0\n").expect_err("unknown key");
        assert!(e.to_string().contains("threshold"), "{e}");
        let e = parse("[tracker]\nexplicit_correspondence = [{ model_index = 0, u = 1.0 }]\n")
            .expect_err("unknown nested key");
        assert!(e.to_string().contains("explicit_correspondence"), "{e}");
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        let e = parse("[tracker]\nambiguity_ratio = 0.5\n").expect_err("range");
        assert_eq!(e.key, "model.tracker.ambiguity_ratio");
        assert!(e.message.contains("[1, 1000]"), "{e}");
        let e = parse("[tracker]\nmax_blob_area_px = 5.0\n").expect_err("below min area");
        assert_eq!(e.key, "model.tracker.max_blob_area_px");
        let e = parse("[tracker]\nmin_features = 0\n").expect_err("zero features");
        assert_eq!(e.key, "model.tracker.min_features");
    }

    #[test]
    fn explicit_correspondence_is_checked_per_entry() {
        let e = parse(
            "[tracker]\nexplicit_correspondence = [\n\
             { model_index = 1, u_px = 10.0, v_px = 10.0 },\n\
             { model_index = 1, u_px = 50.0, v_px = 10.0 },\n]\n",
        )
        .expect_err("duplicate");
        assert_eq!(
            e.key,
            "model.tracker.explicit_correspondence[1].model_index"
        );
        let e = parse(
            "[tracker]\nexplicit_correspondence = [{ model_index = 0, u_px = 2000.0, v_px = 1.0 }]\n",
        )
        .expect_err("outside the image");
        assert_eq!(e.key, "model.tracker.explicit_correspondence[0].u_px");
    }
}

//! How the simulated camera renders frames (sim side, [truth.render]).
//!
//! The scene is what the thesis's camera looked at (6.9.1): a table top with
//! the object on it, whose features the tracker sees as bright blobs. The
//! sensor part (anti-aliasing, blur, noise) is what makes the blob centroids
//! imperfect measurements. Grey values are 8-bit levels (0 black, 255 white)
//! of the noise-free image.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;

/// How the simulated camera renders frames (sim side, [truth.render]).
/// The keys up to `supersampling` are required when the table is present; a
/// scenario without the table gets [`RenderConfig::default`]. The clutter
/// keys after them (solids, distractors, lighting drift) are optional and
/// default to off, so a scenario that does not name them renders exactly as
/// before they existed.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RenderConfig {
    /// Frames per second, Hz: the Sony XC-HR70 runs at 30 fps (6.9.1).
    pub frame_rate_hz: f64,
    /// Radius of the bright disc drawn for every object feature, m. The disc
    /// lies in the object's x-y plane, centred on the feature point, so the
    /// blob centroid is (up to perspective) the feature's projection.
    pub disc_radius_m: f64,
    /// Grey level of a disc.
    pub disc_grey: f64,
    /// Height of the table-top plane z = table_height_m in the base frame, m:
    /// the background of every image (docs/DESIGN.md §6 (truth and model) puts it at 0.10 m).
    pub table_height_m: f64,
    /// Mean grey level of the table top.
    pub table_grey_mean: f64,
    /// Peak deviation of the table texture from its mean, grey levels. The
    /// texture is fixed to the table, so it moves in the image exactly as the
    /// table does when the camera moves (0 = a flat table).
    pub table_texture_contrast_grey: f64,
    /// Size of the coarsest texture cell on the table, m; three finer octaves
    /// of half, quarter and eighth that size are added.
    pub table_texture_cell_m: f64,
    /// Seed of the table texture (part of the scene, not of the sensor).
    pub table_texture_seed: u64,
    /// Grey level of rays that miss the table (the room above its horizon).
    pub outside_grey: f64,
    /// Standard deviation of the additive Gaussian pixel noise, grey levels
    /// (0 = off); the result is clamped to 0..=255 and rounded.
    pub noise_sigma_grey: f64,
    /// Seed of the pixel noise; the same seed reproduces the same frames.
    pub noise_seed: u64,
    /// Standard deviation of the Gaussian blur (lens and sensor), px (0 = off).
    pub blur_sigma_px: f64,
    /// Sub-samples per pixel axis where a disc edge crosses a pixel: the
    /// anti-aliasing that keeps blob centroids sub-pixel exact.
    pub supersampling: u32,
    /// Draw the obstacle boxes of the collision geometry (`[truth.collision]`,
    /// else `[model.collision]`) as flat-shaded, depth-tested solids that
    /// hide the features behind them. Boxes lying entirely at or below the
    /// table plane (the table-top obstacle) are not drawn: the textured table
    /// plane already shows them. Default false.
    #[serde(default)]
    pub draw_obstacles: bool,
    /// Grey level of an obstacle face that faces straight up; the other faces
    /// are shaded by Lambert's law under a fixed light (the renderer's
    /// `LIGHT_TOWARD_B`, from above and to the side). Default 120.
    #[serde(default = "default_obstacle_grey")]
    pub obstacle_grey: f64,
    /// The object's body: a box fixed in the object frame, drawn when given
    /// (independently of `draw_obstacles`). The feature discs should lie on or
    /// just above its top face (+z of the object frame): a disc behind a face
    /// is hidden. Default none (no body, as before).
    #[serde(default)]
    pub object_body: Option<BodyBox>,
    /// Bright distractor discs on the top face of every obstacle that stands
    /// above the table plane, at seeded random positions (0 = none, the
    /// default). They are drawn whether or not `draw_obstacles` is set.
    #[serde(default)]
    pub distractors_per_obstacle: u32,
    /// Radius of a distractor disc, m. Default 0.004 (the feature discs').
    #[serde(default = "default_distractor_radius_m")]
    pub distractor_radius_m: f64,
    /// Grey level of a distractor. Default 230 (as bright as the features).
    #[serde(default = "default_distractor_grey")]
    pub distractor_grey: f64,
    /// Seed of the distractor positions (part of the scene). Default 11.
    #[serde(default = "default_distractor_seed")]
    pub distractor_seed: u64,
    /// Amplitude A of the lighting gain g(t) = 1 + A sin(2 pi t / T) that
    /// multiplies the whole noise-free image (t: s since the run start), in
    /// [0, 0.95]; 0 (the default) = constant lighting.
    #[serde(default)]
    pub lighting_drift_fraction: f64,
    /// Period T of the lighting gain, s, in (0, 3600]. Default 10 s.
    #[serde(default = "default_lighting_drift_period_s")]
    pub lighting_drift_period_s: f64,
}

/// A box in the object frame (`[truth.render] object_body`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BodyBox {
    /// Centre in the object frame, m; the box's axes are the object's.
    pub center_m: [f64; 3],
    /// Half edge lengths along the object's x, y, z, m, each in (0, 1].
    pub half_extents_m: [f64; 3],
    /// Grey level of a face that faces straight up (see `obstacle_grey`).
    pub grey: f64,
}

fn default_obstacle_grey() -> f64 {
    120.0
}

fn default_distractor_radius_m() -> f64 {
    0.004
}

fn default_distractor_grey() -> f64 {
    230.0
}

fn default_distractor_seed() -> u64 {
    11
}

fn default_lighting_drift_period_s() -> f64 {
    10.0
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            frame_rate_hz: 30.0,
            disc_radius_m: 0.004,
            disc_grey: 230.0,
            table_height_m: 0.10,
            table_grey_mean: 90.0,
            table_texture_contrast_grey: 25.0,
            table_texture_cell_m: 0.08,
            table_texture_seed: 7,
            outside_grey: 40.0,
            noise_sigma_grey: 2.0,
            noise_seed: 1,
            blur_sigma_px: 0.0,
            supersampling: 4,
            draw_obstacles: false,
            obstacle_grey: default_obstacle_grey(),
            object_body: None,
            distractors_per_obstacle: 0,
            distractor_radius_m: default_distractor_radius_m(),
            distractor_grey: default_distractor_grey(),
            distractor_seed: default_distractor_seed(),
            lighting_drift_fraction: 0.0,
            lighting_drift_period_s: default_lighting_drift_period_s(),
        }
    }
}

/// Largest blur, px: the kernel spans 3 sigma each side.
pub const MAX_BLUR_SIGMA_PX: f64 = 8.0;
/// Largest sub-sampling per axis (256 rays per edge pixel).
pub const MAX_SUPERSAMPLING: u32 = 16;
/// Most distractors per obstacle.
pub const MAX_DISTRACTORS_PER_OBSTACLE: u32 = 64;
/// Largest lighting drift amplitude: the gain stays above 0.05.
pub const MAX_LIGHTING_DRIFT_FRACTION: f64 = 0.95;

impl RenderConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        let k = |name: &str| format!("{key}.{name}");
        c.range(&k("frame_rate_hz"), self.frame_rate_hz, 0.0, 1000.0, true)?;
        c.range(&k("disc_radius_m"), self.disc_radius_m, 0.0, 0.05, true)?;
        c.range(&k("disc_grey"), self.disc_grey, 0.0, 255.0, false)?;
        c.range(&k("table_height_m"), self.table_height_m, -2.0, 2.0, false)?;
        c.range(
            &k("table_grey_mean"),
            self.table_grey_mean,
            0.0,
            255.0,
            false,
        )?;
        // The texture must stay inside the grey range, or clamping would
        // flatten it and shift the mean.
        let headroom = self.table_grey_mean.min(255.0 - self.table_grey_mean);
        c.range(
            &k("table_texture_contrast_grey"),
            self.table_texture_contrast_grey,
            0.0,
            headroom,
            false,
        )?;
        c.range(
            &k("table_texture_cell_m"),
            self.table_texture_cell_m,
            0.001,
            1.0,
            false,
        )?;
        c.range(&k("outside_grey"), self.outside_grey, 0.0, 255.0, false)?;
        c.range(
            &k("noise_sigma_grey"),
            self.noise_sigma_grey,
            0.0,
            64.0,
            false,
        )?;
        c.range(
            &k("blur_sigma_px"),
            self.blur_sigma_px,
            0.0,
            MAX_BLUR_SIGMA_PX,
            false,
        )?;
        if !(1..=MAX_SUPERSAMPLING).contains(&self.supersampling) {
            c.fail(
                &k("supersampling"),
                format!(
                    "{} is out of range, expected 1..={MAX_SUPERSAMPLING}",
                    self.supersampling
                ),
            )?;
        }
        self.validate_clutter(&c, &k)
    }

    /// The optional solids, distractors and lighting drift.
    fn validate_clutter(
        &self,
        c: &Checker<'_>,
        k: &dyn Fn(&str) -> String,
    ) -> Result<(), ConfigError> {
        c.range(&k("obstacle_grey"), self.obstacle_grey, 0.0, 255.0, false)?;
        if let Some(body) = &self.object_body {
            for (i, v) in body.center_m.iter().enumerate() {
                c.range(
                    &k(&format!("object_body.center_m[{i}]")),
                    *v,
                    -1.0,
                    1.0,
                    false,
                )?;
            }
            for (i, v) in body.half_extents_m.iter().enumerate() {
                let key = k(&format!("object_body.half_extents_m[{i}]"));
                c.range(&key, *v, 0.0, 1.0, true)?;
            }
            c.range(&k("object_body.grey"), body.grey, 0.0, 255.0, false)?;
        }
        if self.distractors_per_obstacle > MAX_DISTRACTORS_PER_OBSTACLE {
            c.fail(
                &k("distractors_per_obstacle"),
                format!(
                    "{} is out of range, expected 0..={MAX_DISTRACTORS_PER_OBSTACLE}",
                    self.distractors_per_obstacle
                ),
            )?;
        }
        c.range(
            &k("distractor_radius_m"),
            self.distractor_radius_m,
            0.0,
            0.05,
            true,
        )?;
        c.range(
            &k("distractor_grey"),
            self.distractor_grey,
            0.0,
            255.0,
            false,
        )?;
        c.range(
            &k("lighting_drift_fraction"),
            self.lighting_drift_fraction,
            0.0,
            MAX_LIGHTING_DRIFT_FRACTION,
            false,
        )?;
        c.range(
            &k("lighting_drift_period_s"),
            self.lighting_drift_period_s,
            0.0,
            3600.0,
            true,
        )
    }

    /// The lighting gain g(t) = 1 + A sin(2 pi t / T) at `time_s` since the
    /// run start (1 when the drift is off, and for a non-finite time).
    pub fn lighting_gain(&self, time_s: f64) -> f64 {
        let a = self.lighting_drift_fraction;
        if a == 0.0 || !time_s.is_finite() {
            return 1.0;
        }
        1.0 + a * (std::f64::consts::TAU * time_s / self.lighting_drift_period_s).sin()
    }
}

#[cfg(test)]
#[path = "render_tests.rs"]
mod tests;

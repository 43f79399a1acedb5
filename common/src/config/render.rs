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
/// Every key is required when the table is present; a scenario without the
/// table gets [`RenderConfig::default`].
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
        }
    }
}

/// Largest blur, px: the kernel spans 3 sigma each side.
pub const MAX_BLUR_SIGMA_PX: f64 = 8.0;
/// Largest sub-sampling per axis (256 rays per edge pixel).
pub const MAX_SUPERSAMPLING: u32 = 16;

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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The [truth.render] table recommended for the scenario files.
    const SNIPPET: &str = "\
frame_rate_hz = 30.0
disc_radius_m = 0.004
disc_grey = 230.0
table_height_m = 0.10
table_grey_mean = 90.0
table_texture_contrast_grey = 25.0
table_texture_cell_m = 0.08
table_texture_seed = 7
outside_grey = 40.0
noise_sigma_grey = 2.0
noise_seed = 1
blur_sigma_px = 0.0
supersampling = 4
";

    fn check(config: &RenderConfig) -> Result<(), ConfigError> {
        config.validate(Path::new("s.toml"), "truth.render")
    }

    #[test]
    fn recommended_snippet_parses_to_the_default_and_validates() {
        let parsed: RenderConfig = toml::from_str(SNIPPET).expect("snippet parses");
        assert_eq!(parsed, RenderConfig::default());
        assert!(check(&parsed).is_ok());
    }

    #[test]
    fn unknown_and_missing_keys_are_errors() {
        let extra = format!("{SNIPPET}gamma = 1.0\n");
        assert!(toml::from_str::<RenderConfig>(&extra).is_err());
        let missing = SNIPPET.replace("noise_seed = 1\n", "");
        assert!(toml::from_str::<RenderConfig>(&missing).is_err());
    }

    #[test]
    fn out_of_range_values_name_the_key_and_the_range() {
        let cases: [(&str, RenderConfig); 6] = [
            (
                "disc_radius_m",
                RenderConfig {
                    disc_radius_m: 0.0,
                    ..RenderConfig::default()
                },
            ),
            (
                "noise_sigma_grey",
                RenderConfig {
                    noise_sigma_grey: -1.0,
                    ..RenderConfig::default()
                },
            ),
            (
                "blur_sigma_px",
                RenderConfig {
                    blur_sigma_px: f64::NAN,
                    ..RenderConfig::default()
                },
            ),
            (
                "supersampling",
                RenderConfig {
                    supersampling: 0,
                    ..RenderConfig::default()
                },
            ),
            (
                "table_texture_contrast_grey",
                RenderConfig {
                    table_grey_mean: 240.0,
                    table_texture_contrast_grey: 20.0,
                    ..RenderConfig::default()
                },
            ),
            (
                "frame_rate_hz",
                RenderConfig {
                    frame_rate_hz: 0.0,
                    ..RenderConfig::default()
                },
            ),
        ];
        for (name, config) in cases {
            let e = check(&config).expect_err(name);
            assert_eq!(e.key, format!("truth.render.{name}"), "{e}");
            assert!(e.message.contains("expected"), "{e}");
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
}

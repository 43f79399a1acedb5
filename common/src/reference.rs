//! The taught reference (thesis 1, 6.9, teach-by-showing): the features the
//! tracker found in the reference image. The teach step writes it into the
//! run directory; the controller side reads only this file, never the truth.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, load_toml};
use crate::msg::{Joints, MAX_FEATURES};

/// File name of the reference features inside a run directory.
pub const REFERENCE_FEATURES_FILE: &str = "reference_features.toml";
/// File name of the reference image inside a run directory.
pub const REFERENCE_IMAGE_FILE: &str = "reference.png";
/// Capture metadata written beside a rendered reference image.
pub const REFERENCE_CAPTURE_FILE: &str = "reference_capture.toml";

/// One reference feature.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceFeature {
    /// Object model point (Table 6.4 order, from 0).
    pub model_index: u32,
    pub u_px: f64,
    pub v_px: f64,
}

/// `reference_features.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceFeatures {
    /// The image the features were tracked in.
    pub image: String,
    pub width_px: u32,
    pub height_px: u32,
    pub features: Vec<ReferenceFeature>,
}

/// `reference_capture.toml`: how a reference image was taken. The joint
/// configuration is what the encoders read when the image was shot (in the
/// lab: after the user jogged the robot to the desired pose).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceCapture {
    pub q_rad: Joints,
}

impl ReferenceFeatures {
    /// Reads and checks a reference file (indices unique and below
    /// `model_points`, pixels inside the image).
    pub fn load(path: &Path, model_points: usize) -> Result<Self, ConfigError> {
        let r: ReferenceFeatures = load_toml(path)?;
        if r.features.is_empty() || r.features.len() > MAX_FEATURES {
            return Err(ConfigError::new(
                path,
                "features",
                format!("{} features, expected 1..={MAX_FEATURES}", r.features.len()),
            ));
        }
        let mut seen = vec![false; model_points];
        for (i, f) in r.features.iter().enumerate() {
            let key = format!("features[{i}]");
            let idx = f.model_index as usize;
            if idx >= model_points || seen[idx] {
                return Err(ConfigError::new(
                    path,
                    &format!("{key}.model_index"),
                    format!(
                        "{idx} is out of range or repeated, expected unique indices below {model_points}"
                    ),
                ));
            }
            seen[idx] = true;
            let inside = |v: f64, n: u32| v.is_finite() && v >= 0.0 && v < n as f64;
            if !inside(f.u_px, r.width_px) || !inside(f.v_px, r.height_px) {
                return Err(ConfigError::new(
                    path,
                    &key,
                    format!(
                        "({}, {}) px is outside the {}x{} image",
                        f.u_px, f.v_px, r.width_px, r.height_px
                    ),
                ));
            }
        }
        Ok(r)
    }

    pub fn save(&self, path: &Path) -> Result<(), String> {
        let text = toml::to_string(self).map_err(|e| format!("{}: {e}", path.display()))?;
        let header = "# Reference features of the teach step: what the tracker found in the\n# reference image, by object model point. Read by the controller.\n";
        std::fs::write(path, format!("{header}{text}"))
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> ReferenceFeatures {
        ReferenceFeatures {
            image: REFERENCE_IMAGE_FILE.into(),
            width_px: 1024,
            height_px: 768,
            features: vec![
                ReferenceFeature {
                    model_index: 0,
                    u_px: 500.25,
                    v_px: 300.5,
                },
                ReferenceFeature {
                    model_index: 3,
                    u_px: 10.0,
                    v_px: 700.0,
                },
            ],
        }
    }

    #[test]
    fn reference_round_trips_and_bad_files_name_the_key() {
        let dir = std::env::temp_dir().join(format!("cavs-ref-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join(REFERENCE_FEATURES_FILE);
        sample().save(&path).expect("save");
        assert_eq!(ReferenceFeatures::load(&path, 10).expect("load"), sample());
        let e = ReferenceFeatures::load(&path, 3).expect_err("index 3 of 3 points");
        assert_eq!(e.key, "features[1].model_index", "{e}");
        let mut off = sample();
        off.features[0].u_px = 1024.0;
        off.save(&path).expect("save");
        assert_eq!(
            ReferenceFeatures::load(&path, 10).expect_err("outside").key,
            "features[0]"
        );
    }
}

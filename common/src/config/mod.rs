//! Scenario configuration: strict TOML, validated, with errors that name the
//! file, the key and what was expected (docs/DESIGN.md §6 (truth and model)).

mod collision;
mod faults;
mod motion;
mod mpc;
mod observer;
mod render;
mod schema;
mod tracker;
mod validate;

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

pub use collision::CollisionConfig;
pub use faults::{DelaySpike, FaultConfig, FaultWindow, MAX_DELAY_MS, Occlusion};
pub use motion::{
    MAX_OBJECT_ANGULAR_RATE_RAD_S, MAX_OBJECT_SPEED_M_S, MAX_SCHEDULE_TIME_S, MotionSegment,
    ObjectMotion,
};
pub use mpc::MpcConfig;
pub use observer::{InitialEstimate, ObserverConfig};
pub use render::RenderConfig;
pub use schema::*;
pub use tracker::{ExplicitCorrespondence, PredictionSource, ThresholdPolicy, TrackerConfig};

use crate::geometry::pose_from_spec;

/// Exit code of every process for a configuration error (docs/DESIGN.md §6 (truth and model)).
pub const CONFIG_ERROR_EXIT_CODE: i32 = 2;

/// One bad thing in one file, printable as a single line.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub file: PathBuf,
    /// Dotted key path, e.g. `robot.q_min_rad` (empty if the file as a whole).
    pub key: String,
    /// What is wrong and what was expected.
    pub message: String,
    /// 1-based line of the offending text, when known.
    pub line: Option<usize>,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": key `{}`", self.key)?;
        }
        // toml messages can span lines; the contract is one line.
        let message = self
            .message
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        write!(f, ": {message}")
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    pub fn new(file: &Path, key: &str, message: impl Into<String>) -> Self {
        ConfigError {
            file: file.to_path_buf(),
            key: key.to_string(),
            message: message.into(),
            line: None,
        }
    }

    /// Prints the error as one line on stderr and exits with code 2.
    pub fn exit(&self) -> ! {
        eprintln!("config error: {self}");
        std::process::exit(CONFIG_ERROR_EXIT_CODE)
    }
}

/// Parses TOML text into `T`, reporting the key path of the first error.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    file: &Path,
    text: &str,
) -> Result<T, ConfigError> {
    let deserializer = toml::Deserializer::parse(text).map_err(|e| ConfigError {
        file: file.to_path_buf(),
        key: String::new(),
        message: e.message().to_string(),
        line: e.span().map(|s| line_of(text, s.start)),
    })?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let key = e.path().to_string();
        let inner = e.into_inner();
        ConfigError {
            file: file.to_path_buf(),
            key: if key == "." { String::new() } else { key },
            message: inner.message().to_string(),
            line: inner.span().map(|s| line_of(text, s.start)),
        }
    })
}

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

/// Reads a TOML file into `T` (strict), naming the file in every error.
pub fn load_toml<T: serde::de::DeserializeOwned>(file: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| ConfigError::new(file, "", format!("cannot read the file: {e}")))?;
    parse_toml(file, &text)
}

impl Scenario {
    /// Loads and validates a scenario file.
    pub fn load(file: &Path) -> Result<Scenario, ConfigError> {
        let scenario: Scenario = load_toml(file)?;
        scenario.validate(file)?;
        Ok(scenario)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn parse(file: &Path, text: &str) -> Result<Scenario, ConfigError> {
        let scenario: Scenario = parse_toml(file, text)?;
        scenario.validate(file)?;
        Ok(scenario)
    }

    /// Loads a scenario or prints the one-line error and exits with code 2.
    pub fn load_or_exit(file: &Path) -> Scenario {
        Scenario::load(file).unwrap_or_else(|e| e.exit())
    }
}

impl PoseSpec {
    /// The rigid transform this spec denotes. Validation guarantees that a
    /// loaded scenario's specs parse.
    pub fn to_isometry(&self) -> Result<Isometry3<f64>, String> {
        pose_from_spec(self.xyz_m, &self.rot_deg).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod truth_schedule_tests;

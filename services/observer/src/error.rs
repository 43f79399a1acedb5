//! What the observer refuses: bad construction arguments and bad inputs.
//! Normal situations (too few features, a poor PnP fit, a divergence) are
//! not errors; they are reported in `UpdateReport::outcome`.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObserverError {
    #[error("observer config: {0}")]
    Config(String),
    #[error("camera intrinsics: {0}")]
    Intrinsics(String),
    #[error("object model has {count} points, expected {min}..={max}")]
    ModelSize {
        count: usize,
        min: usize,
        max: usize,
    },
    #[error("object model point {index} is not finite")]
    ModelPoint { index: usize },
    #[error("{got} features given, expected one per model point ({expected})")]
    FeatureCount { expected: usize, got: usize },
    #[error("{what} is not finite")]
    NotFinite { what: &'static str },
    #[error("time step {dt_s} s is not a finite non-negative number")]
    BadStep { dt_s: f64 },
}

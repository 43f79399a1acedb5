//! Why a control step produced no plan.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum MpcError {
    #[error("invalid MPC setting: {0}")]
    InvalidConfig(String),
    #[error("{what}: {got} entries, expected {expected}")]
    DimensionMismatch {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("non-finite input: {0}")]
    NonFinite(&'static str),
    #[error("no feature is measured")]
    NoFeatures,
    #[error("a model point is not in front of the camera at q_k")]
    ModelPointBehindCamera,
    #[error("q_k is outside the joint bounds (joint {joint}); zero velocity is infeasible")]
    StartOutsideBounds { joint: usize },
    #[error("QP solver failed in the first SQP iteration: {0}")]
    Solver(String),
}

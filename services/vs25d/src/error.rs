//! Why the 2 1/2-D pipeline gives no answer: one error type for every stage.

use crate::homography::HomographyMethod;

/// A degenerate or invalid input anywhere in the pipeline (estimation,
/// decomposition, error, law). Never a panic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Vs25dError {
    #[error("{current} current points but {desired} desired points: correspondences must pair up")]
    MismatchedLengths { current: usize, desired: usize },
    #[error("{method:?} homography needs at least {needed} points, got {got}")]
    TooFewPoints {
        method: HomographyMethod,
        needed: usize,
        got: usize,
    },
    #[error("{which} point {index} is not finite")]
    NonFinitePoint { which: &'static str, index: usize },
    #[error("point index {index} is out of range for {len} points")]
    IndexOutOfRange { index: usize, len: usize },
    #[error("plane triple {plane:?} repeats a point")]
    RepeatedPlanePoint { plane: [usize; 3] },
    #[error("plane points {plane:?} are collinear in the {image} image")]
    CollinearPlanePoints {
        plane: [usize; 3],
        image: &'static str,
    },
    #[error("degenerate configuration: {0}")]
    Degenerate(&'static str),
    #[error("no decomposition puts the plane points in front of both cameras (B.3)")]
    NoVisibleSolution,
    #[error("the reference point's depth ratio {what} = {value} is not finite and positive")]
    NonPositiveDepth { what: &'static str, value: f64 },
    #[error("parameter {name} = {value}: expected {expected}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("the control law's output is not finite")]
    NotFinite,
}

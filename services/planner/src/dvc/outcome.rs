//! What the DVC answers, and its input errors.

use common::camera::CameraError;
use thiserror::Error;

use super::{FrustumPlane, MAX_BISECTION_DEPTH, Roi};

/// Which end of the segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentEnd {
    A,
    B,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum DvcError {
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("ROI {roi:?}: expected finite edges with u_min < u_max and v_min < v_max, px")]
    InvalidRoi { roi: Roi },
    #[error("near plane z_min_m = {z_min_m}: expected a finite positive depth")]
    InvalidNearPlane { z_min_m: f64 },
    #[error("object point {index} is {value:?}: expected finite base-frame coordinates, m")]
    NonFinitePoint { index: usize, value: [f64; 3] },
    #[error("no object points: nothing to keep in view")]
    NoPoints,
    #[error("eTc is not finite")]
    NonFiniteCameraPose,
    #[error("bisection depth {max_depth}: expected at most {MAX_BISECTION_DEPTH}")]
    DepthTooLarge { max_depth: u32 },
    #[error("tolerance_m = {tolerance_m}: expected a finite number >= 0")]
    InvalidTolerance { tolerance_m: f64 },
    #[error(
        "segment end {which:?}, joint {joint} (0-based): {value} is not finite, or qb - qa is not"
    )]
    NonFiniteJoints {
        which: SegmentEnd,
        joint: usize,
        value: f64,
    },
}

/// The tightest spot of a configuration: the smallest signed distance over
/// all points and planes, m (negative outside).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margin {
    pub margin_m: f64,
    pub point: usize,
    pub plane: FrustumPlane,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DvcOutcome {
    /// Every point stays in the frustum on all of [qa, qb], by at least
    /// `guaranteed_margin_m` (step 4 of the module doc, after the tolerance).
    Certified { guaranteed_margin_m: f64 },
    /// [0, first_uncertified_t] is certified; beyond it nothing is proven.
    NotCertified { first_uncertified_t: f64 },
    /// Point `point` is outside `plane` (or within the tolerance of it) at q(t),
    /// 0 < t < 1: the segment does leave the view. [0, first_uncertified_t]
    /// is certified.
    LeavesView {
        t: f64,
        point: usize,
        plane: FrustumPlane,
        first_uncertified_t: f64,
    },
    /// Point `point` is outside `plane` (or within the tolerance) at an end.
    EndpointOutside {
        which: SegmentEnd,
        point: usize,
        plane: FrustumPlane,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DvcResult {
    pub outcome: DvcOutcome,
    /// Smallest signed distance over every checked configuration (the ends
    /// and bisection points), m: an upper bound of the true minimum along
    /// the segment, for ranking segments.
    pub min_margin_m: f64,
    /// Eq. 5.13 tests done: 1 without bisection, 0 when an end is outside.
    pub pieces: usize,
}

impl DvcResult {
    pub fn is_certified(&self) -> bool {
        matches!(self.outcome, DvcOutcome::Certified { .. })
    }
}

//! Robot and obstacle geometry: the distance d(q) of eq. 6.43 and the
//! per-joint radius bounds r_j (eq. 6.40).
//!
//! The controller side (`dcc`, on the model's geometry) measures distance
//! with [`distance`]: exact f64 segment/box and box/box, written here because
//! parry3d's `query::distance` can overestimate between parallel box faces
//! (README, "Collision distances"). The truth side (`sim::clearance`) measures
//! the simulated world with independent code, so the two do not share a bug.

pub mod distance;
mod model;
mod radius;

pub use model::{
    ClearanceReport, CollisionModel, DISTANCE_TOLERANCE_M, Obstacle, PartShape, RobotPart,
};

/// Why a collision model cannot be built from its configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CollisionModelError {
    #[error("pose of `{name}` does not parse: {message}")]
    BadPose { name: String, message: String },
    #[error("`{name}` is fixed in DH frame {frame}, expected 0..=6")]
    BadFrame { name: String, frame: usize },
    #[error("obstacle `{obstacle}` excludes `{part}`, which is not a robot part")]
    UnknownPart { obstacle: String, part: String },
    #[error("`{name}` has a non-positive or non-finite size or radius")]
    BadSize { name: String },
}

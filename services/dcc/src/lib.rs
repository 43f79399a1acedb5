//! Collision service library: robot-obstacle distances d(q) (parry3d), per-joint
//! radius bounds r_j, the dynamic collision check of eq. 6.43 and the
//! collision-free joint boxes found by bisection (thesis 5.5.2, 6.6, 6.8.2).
//!
//! Pure computation: no I/O, no global state.

mod check;
mod convert;
mod model;
mod radius;

pub use check::{BoxResult, JointBox, PlanCertificate, segment_is_free};
pub use model::{ClearanceReport, CollisionModel, DISTANCE_TOLERANCE_M};

/// Why a collision model cannot be built from its configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DccError {
    #[error("pose of `{name}` does not parse: {message}")]
    BadPose { name: String, message: String },
    #[error("`{name}` is fixed in DH frame {frame}, expected 0..=6")]
    BadFrame { name: String, frame: usize },
    #[error("obstacle `{obstacle}` excludes `{part}`, which is not a robot part")]
    UnknownPart { obstacle: String, part: String },
    #[error("`{name}` has a non-positive or non-finite size or radius")]
    BadSize { name: String },
}

#[cfg(test)]
mod tests;

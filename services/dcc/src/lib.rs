//! Collision service library: robot-obstacle distances d(q) (exact, f64), per-joint
//! radius bounds r_j, the dynamic collision check of eq. 6.43 and the
//! collision-free joint boxes found by bisection (thesis 5.5.2, 6.6, 6.8.2).
//!
//! Pure computation: no I/O, no global state.

mod check;
mod service;

pub use check::{
    BoxResult, DynamicCollisionCheck, JointBox, PlanCertificate, centred_box_share, segment_is_free,
};
pub use common::collision::{
    ClearanceReport, CollisionModel, CollisionModelError as DccError, DISTANCE_TOLERANCE_M,
};
pub use service::{RequestError, answer, validate};

#[cfg(test)]
mod tests;

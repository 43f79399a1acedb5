//! The pure parts of the simulated camera process (thesis 6.9.1): which
//! joint state the robot had at the exposure instant, and when the next
//! frame is due, and what the world's timed events (object motion, injected
//! faults) do to a frame. The rendering itself is `sim::render`; the true camera pose
//! is `common::robot::ArmModel::camera_pose` with the true eTc. `main.rs`
//! wires these to the bus and the clock.

pub mod exposure;
pub mod frame_clock;
pub mod frame_plan;

pub use exposure::{ExposureInterpolator, HISTORY_SAMPLES, JointSample, MAX_GAP_NS};
pub use frame_clock::FrameClock;
pub use frame_plan::{FramePlan, WorldEvents};

#[cfg(test)]
mod tests;

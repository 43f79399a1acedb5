//! joint-server library: the 1 kHz real-time side of cavs (thesis 6.9.1,
//! docs/DESIGN.md §7 (joint server)), pure and clock-free (times are passed in as
//! CLOCK_MONOTONIC nanoseconds).
//!
//! - [`safety`]: limits and command validation;
//! - [`rejection`]: the reasons a command is refused;
//! - [`braking`]: the minimum-jerk stop law and its duration search;
//! - [`commander`]: one publisher commands the arm at a time;
//! - [`encoders`]: the simulated arm's encoders, read by a restarted server;
//! - [`interpolator`]: the reference state machine the loop steps every
//!   cycle (hold, segment, coast, brake, watchdog);
//!
//! The quintic segments themselves (shared with `jog`) are
//! `common::trajectory`; the simulated drives the reference feeds live in
//! `sim::plant`.

pub mod braking;
pub mod commander;
pub mod encoders;
pub mod interpolator;
pub mod rejection;
pub mod safety;
mod time_point;

#[cfg(test)]
mod interpolator_tests;
#[cfg(test)]
mod safety_tests;

pub use common::trajectory::{Extrema, JointRef, Quintic};
pub use interpolator::{BrakeReason, InitError, Interpolator, State};
pub use safety::{Limits, Rejection, check_fresh, validate_command};

pub use common::msg::JOINTS;

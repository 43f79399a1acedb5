//! The rules every controller ends and pauses by, whatever its law: task
//! completion (the RMS pixel error held below a threshold), a stall (no
//! progress for a window), and the wait for a missing input. Pure: the
//! caller feeds times; the controller runtime and the MPC use them alike.

mod finish;
mod hold;
mod stall;

pub use finish::{FinishDetector, rms_px};
pub use hold::{HoldStep, InputHold};
pub use stall::StallDetector;

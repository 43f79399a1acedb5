//! MPC visual servo controller (thesis 6.2-6.5, 6.8): a pure library.
//!
//! Per control step k, [`MpcController::step`] minimises eq. 6.24 over the
//! joint positions q(1|k)..q(Nc|k) (velocity held past Nc) by a bounded SQP:
//! each iteration linearises the predicted features with the analytic pixel
//! Jacobians, solves a Clarabel QP with hard joint-position, joint-velocity
//! and optional DCC box rows (6.16, 6.17, 6.62) and elastic FOV rows
//! (6.18, 6.19, exact L1 slack), and line-searches the elastic merit.
//! The prediction moves the object at the observer's estimated twist
//! (thesis 4.3). For a vision interruption (thesis 7.3.1) it holds the
//! coast's predicted features, the search path and the loss state machine.
//! No I/O, no clocks: the time budget is a caller's closure.

mod coast;
mod controller;
mod cost;
mod elastic;
mod error;
mod horizon;
mod object_motion;
pub mod path_plan;
mod prediction;
mod qp;
mod search_path;
mod vision_loss;

#[cfg(test)]
mod tests;

pub use coast::predicted_features;
pub use common::control::{FinishDetector, StallDetector, rms_px};
pub use controller::{ActiveConstraints, JointBox, MpcController, StepInputs, StepOutput};
pub use cost::FovBox;
pub use error::MpcError;
pub use horizon::Horizon;
pub use object_motion::{ObjectEstimate, ObjectTwist};
pub use prediction::{FeatureJacobians, PredictionModel};
pub use search_path::{JointHistory, SearchPath};
pub use vision_loss::{VisionLoss, VisionStep};

//! What the controller's loop is given: its settings from the scenario and
//! the command line, and its bus ports.

use std::time::Duration;

use crate::follow::PlanSettings;
use common::bus::{Client, CollisionCheck, Publisher};
use common::config::MpcConfig;
use common::msg::{ControlStatus, Features, JointCommand, JointState, PoseEstimate};
use common::trajectory::CommandLimits;
use nalgebra::Isometry3;

/// Everything the loop needs besides the controller.
pub struct Settings {
    pub ns: String,
    pub config: MpcConfig,
    pub desired_px: Vec<[f64; 2]>,
    pub rough_b_t_o: Isometry3<f64>,
    pub use_dcc: bool,
    pub dcc_timeout: Duration,
    pub budget_fraction: f64,
    /// Stop when the feature error has not improved for this long, s.
    pub stall_window_s: f64,
    /// What the joint server accepts (it checks the whole segment).
    pub limits: CommandLimits,
    /// Plan-then-servo, and how long a blocked route is watched before a
    /// plan is asked for, s.
    pub planning: PlanSettings,
    pub blocked_window_s: f64,
    /// No progress for this long without any collision box binding is a
    /// local minimum of the image cost (e.g. a 180 deg turn about the
    /// optical axis): a plan is asked for too, s.
    pub local_minimum_window_s: f64,
    /// How long the arm waits at rest for a missing input, s.
    pub input_wait_s: f64,
}

pub struct Ports {
    pub joint_state: common::bus::Subscriber<JointState>,
    pub features: common::bus::Subscriber<Features>,
    pub pose: common::bus::Subscriber<PoseEstimate>,
    pub dcc: Option<Client<CollisionCheck>>,
    pub command: Publisher<JointCommand>,
    pub control: Publisher<ControlStatus>,
}

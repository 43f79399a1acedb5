//! `{ns}/control/status`: one message per control step of whichever
//! controller drives the arm (mpc, ibvs, a user's own), so that the recorder,
//! the run summary and the launcher read every controller the same way.

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

use super::{Header, Joints, TEXT_BYTES};

/// Values of [`ControlStatus::state`].
pub mod control_state {
    /// Waiting for the first features, joint state or reference.
    pub const WAITING: u32 = 0;
    /// Servoing.
    pub const SERVOING: u32 = 1;
    /// The feature error stayed below the threshold for the hold time.
    pub const CONVERGED: u32 = 2;
    /// No features for longer than the vision timeout: stopped in place.
    pub const STOPPED_VISION_LOST: u32 = 3;
    /// The QP had no solution: stopped in place.
    pub const STOPPED_INFEASIBLE: u32 = 4;
    /// The collision service found the arm in collision, or did not answer.
    pub const STOPPED_COLLISION: u32 = 5;
    /// Any other reason the controller stopped the arm (see `reason`).
    pub const STOPPED_FAULT: u32 = 6;
    /// At rest, waiting for the planner's answer (thesis ch. 5, 6.7.5).
    pub const PLANNING: u32 = 7;
    /// Executing a planned joint path, segment by segment; servoing follows.
    pub const FOLLOWING_PATH: u32 = 8;

    /// Short name of a state, for logs and the run summary.
    pub fn name(state: u32) -> &'static str {
        match state {
            WAITING => "waiting",
            SERVOING => "servoing",
            CONVERGED => "converged",
            STOPPED_VISION_LOST => "stopped: vision lost",
            STOPPED_INFEASIBLE => "stopped: QP infeasible",
            STOPPED_COLLISION => "stopped: collision check",
            STOPPED_FAULT => "stopped: fault",
            PLANNING => "planning",
            FOLLOWING_PATH => "following path",
            _ => "unknown",
        }
    }

    /// True for the states a controller ends in.
    pub fn is_final(state: u32) -> bool {
        (CONVERGED..=STOPPED_FAULT).contains(&state)
    }
}

/// Bits of [`ControlStatus::active_flags`]: constraint kinds binding at the plan.
pub mod active_constraint {
    pub const JOINT_LIMIT: u32 = 1 << 0;
    pub const VELOCITY_LIMIT: u32 = 1 << 1;
    /// The DCC box (eq. 6.62) bounds the plan.
    pub const DCC_BOX: u32 = 1 << 2;
    /// A predicted feature at the FOV margin.
    pub const FOV: u32 = 1 << 3;
    /// The plan uses FOV slack (elastic rows violated).
    pub const FOV_SLACK: u32 = 1 << 4;
}

/// One control step's report (`{ns}/control/status`).
#[derive(Debug, Clone, Copy, ZeroCopySend, PlacementDefault, Serialize, Deserialize)]
#[type_name("cavs::ControlStatus")]
#[repr(C)]
pub struct ControlStatus {
    /// `origin_ns` is the exposure of the features the step used.
    pub header: Header,
    /// Control step k.
    pub step: u64,
    /// One of [`control_state`].
    pub state: u32,
    /// [`active_constraint`] bits.
    pub active_flags: u32,
    /// Wall time of the control law (SQP, or the IBVS law), ns.
    pub solve_ns: u64,
    /// Time spent waiting for the collision service, ns (0 if not used).
    pub dcc_ns: u64,
    pub sqp_iterations: u32,
    /// [`super::collision_verdict`] of the step's plan, or `u32::MAX` if unchecked.
    pub dcc_verdict: u32,
    /// Cost of the plan (eq. 6.24 for the MPC), or NaN.
    pub cost: f64,
    /// RMS of |p_k - p_d| over the measured features, px.
    pub rms_px: f64,
    /// Model clearance d(q_k) from the collision service, m (NaN if unchecked).
    pub clearance_m: f64,
    /// Measured features used at this step.
    pub features_used: u32,
    pub _pad: u32,
    /// The DCC box the plan was bounded by (valid when `DCC_BOX` is set), rad.
    pub box_min_rad: Joints,
    pub box_max_rad: Joints,
    /// The commanded target q(1|k), rad.
    pub q_target_rad: Joints,
    /// Why the controller stopped, or the last warning.
    #[serde(with = "BigArray")]
    pub reason: [u8; TEXT_BYTES],
}

impl Default for ControlStatus {
    /// Nothing known: NaN for the measured quantities, no DCC verdict.
    fn default() -> Self {
        ControlStatus {
            header: Header::default(),
            step: 0,
            state: control_state::WAITING,
            active_flags: 0,
            solve_ns: 0,
            dcc_ns: 0,
            sqp_iterations: 0,
            dcc_verdict: u32::MAX,
            cost: f64::NAN,
            rms_px: f64::NAN,
            clearance_m: f64::NAN,
            features_used: 0,
            _pad: 0,
            box_min_rad: [f64::NAN; 6],
            box_max_rad: [f64::NAN; 6],
            q_target_rad: [f64::NAN; 6],
            reason: [0; TEXT_BYTES],
        }
    }
}

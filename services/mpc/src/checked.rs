//! One control step's plan, checked by the collision service (eq. 6.43) and
//! re-solved inside the certified joint box when it is not free (eq. 6.62),
//! and why the arm must stop when that fails.

use std::time::Duration;

use common::bus::{Client, CollisionCheck};
use common::msg::{CollisionRequest, MAX_PLAN_STEPS, collision_verdict, control_state};
use common::timing::now_ns;
use mpc::{JointBox, MpcController, MpcError, StepInputs, StepOutput};

/// How a step ended when the arm must stop.
pub struct Stop {
    pub state: u32,
    pub reason: String,
    /// The last measured RMS feature error, px (NaN if unknown).
    pub rms_px: f64,
}

impl Stop {
    pub fn new(state: u32, reason: impl Into<String>) -> Self {
        Stop {
            state,
            reason: reason.into(),
            rms_px: f64::NAN,
        }
    }

    pub fn at_rms(mut self, rms_px: f64) -> Self {
        self.rms_px = rms_px;
        self
    }
}

/// A step's plan with what the collision service said about it.
pub struct Planned {
    pub output: StepOutput,
    pub dcc_verdict: u32,
    pub dcc_ns: u64,
    pub clearance_m: f64,
    pub joint_box: Option<JointBox>,
}

/// One MPC step, checked by the collision service and re-solved inside its
/// box when only part of the first step is certified (eq. 6.62).
pub fn plan(
    controller: &mut MpcController,
    inputs: &StepInputs<'_>,
    dcc: Option<&Client<CollisionCheck>>,
    timeout: Duration,
    origin_ns: u64,
) -> Result<Planned, Stop> {
    let output = controller.step(inputs).map_err(step_stop)?;
    let Some(client) = dcc else {
        return Ok(Planned {
            output,
            dcc_verdict: u32::MAX,
            dcc_ns: 0,
            clearance_m: f64::NAN,
            joint_box: None,
        });
    };
    let mut request = CollisionRequest {
        q_current_rad: inputs.q_rad,
        ..CollisionRequest::default()
    };
    let steps = output.predicted_q_rad.len().min(MAX_PLAN_STEPS);
    request.steps = steps as u32;
    request.plan_rad[..steps].copy_from_slice(&output.predicted_q_rad[..steps]);
    let asked = now_ns();
    let response = client.call(&request, origin_ns, timeout).map_err(|e| {
        Stop::new(
            control_state::STOPPED_COLLISION,
            format!("collision service: {e}"),
        )
    })?;
    let dcc_ns = now_ns() - asked;
    match response.verdict {
        collision_verdict::FREE => Ok(Planned {
            output,
            dcc_verdict: response.verdict,
            dcc_ns,
            clearance_m: response.clearance_m,
            joint_box: None,
        }),
        collision_verdict::BOUNDED => {
            let joint_box = JointBox {
                q_min_rad: response.box_min_rad,
                q_max_rad: response.box_max_rad,
            };
            let bounded = StepInputs {
                extra_bounds: Some(&joint_box),
                ..*inputs
            };
            let output = controller.step(&bounded).map_err(step_stop)?;
            Ok(Planned {
                output,
                dcc_verdict: response.verdict,
                dcc_ns,
                clearance_m: response.clearance_m,
                joint_box: Some(joint_box),
            })
        }
        _ => Err(Stop::new(
            control_state::STOPPED_COLLISION,
            format!(
                "model clearance {:.4} m is within the safety margin: the arm must not move",
                response.clearance_m
            ),
        )),
    }
}

pub fn step_stop(e: MpcError) -> Stop {
    let state = match e {
        MpcError::Solver(_) => control_state::STOPPED_INFEASIBLE,
        _ => control_state::STOPPED_FAULT,
    };
    Stop::new(state, format!("MPC step: {e}"))
}

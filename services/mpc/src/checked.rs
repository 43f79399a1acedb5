//! One control step's plan, checked by the collision service (eq. 6.43) and
//! re-solved inside the certified joint box when it is not free (eq. 6.62),
//! and why the arm must stop when that fails.
//!
//! The collision service is asked first, before the step is solved, for the
//! box centred on q_k that every first step the velocity limits allow stays
//! in; it answers while the controller solves. A first step inside the box
//! it certified is certified (the box keeps the margin everywhere), so the
//! plan's own round trip is only needed when the box was shrunk below the
//! step (near obstacles). docs/DESIGN.md §8 (collision).

use std::time::Duration;

use common::bus::{BusError, Client, CollisionCheck, Pending};
use common::msg::{
    CollisionRequest, CollisionResponse, MAX_PLAN_STEPS, collision_request_kind, collision_verdict,
    control_state,
};
use common::timing::now_ns;
use mpc::{JointBox, MpcController, MpcError, StepInputs, StepOutput};

/// The first step's reach is padded by this factor in the box request, so
/// that a step at the velocity limit (within the QP's tolerance) is inside.
const BOX_REACH_PAD: f64 = 1.01;

/// Asks the collision service for the box around `q_rad` holding every first
/// step the controller can plan at `velocity_scale` of its limits (it
/// answers while the step is solved).
pub fn ask_first_step_box<'c>(
    client: &'c Client<CollisionCheck>,
    controller: &MpcController,
    q_rad: &[f64; 6],
    velocity_scale: f64,
    origin_ns: u64,
) -> Result<Pending<'c, CollisionCheck>, BusError> {
    let reach = controller
        .first_step_reach_rad()
        .map(|r| r * velocity_scale);
    ask_box(client, q_rad, &reach, origin_ns)
}

/// Asks for the box around `q_rad` with half-widths `reach_rad` (padded).
fn ask_box<'c>(
    client: &'c Client<CollisionCheck>,
    q_rad: &[f64; 6],
    reach_rad: &[f64; 6],
    origin_ns: u64,
) -> Result<Pending<'c, CollisionCheck>, BusError> {
    let request = CollisionRequest {
        q_current_rad: *q_rad,
        kind: collision_request_kind::BOX,
        box_half_rad: reach_rad.map(|r| r * BOX_REACH_PAD),
        ..CollisionRequest::default()
    };
    client.send(&request, origin_ns)
}

/// How the collision service certified a move that is not an MPC plan.
pub struct CheckedMove {
    /// The first target, moved into the certified box if only that was free, rad.
    pub q_target_rad: [f64; 6],
    pub dcc_verdict: u32,
    pub clearance_m: f64,
    /// Time waited for the answers, ns.
    pub dcc_ns: u64,
}

/// Certifies the first step of a joint path (`steps[0]` first) from `q_rad`
/// the way a plan's is ([`plan`]): the box around `q_rad` reaching
/// `reach_rad`, then if that does not hold the step the path itself as a
/// `PLAN`; `BOUNDED` clamps the step into the box it certifies (the box is
/// convex and holds `q_rad`, so the straight move stays in it).
pub fn check_move(
    client: &Client<CollisionCheck>,
    q_rad: &[f64; 6],
    reach_rad: &[f64; 6],
    steps: &[[f64; 6]],
    timeout: Duration,
    origin_ns: u64,
) -> Result<CheckedMove, Stop> {
    let first = *steps.first().unwrap_or(q_rad);
    let asked = now_ns();
    let waited = |asked: u64| now_ns().saturating_sub(asked);
    let boxed = ask_box(client, q_rad, reach_rad, origin_ns)
        .and_then(|p| p.wait(timeout))
        .map_err(|e| collision_stop(&e))?;
    if box_holds(&boxed, &first) {
        return Ok(CheckedMove {
            q_target_rad: first,
            dcc_verdict: collision_verdict::FREE,
            clearance_m: boxed.clearance_m,
            dcc_ns: waited(asked),
        });
    }
    let mut request = CollisionRequest {
        q_current_rad: *q_rad,
        ..CollisionRequest::default()
    };
    let n = steps.len().min(MAX_PLAN_STEPS);
    request.steps = n as u32;
    request.plan_rad[..n].copy_from_slice(&steps[..n]);
    let response = client
        .call(&request, origin_ns, timeout)
        .map_err(|e| collision_stop(&e))?;
    let q_target_rad = match response.verdict {
        collision_verdict::FREE => first,
        collision_verdict::BOUNDED => core::array::from_fn(|j| {
            first[j].clamp(response.box_min_rad[j], response.box_max_rad[j])
        }),
        _ => return Err(in_collision(response.clearance_m)),
    };
    Ok(CheckedMove {
        q_target_rad,
        dcc_verdict: response.verdict,
        clearance_m: response.clearance_m,
        dcc_ns: waited(asked),
    })
}

fn in_collision(clearance_m: f64) -> Stop {
    Stop::new(
        control_state::STOPPED_COLLISION,
        format!(
            "model clearance {clearance_m:.4} m is within the safety margin: the arm must not move"
        ),
    )
}

/// Whether `response` certified a box that holds `q`.
fn box_holds(response: &CollisionResponse, q: &[f64; 6]) -> bool {
    let certified = matches!(
        response.verdict,
        collision_verdict::FREE | collision_verdict::BOUNDED
    );
    certified && (0..6).all(|j| response.box_min_rad[j] <= q[j] && q[j] <= response.box_max_rad[j])
}

/// How a step ended when the arm must stop.
pub struct Stop {
    pub state: u32,
    pub reason: String,
    /// The last measured RMS feature error, px (NaN if unknown).
    pub rms_px: f64,
    /// A missing service, not a verdict: the arm may wait at rest for it.
    pub retryable: bool,
}

impl Stop {
    pub fn new(state: u32, reason: impl Into<String>) -> Self {
        Stop {
            state,
            reason: reason.into(),
            rms_px: f64::NAN,
            retryable: false,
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
    /// Time the step waited for collision answers, ns.
    pub dcc_ns: u64,
    /// The first step was certified by the box asked for before solving.
    pub by_box: bool,
    pub clearance_m: f64,
    pub joint_box: Option<JointBox>,
}

/// One MPC step, checked by the collision service and re-solved inside its
/// box when only part of the first step is certified (eq. 6.62). `asked`:
/// the answer to [`ask_first_step_box`], sent before the step.
pub fn plan(
    controller: &mut MpcController,
    inputs: &StepInputs<'_>,
    dcc: Option<(&Client<CollisionCheck>, Option<Pending<'_, CollisionCheck>>)>,
    timeout: Duration,
    origin_ns: u64,
) -> Result<Planned, Stop> {
    let output = controller.step(inputs).map_err(step_stop)?;
    let Some((client, asked)) = dcc else {
        return Ok(Planned {
            output,
            dcc_verdict: u32::MAX,
            dcc_ns: 0,
            by_box: false,
            clearance_m: f64::NAN,
            joint_box: None,
        });
    };
    let waited = now_ns();
    let boxed = match asked.map(|p| p.wait(timeout)) {
        Some(Ok(response)) => Some(response),
        Some(Err(e)) => return Err(collision_stop(&e)),
        None => None,
    };
    let box_wait_ns = now_ns() - waited;
    if let Some(response) = boxed.filter(|r| box_holds(r, &output.q_target_rad)) {
        return Ok(Planned {
            output,
            dcc_verdict: collision_verdict::FREE,
            dcc_ns: box_wait_ns,
            by_box: true,
            clearance_m: response.clearance_m,
            joint_box: None,
        });
    }
    let mut request = CollisionRequest {
        q_current_rad: inputs.q_rad,
        ..CollisionRequest::default()
    };
    let steps = output.predicted_q_rad.len().min(MAX_PLAN_STEPS);
    request.steps = steps as u32;
    request.plan_rad[..steps].copy_from_slice(&output.predicted_q_rad[..steps]);
    let asked = now_ns();
    let response = client
        .call(&request, origin_ns, timeout)
        .map_err(|e| collision_stop(&e))?;
    let dcc_ns = box_wait_ns + (now_ns() - asked);
    match response.verdict {
        collision_verdict::FREE => Ok(Planned {
            output,
            dcc_verdict: response.verdict,
            dcc_ns,
            by_box: false,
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
                by_box: false,
                clearance_m: response.clearance_m,
                joint_box: Some(joint_box),
            })
        }
        _ => Err(in_collision(response.clearance_m)),
    }
}

/// The collision service did not answer: it may be restarting.
pub fn collision_stop(e: &BusError) -> Stop {
    Stop {
        retryable: true,
        ..Stop::new(
            control_state::STOPPED_COLLISION,
            format!("collision service: {e}"),
        )
    }
}

pub fn step_stop(e: MpcError) -> Stop {
    let state = match e {
        MpcError::Solver(_) => control_state::STOPPED_INFEASIBLE,
        _ => control_state::STOPPED_FAULT,
    };
    Stop::new(state, format!("MPC step: {e}"))
}

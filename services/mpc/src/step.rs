//! One checked MPC step on the bus, shared by servoing on measured features
//! and coasting on predicted ones: the collision box asked before solving,
//! the plan checked (checked.rs), the first-step velocity commanded; and
//! what a missing input does (hold the arm at rest, then stop).

use common::bus::BusError;
use common::msg::{ControlStatus, JointState, control_state};
use common::timing::now_ns;
use common::trajectory::{JointRef, SegmentCommand, velocity_command};
use mpc::{MpcController, StepInputs};

use crate::checked::{Planned, Stop, ask_first_step_box, collision_stop, plan};
use crate::report::{halt, stop};
use crate::run::{Ports, Settings};
use common::control::{HoldStep, InputHold};

/// How the steps' first moves were certified, logged when the loop ends.
#[derive(Default)]
pub struct CollisionTally {
    steps: u64,
    by_box: u64,
}

impl Drop for CollisionTally {
    fn drop(&mut self) {
        if self.steps > 0 {
            tracing::info!(
                "collision answers: {} of {} steps certified by the box asked before solving, {} by their plan",
                self.by_box,
                self.steps,
                self.steps - self.by_box
            );
        }
    }
}

/// What a step came to.
pub enum StepEnd {
    /// Planned and commanded.
    Commanded {
        planned: Box<Planned>,
        command: SegmentCommand,
        /// Wall time of the step, collision answers included, ns.
        solve_ns: u64,
    },
    /// An input is missing: the arm is held at rest (or stays so).
    Held,
    /// Stopped for good with this exit code.
    Exit(i32),
}

/// The loop's parts a step needs.
pub struct StepContext<'a> {
    pub ports: &'a Ports,
    pub s: &'a Settings,
    pub dcc_hold: &'a mut InputHold,
    pub tally: &'a mut CollisionTally,
    pub step_k: u64,
    /// When the step started (the loop's clock), ns.
    pub now_ns: u64,
    /// Exposure of the features the step answers, ns.
    pub origin_ns: u64,
}

/// Plans one step from `js`'s reference, checks it with the collision
/// service (if used) and commands its first-step velocity.
pub fn control_step(
    cx: &mut StepContext<'_>,
    controller: &mut MpcController,
    js: &JointState,
    inputs: &StepInputs<'_>,
) -> Result<StepEnd, BusError> {
    let (ports, s) = (cx.ports, cx.s);
    let dt_s = s.config.dt_s;
    // Asked before solving, answered while the step is solved.
    let dcc = match ports.dcc.as_ref() {
        Some(client) => {
            let q = &js.q_ref_rad;
            match ask_first_step_box(client, controller, q, inputs.velocity_scale, cx.origin_ns) {
                Ok(pending) => Some((client, Some(pending))),
                Err(e) => {
                    let why = collision_stop(&e);
                    return Ok(held_or_exit(cx, Some(js), why));
                }
            }
        }
        None => None,
    };
    let outcome = plan(controller, inputs, dcc, s.dcc_timeout, cx.origin_ns);
    if let Ok(p) = &outcome {
        cx.tally.steps += 1;
        cx.tally.by_box += u64::from(p.by_box);
    }
    let solve_ns = now_ns() - cx.now_ns;
    let planned = match outcome {
        Ok(p) => {
            if let Some(held_s) = cx.dcc_hold.resumed(cx.now_ns) {
                tracing::info!("the collision service answers again after {held_s:.1} s: resuming");
            }
            p
        }
        Err(why) if why.retryable => return Ok(held_or_exit(cx, Some(js), why)),
        Err(why) => {
            let rms = mpc::rms_px(inputs.measured_px, inputs.desired_px).unwrap_or(f64::NAN);
            let code = stop(ports, &s.limits, Some(js), dt_s, cx.step_k, why.at_rms(rms));
            return Ok(StepEnd::Exit(code));
        }
    };
    let out = &planned.output;
    // The planned first-step velocity qdot(0|k), blended in from the
    // reference's current state so the segment never overshoots a limit.
    let v: [f64; 6] = core::array::from_fn(|j| (out.q_target_rad[j] - js.q_ref_rad[j]) / dt_s);
    let Some(command) = command_velocity(cx, js, &v)? else {
        return Ok(StepEnd::Exit(1));
    };
    Ok(StepEnd::Commanded {
        planned: Box::new(planned),
        command,
        solve_ns,
    })
}

/// Commands velocity `v_rad_s` from `js`'s reference over one controller
/// step; `None` (after stopping the arm) if no segment can be formed.
pub fn command_velocity(
    cx: &StepContext<'_>,
    js: &JointState,
    v_rad_s: &[f64; 6],
) -> Result<Option<SegmentCommand>, BusError> {
    let (ports, s) = (cx.ports, cx.s);
    let dt_s = s.config.dt_s;
    let current = JointRef {
        q: js.q_ref_rad,
        qd: js.qd_ref_rad_s,
        qdd: js.qdd_ref_rad_s2,
    };
    let Some(command) = velocity_command(&current, v_rad_s, dt_s, &s.limits) else {
        let why = Stop::new(control_state::STOPPED_FAULT, "non-finite plan");
        stop(ports, &s.limits, Some(js), dt_s, cx.step_k, why);
        return Ok(None);
    };
    let now = cx.now_ns;
    ports.command.publish_with(cx.origin_ns, |c| {
        c.header.input_ns = now;
        c.q_target_rad = command.q_target_rad;
        c.qd_target_rad_s = command.qd_target_rad_s;
        c.duration_s = command.duration_s;
    })?;
    Ok(Some(command))
}

/// [`hold_or_stop`] with the collision service's hold, as a [`StepEnd`].
pub fn held_or_exit(cx: &mut StepContext<'_>, js: Option<&JointState>, why: Stop) -> StepEnd {
    match hold_or_stop(cx.ports, cx.s, cx.dcc_hold, js, cx.step_k, why) {
        Some(code) => StepEnd::Exit(code),
        None => StepEnd::Held,
    }
}

/// An input is missing: the arm is stopped the first time (the run goes on,
/// state `WAITING` with the reason), and once the wait has passed the
/// controller stops for good: `Some(exit code)`.
pub fn hold_or_stop(
    ports: &Ports,
    s: &Settings,
    hold: &mut InputHold,
    joint: Option<&JointState>,
    step: u64,
    why: Stop,
) -> Option<i32> {
    match hold.missing(now_ns()) {
        HoldStep::Started => {
            tracing::warn!(
                "{}: holding the arm at rest for up to {:.1} s",
                why.reason,
                s.input_wait_s
            );
            if let Some(js) = joint {
                halt(ports, &s.limits, js, s.config.dt_s);
            }
            let _ = ports.control.publish_with(0, |c| {
                *c = ControlStatus {
                    header: c.header,
                    step,
                    state: control_state::WAITING,
                    ..ControlStatus::default()
                };
                common::msg::write_text(&mut c.reason, &format!("holding: {}", why.reason));
            });
            None
        }
        HoldStep::Holding => None,
        HoldStep::Expired { waited_s } => {
            let reason = format!("{}; held {waited_s:.1} s at rest for it", why.reason);
            let dt_s = s.config.dt_s;
            Some(stop(
                ports,
                &s.limits,
                joint,
                dt_s,
                step,
                Stop { reason, ..why },
            ))
        }
    }
}

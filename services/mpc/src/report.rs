//! What the controller tells the others: the per-step `control/status`,
//! and the final stop command with its reason.

use common::bus::BusError;
use common::msg::{ControlStatus, JointState, active_constraint, control_state, write_text};
use common::trajectory::{CommandLimits, JointRef, SegmentCommand, stop_command};

use crate::checked::{Planned, Stop};
use crate::run::Ports;

pub fn fill_status(
    c: &mut ControlStatus,
    step: u64,
    state: u32,
    p: &Planned,
    solve_ns: u64,
    measured: &[Option<[f64; 2]>],
) {
    let out = &p.output;
    let a = &out.active;
    let mut flags = 0;
    for (on, bit) in [
        (a.joint_limit, active_constraint::JOINT_LIMIT),
        (a.velocity_limit, active_constraint::VELOCITY_LIMIT),
        (a.extra_bounds, active_constraint::DCC_BOX),
        (a.fov, active_constraint::FOV),
        (a.fov_slack, active_constraint::FOV_SLACK),
    ] {
        if on {
            flags |= bit;
        }
    }
    c.step = step;
    c.state = state;
    c.active_flags = flags;
    c.solve_ns = solve_ns - p.dcc_ns;
    c.dcc_ns = p.dcc_ns;
    c.sqp_iterations = out.iterations;
    c.dcc_verdict = p.dcc_verdict;
    c.cost = out.cost;
    c.rms_px = out.rms_px;
    c.clearance_m = p.clearance_m;
    c.features_used = measured.iter().filter(|m| m.is_some()).count() as u32;
    if let Some(b) = &p.joint_box {
        c.box_min_rad = b.q_min_rad;
        c.box_max_rad = b.q_max_rad;
    }
    c.q_target_rad = out.q_target_rad;
    write_text(&mut c.reason, "");
}

/// What one commanded step reports on `control/status`.
pub struct StepReport<'a> {
    pub step: u64,
    pub state: u32,
    pub planned: &'a Planned,
    pub solve_ns: u64,
    pub measured: &'a [Option<[f64; 2]>],
    pub command: &'a SegmentCommand,
    /// The loop's clock at the step, ns.
    pub now_ns: u64,
    pub origin_ns: u64,
    /// Empty while servoing; what the controller is doing otherwise.
    pub reason: &'a str,
}

pub fn publish_step(ports: &Ports, r: &StepReport<'_>) -> Result<(), BusError> {
    ports.control.publish_with(r.origin_ns, |c| {
        fill_status(c, r.step, r.state, r.planned, r.solve_ns, r.measured);
        c.header.input_ns = r.now_ns;
        c.q_target_rad = r.command.q_target_rad;
        write_text(&mut c.reason, r.reason);
    })?;
    Ok(())
}

/// Commands the arm to its stopping point at rest, reports why, and returns
/// the exit code (0 only for convergence).
pub fn stop(
    ports: &Ports,
    limits: &CommandLimits,
    joint: Option<&JointState>,
    dt_s: f64,
    step: u64,
    why: Stop,
) -> i32 {
    if why.state == control_state::CONVERGED {
        tracing::info!("stopping: {}", why.reason);
    } else {
        tracing::error!(
            "stopping the arm: {}: {}",
            control_state::name(why.state),
            why.reason
        );
    }
    let command = joint.and_then(|js| halt(ports, limits, js, dt_s));
    let q_target = command.map(|c| c.q_target_rad);
    let _ = ports.control.publish_with(0, |c| {
        *c = ControlStatus {
            header: c.header,
            step,
            state: why.state,
            rms_px: why.rms_px,
            q_target_rad: q_target.unwrap_or([f64::NAN; 6]),
            ..ControlStatus::default()
        };
        write_text(&mut c.reason, &why.reason);
    });
    i32::from(why.state != control_state::CONVERGED)
}

/// Commands the arm from its reference's current state to rest (the
/// minimum-jerk stopping point, lengthened to fit the limits); the command
/// sent, if one could be formed.
pub fn halt(
    ports: &Ports,
    limits: &CommandLimits,
    js: &JointState,
    dt_s: f64,
) -> Option<common::trajectory::SegmentCommand> {
    let current = JointRef {
        q: js.q_ref_rad,
        qd: js.qd_ref_rad_s,
        qdd: js.qdd_ref_rad_s2,
    };
    let cmd = stop_command(&current, dt_s, limits)?;
    let sent = ports.command.publish_with(0, |c| {
        c.q_target_rad = cmd.q_target_rad;
        c.qd_target_rad_s = [0.0; 6];
        c.duration_s = cmd.duration_s;
    });
    if let Err(e) = sent {
        tracing::error!("stop command not sent (the joint server's watchdog will brake): {e}");
    }
    Some(cmd)
}

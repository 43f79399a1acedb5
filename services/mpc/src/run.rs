//! The controller's bus loop: features in, one checked plan and one joint
//! command out per frame, and the stop rules of the issue (converged,
//! vision lost, QP infeasible, collision service says stay).

use std::time::Duration;

use common::bus::{
    Bus, BusError, Client, CollisionCheck, Publisher, SHUTDOWN_POLL, install_shutdown_handler,
    shutdown_requested,
};
use common::config::MpcConfig;
use common::msg::{
    CollisionRequest, ControlStatus, Features, JointCommand, JointState, MAX_PLAN_STEPS,
    PoseEstimate, active_constraint, collision_verdict, control_state, process_state, rejection,
    write_text,
};
use common::timing::now_ns;
use common::trajectory::{CommandLimits, JointRef, velocity_command};
use mpc::{
    FinishDetector, JointBox, MpcController, MpcError, StallDetector, StepInputs, StepOutput,
};
use nalgebra::Isometry3;

/// Frame period assumed for the SQP time budget (the camera's 30 Hz).
const FRAME_PERIOD_NS: u64 = 33_333_333;
/// No features yet after this long: the pipeline is broken.
const FIRST_FEATURES_TIMEOUT_NS: u64 = 30_000_000_000;
/// A joint state older than this means the joint server is gone.
const JOINT_STATE_STALE_NS: u64 = 100_000_000;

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
}

/// How a step ended when the arm must stop.
struct Stop {
    state: u32,
    reason: String,
    /// The last measured RMS feature error, px (NaN if unknown).
    rms_px: f64,
}

impl Stop {
    fn new(state: u32, reason: impl Into<String>) -> Self {
        Stop {
            state,
            reason: reason.into(),
            rms_px: f64::NAN,
        }
    }

    fn at_rms(mut self, rms_px: f64) -> Self {
        self.rms_px = rms_px;
        self
    }
}

struct Ports {
    joint_state: common::bus::Subscriber<JointState>,
    features: common::bus::Subscriber<Features>,
    pose: common::bus::Subscriber<PoseEstimate>,
    dcc: Option<Client<CollisionCheck>>,
    command: Publisher<JointCommand>,
    control: Publisher<ControlStatus>,
}

/// Runs until converged (exit code 0), stopped (1) or shut down (0).
pub fn run(mut controller: MpcController, s: &Settings) -> Result<i32, String> {
    install_shutdown_handler().map_err(|e| format!("signal handler: {e}"))?;
    servo(&mut controller, s).map_err(|e| e.to_string())
}

fn servo(controller: &mut MpcController, s: &Settings) -> Result<i32, BusError> {
    let bus = Bus::open(&s.ns, "mpc")?;
    let ports = Ports {
        joint_state: bus.subscriber::<JointState>()?,
        features: bus.subscriber::<Features>()?,
        pose: bus.subscriber::<PoseEstimate>()?,
        dcc: if s.use_dcc {
            Some(bus.client::<CollisionCheck>()?)
        } else {
            None
        },
        command: bus.publisher::<JointCommand>()?,
        control: bus.publisher::<ControlStatus>()?,
    };
    let mut status = bus.status_reporter(0)?;
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!(
        dcc = s.use_dcc,
        refresh = s.config.refresh_pose_from_observer,
        "mpc running"
    );

    let n = controller.model().len();
    let dt_s = s.config.dt_s;
    let mut finish = FinishDetector::new(s.config.convergence_rms_px, s.config.convergence_hold_s);
    // A converging run's slow tail (a few times the threshold) is no stall.
    let mut stall = StallDetector::new(s.stall_window_s, 4.0 * s.config.convergence_rms_px);
    let mut last_bounded_ns: Option<u64> = None;
    let mut joint: Option<JointState> = None;
    let mut b_t_o = s.rough_b_t_o;
    let started_ns = now_ns();
    let mut last_features_ns: Option<u64> = None;
    let mut last_step_ns: Option<u64> = None;
    let mut rejected_seen = 0_u64;
    let mut step_k = 0_u64;
    while !shutdown_requested() {
        let _ = status.tick();
        ports
            .features
            .wait(SHUTDOWN_POLL.min(Duration::from_secs_f64(s.config.vision_timeout_s / 2.0)))?;
        if let Some(js) = ports.joint_state.latest()? {
            if js.commands_rejected > rejected_seen && rejected_seen > 0 {
                tracing::warn!(
                    "joint server rejected a command: {}",
                    rejection::name(js.last_rejection)
                );
            }
            rejected_seen = js.commands_rejected.max(1);
            joint = Some(js);
        }
        if s.config.refresh_pose_from_observer
            && let Some(p) = ports.pose.latest()?
            && p.valid != 0
        {
            b_t_o = p.b_t_o.to_isometry();
        }
        let mut latest: Option<Features> = None;
        ports.features.drain(|f| latest = Some(*f))?;
        let now = now_ns();
        let measured = latest.map(|f| (f, f.measured_px(n)));
        let seen = measured
            .as_ref()
            .filter(|(_, px)| px.iter().any(Option::is_some));
        let Some((features, measured_px)) = seen else {
            let since = last_features_ns.unwrap_or(started_ns);
            let limit_ns = match last_features_ns {
                Some(_) => (s.config.vision_timeout_s * 1e9) as u64,
                None => FIRST_FEATURES_TIMEOUT_NS,
            };
            if now.saturating_sub(since) > limit_ns {
                let why = format!(
                    "no features for {:.2} s (limit {:.2} s)",
                    (now - since) as f64 * 1e-9,
                    limit_ns as f64 * 1e-9
                );
                return Ok(stop(
                    &ports,
                    joint.as_ref(),
                    dt_s,
                    step_k,
                    Stop::new(control_state::STOPPED_VISION_LOST, why),
                ));
            }
            continue;
        };
        last_features_ns = Some(now);
        let Some(js) =
            joint.filter(|js| now.saturating_sub(js.header.stamp_ns) < JOINT_STATE_STALE_NS)
        else {
            tracing::warn!("no fresh joint state: waiting for the joint server");
            continue;
        };
        step_k += 1;
        let elapsed_s = last_step_ns.map_or(0.0, |t| (now - t) as f64 * 1e-9);
        last_step_ns = Some(now);
        let deadline_ns = now + (s.budget_fraction * FRAME_PERIOD_NS as f64) as u64;
        let deadline = move || now_ns() >= deadline_ns;
        let inputs = StepInputs {
            q_rad: js.q_ref_rad,
            measured_px,
            desired_px: &s.desired_px,
            b_t_o: &b_t_o,
            extra_bounds: None,
            deadline_passed: Some(&deadline),
        };
        let outcome = plan(
            controller,
            &inputs,
            ports.dcc.as_ref(),
            s.dcc_timeout,
            features.header.origin_ns,
        );
        let solve_ns = now_ns() - now;
        let planned = match outcome {
            Ok(p) => p,
            Err(why) => {
                let rms = mpc::rms_px(measured_px, &s.desired_px).unwrap_or(f64::NAN);
                return Ok(stop(&ports, Some(&js), dt_s, step_k, why.at_rms(rms)));
            }
        };
        let out = &planned.output;
        // The planned first-step velocity qdot(0|k), blended in from the
        // reference's current state so the segment never overshoots a limit.
        let v: [f64; 6] = core::array::from_fn(|j| (out.q_target_rad[j] - js.q_ref_rad[j]) / dt_s);
        let current = JointRef {
            q: js.q_ref_rad,
            qd: js.qd_ref_rad_s,
            qdd: js.qdd_ref_rad_s2,
        };
        let Some(command) = velocity_command(&current, &v, dt_s, &s.limits) else {
            let why = Stop::new(control_state::STOPPED_FAULT, "non-finite plan");
            return Ok(stop(&ports, Some(&js), dt_s, step_k, why));
        };
        ports.command.publish_with(features.header.origin_ns, |c| {
            c.q_target_rad = command.q_target_rad;
            c.qd_target_rad_s = command.qd_target_rad_s;
            c.duration_s = dt_s;
        })?;
        let converged = finish.update(out.rms_px, elapsed_s);
        let state = if converged {
            control_state::CONVERGED
        } else {
            control_state::SERVOING
        };
        ports.control.publish_with(features.header.origin_ns, |c| {
            fill_status(c, step_k, state, &planned, solve_ns, measured_px);
            c.q_target_rad = command.q_target_rad;
        })?;
        status.record_cycle(now.saturating_sub(features.header.origin_ns), solve_ns);
        if planned.joint_box.is_some() {
            last_bounded_ns = Some(now);
        }
        if !converged && stall.update(out.rms_px, elapsed_s) {
            let blocked =
                last_bounded_ns.is_some_and(|t| now - t < (s.stall_window_s * 1e9) as u64);
            let (state, cause) = if blocked {
                (
                    control_state::STOPPED_COLLISION,
                    "route blocked: the collision-free joint boxes allowed no progress",
                )
            } else {
                (
                    control_state::STOPPED_FAULT,
                    "no progress (constraints or a local minimum)",
                )
            };
            let why = Stop::new(
                state,
                format!(
                    "{cause} for {:.1} s, RMS {:.2} px",
                    stall.since_progress_s(),
                    out.rms_px
                ),
            );
            return Ok(stop(
                &ports,
                Some(&js),
                dt_s,
                step_k,
                why.at_rms(out.rms_px),
            ));
        }
        if converged {
            let why = format!(
                "RMS {:.3} px <= {} px for {} s",
                out.rms_px, s.config.convergence_rms_px, s.config.convergence_hold_s
            );
            tracing::info!("converged: {why}");
            stop(
                &ports,
                Some(&js),
                dt_s,
                step_k,
                Stop::new(control_state::CONVERGED, why).at_rms(out.rms_px),
            );
            return Ok(0);
        }
    }
    stop(
        &ports,
        joint.as_ref(),
        dt_s,
        step_k,
        Stop::new(control_state::STOPPED_FAULT, "shut down"),
    );
    Ok(0)
}

/// A step's plan with what the collision service said about it.
struct Planned {
    output: StepOutput,
    dcc_verdict: u32,
    dcc_ns: u64,
    clearance_m: f64,
    joint_box: Option<JointBox>,
}

/// One MPC step, checked by the collision service and re-solved inside its
/// box when only part of the first step is certified (eq. 6.62).
fn plan(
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

fn step_stop(e: MpcError) -> Stop {
    let state = match e {
        MpcError::Solver(_) => control_state::STOPPED_INFEASIBLE,
        _ => control_state::STOPPED_FAULT,
    };
    Stop::new(state, format!("MPC step: {e}"))
}

fn fill_status(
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

/// Commands the arm to its stopping point at rest, reports why, and returns
/// the exit code (0 only for convergence).
fn stop(ports: &Ports, joint: Option<&JointState>, dt_s: f64, step: u64, why: Stop) -> i32 {
    if why.state == control_state::CONVERGED {
        tracing::info!("stopping: {}", why.reason);
    } else {
        tracing::error!(
            "stopping the arm: {}: {}",
            control_state::name(why.state),
            why.reason
        );
    }
    let q_target = joint.map(|js| {
        JointRef {
            q: js.q_ref_rad,
            qd: js.qd_ref_rad_s,
            qdd: js.qdd_ref_rad_s2,
        }
        .stopping_point_rad(dt_s)
    });
    if let Some(q) = q_target {
        let sent = ports.command.publish_with(0, |c| {
            c.q_target_rad = q;
            c.qd_target_rad_s = [0.0; 6];
            c.duration_s = dt_s;
        });
        if let Err(e) = sent {
            tracing::error!("stop command not sent (the joint server's watchdog will brake): {e}");
        }
    }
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

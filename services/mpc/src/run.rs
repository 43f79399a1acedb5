//! The controller's bus loop: features in, one checked plan and one joint
//! command out per frame, and the stop rules of the issue (converged,
//! vision lost, QP infeasible, collision service says stay). Features lost
//! while messages keep coming are coasted and searched (lost.rs).

use std::time::Duration;

use crate::checked::Stop;
use crate::follow::{PlanMode, Planning};
use crate::lost::{Interruption, LostEnd};
use crate::report::{StepReport, halt, publish_step, stop};
pub use crate::settings::{Ports, Settings};
use crate::step::{CollisionTally, StepContext, StepEnd, control_step, hold_or_stop};
use common::bus::{
    Bus, BusError, CollisionCheck, PlanCheck, SHUTDOWN_POLL, install_shutdown_handler,
    shutdown_requested,
};
use common::control::InputHold;
use common::msg::{
    ControlStatus, Features, JointCommand, JointState, PlannedPath, PoseEstimate, control_state,
    process_state, rejection,
};
use common::timing::now_ns;
use mpc::{FinishDetector, JointBox, MpcController, ObjectEstimate, StallDetector, StepInputs};
use nalgebra::Isometry3;

/// Frame period assumed for the SQP time budget (the camera's 30 Hz).
const FRAME_PERIOD_NS: u64 = 33_333_333;
/// No features yet after this long: the pipeline is broken.
const FIRST_FEATURES_TIMEOUT_NS: u64 = 30_000_000_000;
/// After a followed path, the tracker has this long to find the features again.
const REACQUIRE_TIMEOUT_NS: u64 = 5_000_000_000;
/// A joint state older than this means the joint server is gone.
const JOINT_STATE_STALE_NS: u64 = 100_000_000;

/// The goal box binding without progress for this long is released, s.
const GOAL_BOX_STALL_S: f64 = 2.0;

/// Fresh end-of-run detectors (at the start and after a followed path): the
/// convergence rule, the stall that stops the arm and the one that asks
/// for a plan.
fn detectors(s: &Settings) -> (FinishDetector, StallDetector, StallDetector) {
    // A converging run's slow tail (a few times the threshold) is no stall.
    let floor = 4.0 * s.config.convergence_rms_px;
    (
        FinishDetector::new(s.config.convergence_rms_px, s.config.convergence_hold_s),
        StallDetector::new(s.stall_window_s, floor),
        StallDetector::new(s.blocked_window_s, floor),
    )
}

/// A pose estimate from a bare pose, with no covariance (the rough pose
/// when the observer never reported: only the calibration part bounds it).
fn pose_of(b_t_o: &Isometry3<f64>) -> PoseEstimate {
    PoseEstimate {
        header: Default::default(),
        c_t_o: Default::default(),
        object_twist_base: [0.0; 6],
        covariance: [0.0; 144],
        b_t_o: common::msg::Pose::from_isometry(b_t_o),
        features_used: 0,
        valid: 0,
    }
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
    let mut planning = Planning::new(
        s.planning.clone(),
        bus.client::<PlanCheck>()?,
        bus.publisher::<PlannedPath>()?,
    );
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
    let min_features = s.config.vision_min_features as usize;
    let enough = |px: &[Option<[f64; 2]>]| px.iter().flatten().count() >= min_features;
    let (mut finish, mut stall, mut blocked_stall) = detectors(s);
    let mut last_bounded_ns: Option<u64> = None;
    let mut plan_at_start = s.planning.mode == PlanMode::FromStart;
    let mut estimate: Option<PoseEstimate> = None;
    // The certified goal box after a followed plan (eq. 6.61).
    let mut goal_box: Option<JointBox> = None;
    let mut box_stall = StallDetector::new(GOAL_BOX_STALL_S, 4.0 * s.config.convergence_rms_px);
    let mut joint: Option<JointState> = None;
    // Features are awaited from here, for `features_grace_ns`: the start,
    // or the end of a followed path (the tracker re-acquires).
    let mut awaited_from_ns = now_ns();
    let mut features_grace_ns = FIRST_FEATURES_TIMEOUT_NS;
    let mut last_features_ns: Option<u64> = None;
    let mut last_step_ns: Option<u64> = None;
    let mut rejected_seen = 0_u64;
    let mut step_k = 0_u64;
    let mut tally = CollisionTally::default();
    let mut vision_hold = InputHold::new(s.input_wait_s);
    let mut dcc_hold = InputHold::new(s.input_wait_s);
    let mut interruption = Interruption::new(s);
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
        if let Some(p) = ports.pose.latest()?
            && p.valid != 0
        {
            estimate = Some(p);
        }
        let mut latest: Option<Features> = None;
        ports.features.drain(|f| latest = Some(*f))?;
        let now = now_ns();
        let measured = latest.map(|f| (f, f.measured_px(n)));
        // Too few features while messages come, after features were seen:
        // a vision interruption (lost.rs). Otherwise (no messages: the
        // tracker or camera is gone; or nothing seen yet) the timeouts.
        let lost = measured.as_ref().is_some_and(|(_, px)| !enough(px)) && interruption.armed();
        let Some((features, measured_px)) = measured.as_ref().filter(|(_, px)| lost || enough(px))
        else {
            let since = last_features_ns.unwrap_or(awaited_from_ns);
            let limit_ns = match last_features_ns {
                Some(_) => (s.config.vision_timeout_s * 1e9) as u64,
                None => features_grace_ns,
            };
            if now.saturating_sub(since) > limit_ns {
                let why = format!(
                    "no features for {:.2} s (limit {:.2} s)",
                    (now - since) as f64 * 1e-9,
                    limit_ns as f64 * 1e-9
                );
                let why = Stop::new(control_state::STOPPED_VISION_LOST, why);
                if let Some(code) =
                    hold_or_stop(&ports, s, &mut vision_hold, joint.as_ref(), step_k, why)
                {
                    return Ok(code);
                }
                last_step_ns = None;
            }
            continue;
        };
        last_features_ns = Some(now);
        if let Some(held_s) = vision_hold.resumed(now) {
            tracing::info!("features back after {held_s:.1} s at rest: resuming");
        }
        let Some(js) =
            joint.filter(|js| now.saturating_sub(js.header.stamp_ns) < JOINT_STATE_STALE_NS)
        else {
            tracing::warn!("no fresh joint state: waiting for the joint server");
            continue;
        };
        if !lost
            && let Some((lost_s, searched)) = interruption.seen(now, &features.q_at_exposure_rad)
        {
            tracing::info!("features back after {lost_s:.2} s: servoing on them again");
            if searched {
                // The search moved the arm back: the old plan, progress
                // record and goal box are of another place.
                controller.reset();
                (finish, stall, blocked_stall) = detectors(s);
                goal_box = None;
                last_step_ns = None;
            }
        }
        if plan_at_start && !lost {
            let Some(est) = estimate.as_ref() else {
                continue;
            };
            plan_at_start = false;
            match planning.plan_and_follow(&ports, &mut status, &s.limits, &mut step_k, est) {
                Ok(followed) => {
                    goal_box = followed.goal_box;
                    joint = Some(followed.joint);
                    (finish, stall, blocked_stall) = detectors(s);
                    (last_features_ns, awaited_from_ns) = (None, now_ns());
                    features_grace_ns = REACQUIRE_TIMEOUT_NS;
                    last_step_ns = None;
                    interruption.reset();
                    continue;
                }
                Err(why) => {
                    let now_js = ports.joint_state.latest()?;
                    return Ok(stop(&ports, &s.limits, now_js.as_ref(), dt_s, step_k, why));
                }
            }
        }
        step_k += 1;
        let origin_ns = features.header.origin_ns;
        // The model's object: the observer's bTo carried to now with its
        // twist, which the prediction holds over the horizon (thesis 4.3);
        // the rough pose in the thesis-pure mode or without an estimate.
        // An observer silent for the vision timeout is gone (it reports
        // with every features message): its pose is kept, not extrapolated.
        let object = estimate
            .as_ref()
            .and_then(ObjectEstimate::from_msg)
            .map(|o| o.still_if_older(now, s.config.vision_timeout_s));
        let refresh = s.config.refresh_pose_from_observer;
        let b_t_o = match &object {
            Some(o) if refresh => o.at(now),
            _ => s.rough_b_t_o,
        };
        let deadline_ns = now + (s.budget_fraction * FRAME_PERIOD_NS as f64) as u64;
        let deadline = move || now_ns() >= deadline_ns;
        let inputs = StepInputs {
            q_rad: js.q_ref_rad,
            measured_px,
            desired_px: &s.desired_px,
            b_t_o: &b_t_o,
            extra_bounds: goal_box.as_ref(),
            deadline_passed: Some(&deadline),
            object_twist: object.filter(|_| refresh).and_then(|o| o.twist),
            velocity_scale: 1.0,
        };
        let mut cx = StepContext {
            ports: &ports,
            s,
            dcc_hold: &mut dcc_hold,
            tally: &mut tally,
            step_k,
            now_ns: now,
            origin_ns,
        };
        if lost {
            // Detectors and planner see measured features only.
            last_step_ns = None;
            match interruption.lost(&mut cx, controller, &js, object.as_ref(), &inputs)? {
                LostEnd::Continue => continue,
                LostEnd::Exit(code) => return Ok(code),
            }
        }
        let elapsed_s = last_step_ns.map_or(0.0, |t| (now - t) as f64 * 1e-9);
        last_step_ns = Some(now);
        let (planned, command, solve_ns) = match control_step(&mut cx, controller, &js, &inputs)? {
            StepEnd::Commanded {
                planned,
                command,
                solve_ns,
            } => (planned, command, solve_ns),
            StepEnd::Held => {
                last_step_ns = None;
                continue;
            }
            StepEnd::Exit(code) => return Ok(code),
        };
        let out = &planned.output;
        let converged = finish.update(out.rms_px, elapsed_s);
        let state = if converged {
            control_state::CONVERGED
        } else {
            control_state::SERVOING
        };
        publish_step(
            &ports,
            &StepReport {
                step: step_k,
                state,
                planned: &planned,
                solve_ns,
                measured: measured_px,
                command: &command,
                now_ns: now,
                origin_ns,
                reason: "",
            },
        )?;
        status.record_cycle(now.saturating_sub(origin_ns), solve_ns);
        if planned.joint_box.is_some() {
            last_bounded_ns = Some(now);
        }
        // A closed-loop goal outside the certified box (the pose was off by
        // more than the planner's bound): servo on under the per-step check.
        if goal_box.is_some() && out.active.extra_bounds && box_stall.update(out.rms_px, elapsed_s)
        {
            tracing::warn!(
                "the goal box holds the servoing back (RMS {:.2} px): continuing under the per-step collision check",
                out.rms_px
            );
            goal_box = None;
        }
        let blocked_now =
            |since: Option<u64>| since.is_some_and(|t| now - t < (s.blocked_window_s * 1e9) as u64);
        let stalled = !converged && blocked_stall.update(out.rms_px, elapsed_s);
        let bounded = blocked_now(last_bounded_ns);
        let local_minimum = blocked_stall.since_progress_s() >= s.local_minimum_window_s;
        if stalled && planning.can_plan() && (bounded || local_minimum) {
            let cause = if bounded {
                "route blocked"
            } else {
                "local minimum of the image error"
            };
            tracing::warn!(
                "{cause}: no progress for {:.1} s at RMS {:.2} px: asking the planner",
                blocked_stall.since_progress_s(),
                out.rms_px
            );
            halt(&ports, &s.limits, &js, dt_s);
            let est = estimate.unwrap_or_else(|| pose_of(&s.rough_b_t_o));
            match planning.plan_and_follow(&ports, &mut status, &s.limits, &mut step_k, &est) {
                Ok(followed) => {
                    goal_box = followed.goal_box;
                    joint = Some(followed.joint);
                    (finish, stall, blocked_stall) = detectors(s);
                    last_bounded_ns = None;
                    (last_features_ns, awaited_from_ns) = (None, now_ns());
                    features_grace_ns = REACQUIRE_TIMEOUT_NS;
                    last_step_ns = None;
                    interruption.reset();
                    continue;
                }
                Err(why) => {
                    let why = Stop::new(why.state, format!("{cause}; {}", why.reason));
                    let now_js = ports.joint_state.latest()?;
                    let why = why.at_rms(out.rms_px);
                    return Ok(stop(&ports, &s.limits, now_js.as_ref(), dt_s, step_k, why));
                }
            }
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
                &s.limits,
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
                &s.limits,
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
        &s.limits,
        joint.as_ref(),
        dt_s,
        step_k,
        Stop::new(control_state::STOPPED_FAULT, "shut down"),
    );
    Ok(0)
}

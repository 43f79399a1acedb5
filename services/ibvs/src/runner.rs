//! The bus side of `ibvs`: inputs, the deadline loop, commands, reports and
//! the ways a run ends. The control law itself is [`ibvs::step`].

use common::bus::{
    Bus, BusError, Publisher, SHUTDOWN_POLL, StatusReporter, Subscriber, shutdown_requested,
};
use common::msg::{
    ControlStatus, Features, JointCommand, JointState, Joints, PoseEstimate, active_constraint,
    control_state, process_state, write_text,
};
use common::timing::{now_ns, sleep_until_ns};
use common::trajectory::stop_command;
use ibvs::{FinishDetector, IbvsGains, IbvsModel, StepInputs, StepOutput};
use nalgebra::Isometry3;

use crate::inputs::{RejectionLog, reference_of, usable_pixels};

/// Joint states older than this mean no joint server: wait, do not command, s.
const JOINT_STATE_TIMEOUT_S: f64 = 0.25;
/// How long a final stop command waits for the joint server's verdict, s.
const STOP_ACK_TIMEOUT_S: f64 = 0.3;

/// What the loop needs besides the law.
#[derive(Debug, Clone)]
pub struct RunnerConfig {
    pub dt_s: f64,
    pub converge_rms_px: f64,
    pub converge_hold_s: f64,
    pub vision_timeout_s: f64,
    /// Take bTo for the depths from valid `{ns}/vision/pose` estimates.
    pub pose_refresh: bool,
    /// The scenario's rough `[model] object_pose`, used until then.
    pub rough_b_t_o: Isometry3<f64>,
}

/// The newest usable features message.
struct Frame {
    measured_px: Vec<Option<[f64; 2]>>,
    q_exposure_rad: Joints,
    origin_ns: u64,
    /// When it was received, ns (the vision timeout runs on this).
    received_ns: u64,
    /// Exposure stamp, or the receive time if the tracker gave none, ns.
    stamp_ns: u64,
    /// Not yet used by a control step.
    fresh: bool,
}

pub struct Runner {
    features_in: Subscriber<Features>,
    joints_in: Subscriber<JointState>,
    pose_in: Subscriber<PoseEstimate>,
    commands: Publisher<JointCommand>,
    control: Publisher<ControlStatus>,
    status: StatusReporter,
    model: IbvsModel,
    gains: IbvsGains,
    desired_px: Vec<Option<[f64; 2]>>,
    config: RunnerConfig,
    b_t_o: Isometry3<f64>,
    pose_from_observer: bool,
    joint: Option<(JointState, u64)>,
    frame: Option<Frame>,
    finish: FinishDetector,
    rejections: RejectionLog,
    /// The last warning, reported in `ControlStatus::reason`.
    warning: String,
    step: u64,
    last_state: Option<u32>,
    /// The last shaped segment fitted the limits.
    segments_fit: bool,
}

impl Runner {
    pub fn new(
        bus: &Bus,
        model: IbvsModel,
        gains: IbvsGains,
        desired_px: Vec<Option<[f64; 2]>>,
        config: RunnerConfig,
    ) -> Result<Self, BusError> {
        let period_ns = (config.dt_s * 1e9) as u64;
        Ok(Runner {
            features_in: bus.subscriber_with_buffer::<Features>(4)?,
            joints_in: bus.subscriber_with_buffer::<JointState>(4)?,
            pose_in: bus.subscriber_with_buffer::<PoseEstimate>(2)?,
            commands: bus.publisher::<JointCommand>()?,
            control: bus.publisher::<ControlStatus>()?,
            status: bus.status_reporter(period_ns)?,
            model,
            gains,
            desired_px,
            b_t_o: config.rough_b_t_o,
            finish: FinishDetector::new(config.converge_rms_px, config.converge_hold_s),
            config,
            pose_from_observer: false,
            joint: None,
            frame: None,
            rejections: RejectionLog::default(),
            warning: String::new(),
            step: 0,
            last_state: None,
            segments_fit: true,
        })
    }

    /// The control loop on absolute deadlines; returns the exit code.
    pub fn run(&mut self) -> i32 {
        self.status.set_state(process_state::RUNNING);
        let _ = self.status.publish_now();
        let dt_ns = (self.config.dt_s * 1e9) as u64;
        let mut deadline = now_ns() + dt_ns;
        loop {
            sleep_until_ns(deadline);
            let woke = now_ns();
            if shutdown_requested() {
                let reason = "termination signal: stopped the arm";
                return self.stop(control_state::STOPPED_FAULT, reason, 0);
            }
            if let Err(e) = self.receive(woke) {
                return self.stop(control_state::STOPPED_FAULT, &format!("bus: {e}"), 1);
            }
            if let Some(code) = self.control_step(woke) {
                return code;
            }
            self.status
                .record_cycle(woke.saturating_sub(deadline), now_ns() - woke);
            let _ = self.status.tick();
            deadline += dt_ns;
            let now = now_ns();
            if now > deadline {
                // The next deadline already passed: run it at once, re-anchored.
                self.status.record_overrun();
                deadline = now;
            }
        }
    }

    /// Takes everything that arrived since the previous step.
    fn receive(&mut self, now: u64) -> Result<(), BusError> {
        let (rejections, warning) = (&mut self.rejections, &mut self.warning);
        let mut latest_joint = None;
        self.joints_in.drain(|js| {
            if let Some(line) = rejections.note(js) {
                *warning = line;
            }
            latest_joint = Some(*js);
        })?;
        if let Some(js) = latest_joint {
            self.joint = Some((js, now));
        }
        let (desired, min) = (&self.desired_px, self.gains.min_features);
        let mut latest_frame = None;
        self.features_in.drain(|f| {
            if let Some(measured_px) = usable_pixels(f, desired, min) {
                let origin_ns = f.header.origin_ns;
                latest_frame = Some(Frame {
                    measured_px,
                    q_exposure_rad: f.q_at_exposure_rad,
                    origin_ns,
                    received_ns: now,
                    stamp_ns: if origin_ns > 0 { origin_ns } else { now },
                    fresh: true,
                });
            }
        })?;
        if latest_frame.is_some() {
            self.frame = latest_frame;
        }
        let mut estimate = None;
        self.pose_in.drain(|p| {
            if p.valid != 0 {
                estimate = Some(p.b_t_o.to_isometry());
            }
        })?;
        let finite = |t: &Isometry3<f64>| t.to_homogeneous().iter().all(|x| x.is_finite());
        if let Some(b_t_o) = estimate.filter(|t| self.config.pose_refresh && finite(t)) {
            if !self.pose_from_observer {
                tracing::info!("depths now from the observer's bTo");
                self.pose_from_observer = true;
            }
            self.b_t_o = b_t_o;
        }
        Ok(())
    }

    /// One control period; `Some(exit code)` when the run ends.
    fn control_step(&mut self, now: u64) -> Option<i32> {
        let age_s = |t: u64| now.saturating_sub(t) as f64 * 1e-9;
        // Vision lost ends the run even if the joint state went quiet too.
        if let Some(frame) = &self.frame
            && age_s(frame.received_ns) > self.config.vision_timeout_s
        {
            let line = format!(
                "no frame with >= {} usable features for {:.2} s (timeout {} s)",
                self.gains.min_features,
                age_s(frame.received_ns),
                self.config.vision_timeout_s
            );
            return Some(self.stop(control_state::STOPPED_VISION_LOST, &line, 1));
        }
        let Some((js, received)) = self.joint else {
            let line = format!("waiting for {}", self.joints_in.service());
            self.publish_status(control_state::WAITING, &line, [f64::NAN; 6], 0, None);
            return None;
        };
        if age_s(received) > JOINT_STATE_TIMEOUT_S {
            let line = format!("no joint state for {:.2} s: waiting", age_s(received));
            self.publish_status(control_state::WAITING, &line, [f64::NAN; 6], 0, None);
            return None;
        }
        let Some(frame) = &self.frame else {
            let line = format!("waiting for features on {}", self.features_in.service());
            self.publish_status(control_state::WAITING, &line, [f64::NAN; 6], 0, None);
            return None;
        };
        let inputs = StepInputs {
            q_rad: js.q_rad,
            reference: reference_of(&js),
            q_exposure_rad: frame.q_exposure_rad,
            measured_px: &frame.measured_px,
            desired_px: &self.desired_px,
            b_t_o: &self.b_t_o,
            dt_s: self.config.dt_s,
        };
        let started = now_ns();
        let result = ibvs::step(&self.model, &self.gains, &inputs);
        let solve_ns = now_ns() - started;
        let out = match result {
            Ok(out) => out,
            Err(e) => {
                let line = format!("control law: {e}");
                return Some(self.stop(control_state::STOPPED_FAULT, &line, 1));
            }
        };
        let (fresh, stamp_ns, origin_ns) = (frame.fresh, frame.stamp_ns, frame.origin_ns);
        if let Some(f) = self.frame.as_mut() {
            f.fresh = false;
        }
        if fresh && self.finish.update(out.rms_px, stamp_ns) {
            let line = format!(
                "RMS error <= {} px for {} s (now {:.3} px, {} features)",
                self.config.converge_rms_px,
                self.config.converge_hold_s,
                out.rms_px,
                out.features_used
            );
            return Some(self.stop_with(control_state::CONVERGED, &line, 0, Some(&out)));
        }
        let input_ns = self.frame.as_ref().map_or(0, |f| f.received_ns);
        let sent = self.commands.publish_with(origin_ns, |c| {
            c.header.input_ns = input_ns;
            c.q_target_rad = out.q_target_rad;
            c.qd_target_rad_s = out.qd_rad_s;
            c.duration_s = self.config.dt_s;
        });
        if let Err(e) = sent {
            return Some(self.stop(control_state::STOPPED_FAULT, &format!("bus: {e}"), 1));
        }
        if out.segment_feasible != self.segments_fit {
            self.segments_fit = out.segment_feasible;
            if !out.segment_feasible {
                self.warning = "no segment within the velocity and acceleration limits \
                                from the current reference: sent the nearest"
                    .into();
                tracing::warn!("{}", self.warning);
            }
        }
        let line = self.warning.clone();
        let q_target = out.q_target_rad;
        self.publish_status(
            control_state::SERVOING,
            &line,
            q_target,
            solve_ns,
            Some(&out),
        );
        None
    }

    /// Publishes one `{ns}/control/status`, logging state changes.
    fn publish_status(
        &mut self,
        state: u32,
        reason: &str,
        q_target_rad: Joints,
        solve_ns: u64,
        out: Option<&StepOutput>,
    ) {
        if self.last_state != Some(state) {
            // A final state gets its one line from `stop_with`.
            if !control_state::is_final(state) {
                tracing::info!("state: {}", control_state::name(state));
            }
            self.last_state = Some(state);
        }
        self.step += 1;
        let origin_ns = self.frame.as_ref().map_or(0, |f| f.origin_ns);
        let step = self.step;
        let sent = self.control.publish_with(origin_ns, |s| {
            s.step = step;
            s.state = state;
            s.active_flags = match out {
                Some(o) if o.velocity_scale < 1.0 => active_constraint::VELOCITY_LIMIT,
                _ => 0,
            };
            s.solve_ns = solve_ns;
            s.dcc_ns = 0;
            s.sqp_iterations = 0;
            s.dcc_verdict = u32::MAX;
            s.cost = f64::NAN;
            s.rms_px = out.map_or(f64::NAN, |o| o.rms_px);
            s.clearance_m = f64::NAN;
            s.features_used = out.map_or(0, |o| o.features_used as u32);
            s.q_target_rad = q_target_rad;
            write_text(&mut s.reason, reason);
        });
        if let Err(e) = sent {
            self.status.record_error(&e.to_string());
        }
    }

    /// Commands a stop in place (if the joint state is known), reports
    /// `state`, logs one line and returns `code`.
    fn stop(&mut self, state: u32, reason: &str, code: i32) -> i32 {
        self.stop_with(state, reason, code, None)
    }

    fn stop_with(&mut self, state: u32, reason: &str, code: i32, out: Option<&StepOutput>) -> i32 {
        // The stop starts from the reference as it is now, not a period ago.
        if let Ok(Some(js)) = self.joints_in.latest() {
            self.joint = Some((js, now_ns()));
        }
        let mut q_target = [f64::NAN; 6];
        if let Some((js, _)) = self.joint {
            let stop = stop_command(
                &reference_of(&js),
                self.config.dt_s,
                &self.gains.segment_limits,
            );
            let (target, duration_s) = stop.map_or((js.q_ref_rad, self.config.dt_s), |c| {
                (c.q_target_rad, c.duration_s)
            });
            q_target = target;
            let origin_ns = self.frame.as_ref().map_or(0, |f| f.origin_ns);
            match self.commands.publish_with(origin_ns, |c| {
                c.q_target_rad = target;
                c.qd_target_rad_s = [0.0; 6];
                c.duration_s = duration_s;
            }) {
                Ok(seq) => self.await_stop(seq, js.commands_rejected),
                Err(e) => tracing::error!("stop command not sent: {e}"),
            }
        }
        self.publish_status(state, reason, q_target, 0, out);
        let line = format!("{}: {reason}", control_state::name(state));
        if code == 0 {
            tracing::info!("{line}");
            self.status.set_state(process_state::FINISHED);
        } else {
            tracing::error!("{line}");
            self.status.record_error(&line);
            self.status.set_state(process_state::FAILED);
        }
        let _ = self.status.publish_now();
        code
    }

    /// Waits (blocking, bounded) until the joint server took or refused the
    /// stop command `seq`, so the process does not exit before delivery.
    fn await_stop(&mut self, seq: u64, rejected_before: u64) {
        let deadline = now_ns() + (STOP_ACK_TIMEOUT_S * 1e9) as u64;
        while now_ns() < deadline {
            let mut verdict = None;
            let _ = self.joints_in.drain(|js| {
                if js.last_command_seq == seq {
                    verdict = Some(true);
                } else if js.commands_rejected > rejected_before {
                    verdict = Some(false);
                }
            });
            match verdict {
                Some(true) => return tracing::info!("stop command accepted"),
                Some(false) => {
                    return tracing::warn!("stop command rejected; the joint server brakes itself");
                }
                None => {}
            }
            let left = deadline.saturating_sub(now_ns());
            let _ = self
                .joints_in
                .wait(core::time::Duration::from_nanos(left).min(SHUTDOWN_POLL));
        }
        tracing::warn!("no joint-server verdict on the stop command within {STOP_ACK_TIMEOUT_S} s");
    }
}

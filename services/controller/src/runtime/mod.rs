//! The loop every periodic controller runs: inputs, one law step and one
//! joint command per period on absolute deadlines, and the rules a run ends
//! or pauses by (docs/DESIGN.md §9, controller runtime).

use common::bus::{Bus, BusError, shutdown_requested};
use common::control::{FinishDetector, HoldStep, InputHold, StallDetector};
use common::msg::{JointState, PoseEstimate, active_constraint, control_state, process_state};

mod receive;
use common::timing::{now_ns, sleep_until_ns};

use crate::inputs::{RejectionLog, reference_of};
use crate::joint_limits::{JointLimitWatch, pinned_joint};
use crate::law::{ControlLaw, Frame, LawInput, LawOutcome, StepReport};
use crate::ports::{Ports, RunEnd, StatusLine};
use crate::settings::RuntimeSettings;
use crate::shaping::{Shaped, shape_velocity};

/// Joint states older than this mean no joint server: wait, do not command, s.
const JOINT_STATE_TIMEOUT_S: f64 = 0.25;
/// No usable features at all this long after the start: the pipeline is broken, s.
const FIRST_FEATURES_TIMEOUT_S: f64 = 30.0;

pub(crate) struct Runtime<'s> {
    s: &'s RuntimeSettings,
    ports: Ports,
    joint: Option<(JointState, u64)>,
    frame: Option<Frame>,
    pose: Option<PoseEstimate>,
    started_ns: u64,
    finish: FinishDetector,
    stall: StallDetector,
    limit_watch: JointLimitWatch,
    /// The arm held at rest for missing features, or for what the law waits on.
    vision_hold: InputHold,
    law_hold: InputHold,
    rejections: RejectionLog,
    /// The last warning, reported in `ControlStatus::reason`.
    warning: String,
    step: u64,
    last_state: Option<u32>,
    last_stamp_ns: Option<u64>,
    last_step_ns: Option<u64>,
    /// The last shaped segment fitted the limits.
    segments_fit: bool,
}

/// What a step came to.
enum Step {
    Continue,
    End {
        state: u32,
        reason: String,
        code: i32,
        report: Option<StepReport>,
    },
}

/// A stop for a fault the runtime found in the law's step.
fn fault_with(reason: String, report: StepReport) -> Step {
    Step::End {
        state: control_state::STOPPED_FAULT,
        reason,
        code: 1,
        report: Some(report),
    }
}

fn end(state: u32, reason: String, code: i32) -> Step {
    Step::End {
        state,
        reason,
        code,
        report: None,
    }
}

impl<'s> Runtime<'s> {
    pub fn new(bus: &Bus, s: &'s RuntimeSettings) -> Result<Self, BusError> {
        // A converging run's slow tail (a few times the threshold) is no stall.
        let stall_floor_px = 4.0 * s.converge_rms_px;
        Ok(Runtime {
            ports: Ports::open(bus, (s.dt_s * 1e9) as u64)?,
            s,
            joint: None,
            frame: None,
            pose: None,
            started_ns: now_ns(),
            finish: FinishDetector::new(s.converge_rms_px, s.converge_hold_s),
            stall: StallDetector::new(s.stall_timeout_s, stall_floor_px),
            limit_watch: JointLimitWatch::new(s.limit_hold_s),
            vision_hold: InputHold::new(s.input_wait_s),
            law_hold: InputHold::new(s.input_wait_s),
            rejections: RejectionLog::default(),
            warning: String::new(),
            step: 0,
            last_state: None,
            last_stamp_ns: None,
            last_step_ns: None,
            segments_fit: true,
        })
    }

    /// The control loop on absolute deadlines; returns the exit code.
    pub fn run(&mut self, law: &mut dyn ControlLaw) -> i32 {
        self.ports.status.set_state(process_state::RUNNING);
        let _ = self.ports.status.publish_now();
        let dt_ns = (self.s.dt_s * 1e9) as u64;
        let mut deadline = now_ns() + dt_ns;
        loop {
            sleep_until_ns(deadline);
            let woke = now_ns();
            let step = if shutdown_requested() {
                let reason = "termination signal: stopped the arm".to_string();
                end(control_state::STOPPED_FAULT, reason, 0)
            } else {
                match self.receive(woke, law.min_features()) {
                    Ok(()) => self.control_step(law, woke),
                    Err(e) => end(control_state::STOPPED_FAULT, format!("bus: {e}"), 1),
                }
            };
            if let Step::End {
                state,
                reason,
                code,
                report,
            } = step
            {
                return self.finish(state, &reason, code, report.as_ref());
            }
            self.ports
                .status
                .record_cycle(woke.saturating_sub(deadline), now_ns() - woke);
            let _ = self.ports.status.tick();
            deadline += dt_ns;
            let now = now_ns();
            if now > deadline {
                // The next deadline already passed: run it at once, re-anchored.
                self.ports.status.record_overrun();
                deadline = now;
            }
        }
    }

    fn origin_ns(&self) -> u64 {
        self.frame.as_ref().map_or(0, |f| f.origin_ns)
    }

    fn waiting(&mut self, reason: &str) -> Step {
        self.publish(control_state::WAITING, reason, [f64::NAN; 6], 0, 0, None);
        Step::Continue
    }

    /// An input is missing: the arm is stopped the first time and the run
    /// waits; past the input wait it ends with `state`.
    fn hold(&mut self, for_law: bool, state: u32, why: &str) -> Step {
        let now = now_ns();
        let hold = if for_law {
            &mut self.law_hold
        } else {
            &mut self.vision_hold
        };
        match hold.missing(now) {
            HoldStep::Started => {
                tracing::warn!(
                    "{why}: holding the arm at rest for up to {:.1} s",
                    self.s.input_wait_s
                );
                if let Some((js, _)) = self.joint {
                    let origin = self.origin_ns();
                    self.ports.halt(&js, self.s.dt_s, &self.s.limits, origin);
                }
                self.last_step_ns = None;
                self.waiting(&format!("holding: {why}"))
            }
            HoldStep::Holding => self.waiting(&format!("holding: {why}")),
            HoldStep::Expired { waited_s } => end(
                state,
                format!("{why}; held {waited_s:.1} s at rest for it"),
                1,
            ),
        }
    }

    /// One control period.
    fn control_step(&mut self, law: &mut dyn ControlLaw, now: u64) -> Step {
        let age_s = |t: u64| now.saturating_sub(t) as f64 * 1e-9;
        let min = law.min_features();
        match &self.frame {
            None if age_s(self.started_ns) > FIRST_FEATURES_TIMEOUT_S => {
                let why = format!(
                    "no frame with >= {min} usable features within {FIRST_FEATURES_TIMEOUT_S} s of the start"
                );
                return end(control_state::STOPPED_VISION_LOST, why, 1);
            }
            Some(f) if age_s(f.received_ns) > self.s.vision_timeout_s => {
                let why = format!(
                    "no frame with >= {min} usable features for {:.2} s (timeout {} s)",
                    age_s(f.received_ns),
                    self.s.vision_timeout_s
                );
                return self.hold(false, control_state::STOPPED_VISION_LOST, &why);
            }
            _ => {}
        }
        let Some((js, received)) = self.joint else {
            let line = format!("waiting for {}", self.ports.joint_state.service());
            return self.waiting(&line);
        };
        if age_s(received) > JOINT_STATE_TIMEOUT_S {
            let line = format!("no joint state for {:.2} s: waiting", age_s(received));
            return self.waiting(&line);
        }
        let Some(frame) = self.frame.clone() else {
            let line = format!("waiting for features on {}", self.ports.features.service());
            return self.waiting(&line);
        };
        if let Some(held_s) = self.vision_hold.resumed(now) {
            tracing::info!("features back after {held_s:.1} s: resuming");
        }
        let input = LawInput {
            now_ns: now,
            dt_s: self.s.dt_s,
            joint_state: &js,
            reference: reference_of(&js),
            frame: &frame,
            desired_px: &self.s.desired_px,
            pose: self.pose.as_ref(),
        };
        let started = now_ns();
        let outcome = law.step(&input);
        let solve_ns = now_ns() - started;
        let (qd_law, report) = match outcome {
            Err(stop) => return end(stop.state, format!("{}: {}", law.name(), stop.reason), 1),
            Ok(LawOutcome::Wait { reason }) => {
                return self.hold(true, control_state::STOPPED_FAULT, &reason);
            }
            Ok(LawOutcome::Move { qd_rad_s, report }) => (qd_rad_s, report),
        };
        if let Some(held_s) = self.law_hold.resumed(now) {
            tracing::info!(
                "{} has its inputs again after {held_s:.1} s: resuming",
                law.name()
            );
        }
        if let Some(f) = self.frame.as_mut() {
            f.fresh = false;
        }
        let elapsed_s = self.last_step_ns.map_or(0.0, |t| (now - t) as f64 * 1e-9);
        self.last_step_ns = Some(now);
        if frame.fresh {
            let stamp_s = self
                .last_stamp_ns
                .map_or(0.0, |t| frame.stamp_ns.saturating_sub(t) as f64 * 1e-9);
            self.last_stamp_ns = Some(frame.stamp_ns);
            if self.finish.update(report.rms_px, stamp_s) {
                let line = format!(
                    "RMS error <= {} px for {} s (now {:.3} px, {} features)",
                    self.s.converge_rms_px,
                    self.s.converge_hold_s,
                    report.rms_px,
                    report.features_used
                );
                return Step::End {
                    state: control_state::CONVERGED,
                    reason: line,
                    code: 0,
                    report: Some(report),
                };
            }
        }
        let limits = &self.s.limits;
        let pinned = pinned_joint(
            &js.q_ref_rad,
            &qd_law,
            self.s.dt_s,
            &limits.q_min_rad,
            &limits.q_max_rad,
        );
        if let (Some(p), Some(held_s)) = (pinned, self.limit_watch.update(pinned.as_ref(), now)) {
            let why = format!(
                "joint limit: the law drives {} for {held_s:.1} s (RMS {:.2} px)",
                p.describe(),
                report.rms_px
            );
            return fault_with(why, report);
        }
        if self.stall.update(report.rms_px, elapsed_s) {
            let why = format!(
                "no progress for {:.1} s, RMS {:.2} px",
                self.stall.since_progress_s(),
                report.rms_px
            );
            return fault_with(why, report);
        }
        let shaped = shape_velocity(
            &input.reference,
            &qd_law,
            self.s.dt_s,
            self.s.velocity_fraction,
            limits,
        );
        let Some(Shaped { segment, over }) = shaped else {
            let why = format!("{}: non-finite joint velocity", law.name());
            return end(control_state::STOPPED_FAULT, why, 1);
        };
        let input_ns = frame.received_ns;
        let sent = self.ports.command.publish_with(frame.origin_ns, |c| {
            c.header.input_ns = input_ns;
            c.q_target_rad = segment.q_target_rad;
            c.qd_target_rad_s = segment.qd_target_rad_s;
            c.duration_s = segment.duration_s;
        });
        if let Err(e) = sent {
            return end(control_state::STOPPED_FAULT, format!("bus: {e}"), 1);
        }
        if segment.fits != self.segments_fit {
            self.segments_fit = segment.fits;
            if !segment.fits {
                self.warning = "no segment within the velocity and acceleration limits \
                                from the current reference: sent the nearest"
                    .into();
                tracing::warn!("{}", self.warning);
            }
        }
        let mut flags = report.active_flags;
        if over > 1.0 {
            flags |= active_constraint::VELOCITY_LIMIT;
        }
        if pinned.is_some() {
            flags |= active_constraint::JOINT_LIMIT;
        }
        let line = self.warning.clone();
        let state = control_state::SERVOING;
        self.publish(
            state,
            &line,
            segment.q_target_rad,
            solve_ns,
            flags,
            Some(&report),
        );
        Step::Continue
    }

    fn publish(
        &mut self,
        state: u32,
        reason: &str,
        q_target_rad: common::msg::Joints,
        solve_ns: u64,
        active_flags: u32,
        report: Option<&StepReport>,
    ) {
        if self.last_state != Some(state) {
            // A final state gets its one line from `finish`.
            if !control_state::is_final(state) {
                tracing::info!("state: {}", control_state::name(state));
            }
            self.last_state = Some(state);
        }
        self.step += 1;
        let origin_ns = self.origin_ns();
        self.ports.publish_status(&StatusLine {
            step: self.step,
            state,
            reason,
            q_target_rad,
            solve_ns,
            active_flags,
            report,
            origin_ns,
        });
    }

    fn finish(&mut self, state: u32, reason: &str, code: i32, report: Option<&StepReport>) -> i32 {
        self.step += 1;
        let origin_ns = self.origin_ns();
        self.ports.finish(&RunEnd {
            state,
            reason,
            code,
            step: self.step,
            joint: self.joint.map(|(js, _)| js),
            report,
            dt_s: self.s.dt_s,
            limits: &self.s.limits,
            origin_ns,
        })
    }
}

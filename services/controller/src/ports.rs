//! The runtime's bus side: its ports, `control/status`, and the final stop
//! of the arm with the joint server's verdict awaited.

use common::bus::{Bus, BusError, Publisher, SHUTDOWN_POLL, StatusReporter, Subscriber};
use common::msg::{
    ControlStatus, Features, JointCommand, JointState, Joints, PoseEstimate, control_state,
    process_state, write_text,
};
use common::timing::now_ns;
use common::trajectory::{CommandLimits, stop_command};

use crate::inputs::reference_of;
use crate::law::StepReport;

/// How long a final stop command waits for the joint server's verdict, s.
const STOP_ACK_TIMEOUT_S: f64 = 0.3;

/// Every port of a controller process.
pub struct Ports {
    pub features: Subscriber<Features>,
    pub joint_state: Subscriber<JointState>,
    pub pose: Subscriber<PoseEstimate>,
    pub command: Publisher<JointCommand>,
    pub control: Publisher<ControlStatus>,
    pub status: StatusReporter,
}

/// One `control/status` message.
pub struct StatusLine<'a> {
    pub step: u64,
    pub state: u32,
    pub reason: &'a str,
    pub q_target_rad: Joints,
    pub solve_ns: u64,
    /// `active_constraint` bits (the law's and the runtime's).
    pub active_flags: u32,
    pub report: Option<&'a StepReport>,
    /// Exposure of the features the step used, ns.
    pub origin_ns: u64,
}

impl Ports {
    pub fn open(bus: &Bus, period_ns: u64) -> Result<Self, BusError> {
        Ok(Ports {
            features: bus.subscriber_with_buffer::<Features>(4)?,
            joint_state: bus.subscriber_with_buffer::<JointState>(4)?,
            pose: bus.subscriber_with_buffer::<PoseEstimate>(2)?,
            command: bus.publisher::<JointCommand>()?,
            control: bus.publisher::<ControlStatus>()?,
            status: bus.status_reporter(period_ns)?,
        })
    }

    pub fn publish_status(&mut self, line: &StatusLine<'_>) {
        let report = line.report;
        let sent = self.control.publish_with(line.origin_ns, |s| {
            s.step = line.step;
            s.state = line.state;
            s.active_flags = line.active_flags;
            s.solve_ns = line.solve_ns;
            s.dcc_ns = 0;
            s.sqp_iterations = report.map_or(0, |r| r.iterations);
            s.dcc_verdict = u32::MAX;
            s.cost = report.map_or(f64::NAN, |r| r.cost);
            s.rms_px = report.map_or(f64::NAN, |r| r.rms_px);
            s.clearance_m = f64::NAN;
            s.features_used = report.map_or(0, |r| r.features_used as u32);
            s.q_target_rad = line.q_target_rad;
            write_text(&mut s.reason, line.reason);
        });
        if let Err(e) = sent {
            self.status.record_error(&e.to_string());
        }
    }

    /// Commands the arm from its reference's state now to rest within the
    /// limits; the stop's target and the command's sequence number.
    pub fn halt(
        &mut self,
        js: &JointState,
        dt_s: f64,
        limits: &CommandLimits,
        origin_ns: u64,
    ) -> Option<(Joints, u64)> {
        let stop = stop_command(&reference_of(js), dt_s, limits);
        let (target, duration_s) =
            stop.map_or((js.q_ref_rad, dt_s), |c| (c.q_target_rad, c.duration_s));
        match self.command.publish_with(origin_ns, |c| {
            c.q_target_rad = target;
            c.qd_target_rad_s = [0.0; 6];
            c.duration_s = duration_s;
        }) {
            Ok(seq) => Some((target, seq)),
            Err(e) => {
                tracing::error!("stop command not sent (the joint server's watchdog brakes): {e}");
                None
            }
        }
    }

    /// The run's end: stops the arm (from the reference as it is now, if a
    /// joint state is known), waits for the joint server's verdict,
    /// reports `state` with `reason`, logs one line and returns `code`.
    pub fn finish(&mut self, end: &RunEnd<'_>) -> i32 {
        let joint = self.joint_state.latest().ok().flatten().or(end.joint);
        let mut q_target = [f64::NAN; 6];
        if let Some(js) = joint
            && let Some((target, seq)) = self.halt(&js, end.dt_s, end.limits, end.origin_ns)
        {
            q_target = target;
            self.await_stop(seq, js.commands_rejected);
        }
        self.publish_status(&StatusLine {
            step: end.step,
            state: end.state,
            reason: end.reason,
            q_target_rad: q_target,
            solve_ns: 0,
            active_flags: 0,
            report: end.report,
            origin_ns: end.origin_ns,
        });
        let line = format!("{}: {}", control_state::name(end.state), end.reason);
        if end.code == 0 {
            tracing::info!("{line}");
            self.status.set_state(process_state::FINISHED);
        } else {
            tracing::error!("{line}");
            self.status.record_error(&line);
            self.status.set_state(process_state::FAILED);
        }
        let _ = self.status.publish_now();
        end.code
    }

    /// Waits (blocking, bounded) until the joint server took or refused the
    /// stop command `seq`, so the process does not exit before delivery.
    fn await_stop(&mut self, seq: u64, rejected_before: u64) {
        let deadline = now_ns() + (STOP_ACK_TIMEOUT_S * 1e9) as u64;
        while now_ns() < deadline {
            let mut verdict = None;
            let _ = self.joint_state.drain(|js| {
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
                .joint_state
                .wait(core::time::Duration::from_nanos(left).min(SHUTDOWN_POLL));
        }
        tracing::warn!("no joint-server verdict on the stop command within {STOP_ACK_TIMEOUT_S} s");
    }
}

/// How a run ends.
pub struct RunEnd<'a> {
    pub state: u32,
    pub reason: &'a str,
    pub code: i32,
    pub step: u64,
    /// The last known joint state, if none is newer.
    pub joint: Option<JointState>,
    pub report: Option<&'a StepReport>,
    pub dt_s: f64,
    pub limits: &'a CommandLimits,
    pub origin_ns: u64,
}

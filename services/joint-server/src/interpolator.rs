//! The reference generator the 1 kHz joint loop calls every cycle
//! (thesis 6.9.1: quintic interpolation of 10-30 Hz setpoints; docs/DESIGN.md
//! §7 (joint server)).
//!
//! The reference is a piecewise function of absolute time, and every
//! transition happens at its exact instant, not at the next loop tick: a
//! segment ends at start + T, a brake starts exactly when the watchdog
//! expires or when the stop distance reaches a joint limit. So the reference
//! is C2 whatever the loop's jitter, and the loop only samples it.
//!
//! ```text
//!            accept             end, qd = 0
//! Holding ----------> Segment ---------------> Holding
//!    ^                 |   ^ accept (from any state, C2 from the reference)
//!    | end             |   |
//!  Braking <------- Coasting   (end, qd != 0: constant velocity, C2 since
//!           watchdog or        the quintic ends with qdd = 0)
//!           limit ahead
//! ```
//!
//! Safety invariant: every accepted segment ends in a state whose coast
//! stop stays inside the limits (`safety`), and a coast brakes no later than
//! that stop allows, so without further commands the reference stays inside
//! the limits and comes to rest.

use std::fmt;

use crate::JOINTS;
use crate::braking::{self, coast_brake_delay_s, coast_stop_duration_s, stop_position};
use crate::safety::{Limits, LimitsError, Rejection, check_fresh, validate_command};
use crate::time_point::TimePoint;
use common::trajectory::{JointRef, Quintic};

/// What the reference is doing, for the status message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// At rest.
    Holding,
    /// Following a commanded quintic.
    Segment,
    /// A segment ended with non-zero velocity: constant velocity.
    Coasting,
    /// Decelerating to rest.
    Braking,
}

/// Why a brake started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BrakeReason {
    /// No accepted command for `Limits::watchdog_segments` segment
    /// durations.
    Watchdog,
    /// A coasting joint reached its stopping distance from a limit.
    JointLimit,
    /// [`Interpolator::request_stop`].
    Requested,
}

/// Why an interpolator could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitError {
    /// The limits are inconsistent.
    Limits(LimitsError),
    /// The initial position of `joint` is not finite.
    NotFinite { joint: usize },
}

impl fmt::Display for InitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Limits(e) => e.fmt(f),
            Self::NotFinite { joint } => {
                write!(f, "initial position of joint q{} is not finite", joint + 1)
            }
        }
    }
}

impl std::error::Error for InitError {}

#[derive(Debug, Clone, Copy)]
enum Motion {
    Hold {
        q: [f64; JOINTS],
    },
    Segment {
        seg: Quintic,
        start: TimePoint,
    },
    Coast {
        q: [f64; JOINTS],
        qd: [f64; JOINTS],
        start: TimePoint,
        /// Duration of the coast stop (a function of `qd` only), s.
        stop_s: f64,
        brake_at: TimePoint,
        reason: BrakeReason,
    },
    Brake {
        seg: Quintic,
        start: TimePoint,
    },
}

fn coast_state(q: &[f64; JOINTS], qd: &[f64; JOINTS], t_s: f64) -> JointRef {
    JointRef {
        q: std::array::from_fn(|j| q[j] + qd[j] * t_s),
        qd: *qd,
        qdd: [0.0; JOINTS],
    }
}

/// Quintic reference generator with validation, watchdog and braking.
#[derive(Debug, Clone)]
pub struct Interpolator {
    limits: Limits,
    motion: Motion,
    /// Latest time seen, ns: the reference never runs backwards.
    now_ns: u64,
    /// When a coast must brake at the latest regardless of limits, and
    /// why: the watchdog expiry, or now after a deferred stop request.
    brake_deadline: Option<(TimePoint, BrakeReason)>,
    accepted: u64,
    rejected: u64,
    last_rejection: Option<Rejection>,
    watchdog_fired: bool,
    watchdog_trips: u64,
    limit_brakes: u64,
    last_brake: Option<BrakeReason>,
}

impl Interpolator {
    /// Holding at `initial_q_rad` (the measured position at start-up). A
    /// start outside the joint limits is allowed: commands may then only
    /// move that joint back inside.
    pub fn new(initial_q_rad: [f64; JOINTS], limits: Limits) -> Result<Self, InitError> {
        limits.validate().map_err(InitError::Limits)?;
        if let Some(joint) = initial_q_rad.iter().position(|q| !q.is_finite()) {
            return Err(InitError::NotFinite { joint });
        }
        Ok(Self {
            limits,
            motion: Motion::Hold { q: initial_q_rad },
            now_ns: 0,
            brake_deadline: None,
            accepted: 0,
            rejected: 0,
            last_rejection: None,
            watchdog_fired: false,
            watchdog_trips: 0,
            limit_brakes: 0,
            last_brake: None,
        })
    }

    /// Validates a command (target position, rad; target velocity, rad/s;
    /// duration, s; stamp, ns) against the reference at `now_ns` and, if it
    /// passes, starts its quintic from that reference (C2). On rejection the
    /// current motion continues unchanged.
    pub fn accept(
        &mut self,
        now_ns: u64,
        cmd_stamp_ns: u64,
        q_target_rad: &[f64; JOINTS],
        qd_target_rad_s: &[f64; JOINTS],
        duration_s: f64,
    ) -> Result<(), Rejection> {
        let now = self.observe(now_ns);
        self.advance(now);
        let current = self.sample(now);
        let checked =
            check_fresh(now, cmd_stamp_ns, self.limits.max_command_age_s).and_then(|()| {
                validate_command(
                    &current,
                    q_target_rad,
                    qd_target_rad_s,
                    duration_s,
                    &self.limits,
                )
            });
        match checked {
            Ok(seg) => {
                let start = TimePoint::at(now);
                self.motion = Motion::Segment { seg, start };
                let expiry = start.plus(self.limits.watchdog_segments * duration_s);
                self.brake_deadline = Some((expiry, BrakeReason::Watchdog));
                self.watchdog_fired = false;
                self.accepted += 1;
                Ok(())
            }
            Err(r) => {
                self.rejected += 1;
                self.last_rejection = Some(r);
                Err(r)
            }
        }
    }

    /// The reference at `now_ns`, after applying every transition due.
    pub fn step(&mut self, now_ns: u64) -> JointRef {
        let now = self.observe(now_ns);
        self.advance(now);
        self.sample(now)
    }

    /// Starts the shortest smooth stop from the reference at `now_ns`
    /// (shutdown, upstream fault). Returns `true` if the reference is now
    /// braking or at rest. A coasting arm takes its coast stop. Mid-segment,
    /// if no stop from the current state stays within every limit (possible
    /// near a limit), the validated segment continues and its coast stop,
    /// known to be safe, follows at its end; then `false`.
    pub fn request_stop(&mut self, now_ns: u64) -> bool {
        let now = self.observe(now_ns);
        self.advance(now);
        let at = TimePoint::at(now);
        match self.motion {
            Motion::Hold { .. } | Motion::Brake { .. } => true,
            Motion::Coast { .. } => {
                if let Motion::Coast {
                    brake_at, reason, ..
                } = &mut self.motion
                {
                    (*brake_at, *reason) = (at, BrakeReason::Requested);
                }
                self.advance(now);
                true
            }
            // Already deferred: do not repeat the (costly, futile) search
            // every cycle.
            Motion::Segment { .. }
                if matches!(self.brake_deadline, Some((_, BrakeReason::Requested))) =>
            {
                false
            }
            Motion::Segment { .. } => match braking::plan_stop(&self.sample(now), &self.limits) {
                Some(seg) => {
                    self.motion = Motion::Brake { seg, start: at };
                    self.last_brake = Some(BrakeReason::Requested);
                    true
                }
                None => {
                    self.brake_deadline = Some((at, BrakeReason::Requested));
                    false
                }
            },
        }
    }

    /// What the reference is doing now.
    pub fn state(&self) -> State {
        match self.motion {
            Motion::Hold { .. } => State::Holding,
            Motion::Segment { .. } => State::Segment,
            Motion::Coast { .. } => State::Coasting,
            Motion::Brake { .. } => State::Braking,
        }
    }

    /// The most recent rejection, if any.
    pub fn last_rejection(&self) -> Option<Rejection> {
        self.last_rejection
    }

    /// Commands accepted since start.
    pub fn accepted_count(&self) -> u64 {
        self.accepted
    }

    /// Commands rejected since start.
    pub fn rejected_count(&self) -> u64 {
        self.rejected
    }

    /// True if the watchdog braked the arm since the last accepted command.
    pub fn watchdog_fired(&self) -> bool {
        self.watchdog_fired
    }

    /// Watchdog brakes since start.
    pub fn watchdog_trips(&self) -> u64 {
        self.watchdog_trips
    }

    /// Brakes started because a coasting joint approached a limit.
    pub fn limit_brakes(&self) -> u64 {
        self.limit_brakes
    }

    /// Why the most recent brake started.
    pub fn last_brake_reason(&self) -> Option<BrakeReason> {
        self.last_brake
    }

    /// The limits commands are validated against.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Test hook: follow `seg` from `now_ns` as if accepted (any start).
    #[cfg(test)]
    pub(crate) fn force_segment(&mut self, now_ns: u64, seg: Quintic) {
        let now = self.observe(now_ns);
        self.motion = Motion::Segment {
            seg,
            start: TimePoint::at(now),
        };
    }

    fn observe(&mut self, now_ns: u64) -> u64 {
        self.now_ns = self.now_ns.max(now_ns);
        self.now_ns
    }

    /// Applies every transition whose instant is at or before `now`.
    fn advance(&mut self, now: u64) {
        loop {
            let motion = self.motion;
            let next = match motion {
                Motion::Hold { .. } => None,
                Motion::Segment { seg, start } => (start.until_ns(now) >= seg.duration_s())
                    .then(|| self.after_segment(&seg.end(), start.plus(seg.duration_s()))),
                Motion::Brake { seg, start } => (start.until_ns(now) >= seg.duration_s())
                    .then(|| Motion::Hold { q: seg.end().q }),
                Motion::Coast {
                    q,
                    qd,
                    start,
                    stop_s,
                    brake_at,
                    reason,
                } => (brake_at.until_ns(now) >= 0.0).then(|| {
                    self.begin_coast_brake(
                        &coast_state(&q, &qd, start.until(brake_at)),
                        stop_s,
                        brake_at,
                        reason,
                    )
                }),
            };
            match next {
                Some(m) => self.motion = m,
                None => return,
            }
        }
    }

    /// What follows a segment that reached `end` at instant `at`.
    fn after_segment(&self, end: &JointRef, at: TimePoint) -> Motion {
        if end.qd.iter().all(|&v| v == 0.0) {
            return Motion::Hold { q: end.q };
        }
        let stop_s = coast_stop_duration_s(&end.qd, &self.limits);
        let limit = coast_brake_delay_s(&end.q, &end.qd, stop_s, &self.limits)
            .map(|d| (d.delay_s, BrakeReason::JointLimit));
        let deadline = self.brake_deadline.map(|(t, why)| (at.until(t), why));
        let (delay_s, reason) = [limit, deadline]
            .into_iter()
            .flatten()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((0.0, BrakeReason::Watchdog));
        Motion::Coast {
            q: end.q,
            qd: end.qd,
            start: at,
            stop_s,
            brake_at: at.plus(delay_s),
            reason,
        }
    }

    /// The coast stop (braking law in `braking`) from `from`, a coasting
    /// state, starting at instant `at`.
    fn begin_coast_brake(
        &mut self,
        from: &JointRef,
        stop_s: f64,
        at: TimePoint,
        reason: BrakeReason,
    ) -> Motion {
        let q_stop: [f64; JOINTS] =
            std::array::from_fn(|j| stop_position(from.q[j], from.qd[j], 0.0, stop_s));
        match reason {
            BrakeReason::Watchdog => {
                self.watchdog_fired = true;
                self.watchdog_trips += 1;
            }
            BrakeReason::JointLimit => self.limit_brakes += 1,
            BrakeReason::Requested => {}
        }
        self.last_brake = Some(reason);
        match Quintic::new(from, &q_stop, &[0.0; JOINTS], stop_s) {
            Some(seg) => Motion::Brake { seg, start: at },
            // Unreachable: a coasting state is finite and stop_s >= MIN_STOP_S.
            None => Motion::Hold { q: from.q },
        }
    }

    /// The reference at `now` within the current motion.
    fn sample(&self, now: u64) -> JointRef {
        match self.motion {
            Motion::Hold { q } => JointRef::at_rest(q),
            Motion::Segment { seg, start } | Motion::Brake { seg, start } => {
                seg.sample(start.until_ns(now).max(0.0))
            }
            Motion::Coast { q, qd, start, .. } => {
                coast_state(&q, &qd, start.until_ns(now).max(0.0))
            }
        }
    }
}

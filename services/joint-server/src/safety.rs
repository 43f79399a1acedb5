//! Command validation (docs/DESIGN.md §7 (joint server)): the joint server clamps nothing silently.
//! A command that is not finite, stale, outside the joint or velocity
//! limits, or whose quintic would overshoot a limit, exceed the velocity or
//! acceleration limit, or end in a state from which the arm cannot stop
//! inside the limits, is rejected with a [`Rejection`] naming the joint, the
//! value and the allowed range. The arm then keeps its last safe reference.
//!
//! Invariant this module guarantees: an accepted segment, followed by no
//! further command, keeps the reference inside the limits forever (it ends
//! in a state whose coast-then-brake stop, see `braking`, stays inside).

use std::fmt;

use crate::JOINTS;
pub use crate::rejection::Rejection;
use common::trajectory::{JointRef, Quintic};

/// Slack for floating-point rounding when comparing against a limit (rad,
/// rad/s, rad/s^2). It absorbs evaluation error of exact extrema, not motion:
/// 1e-9 rad is four orders below encoder resolution.
pub const ROUNDING_SLACK: f64 = 1e-9;

/// Motion limits of the joint server. All per-joint arrays are in joint
/// order q1..q6.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lower joint limits, rad.
    pub q_min_rad: [f64; JOINTS],
    /// Upper joint limits, rad.
    pub q_max_rad: [f64; JOINTS],
    /// Symmetric velocity limits, rad/s, already scaled by the scenario's
    /// velocity scale.
    pub qd_max_rad_s: [f64; JOINTS],
    /// Symmetric acceleration limits, rad/s^2.
    pub qdd_max_rad_s2: [f64; JOINTS],
    /// Shortest accepted segment duration, s.
    pub min_duration_s: f64,
    /// Longest accepted segment duration, s.
    pub max_duration_s: f64,
    /// A command whose stamp is older than this when it is accepted is
    /// stale, s.
    pub max_command_age_s: f64,
    /// The watchdog brakes after this many durations of the last accepted
    /// segment without a new accepted command (docs/DESIGN.md §7 (joint server): 3). At least 1, so
    /// it can only act once the segment has ended.
    pub watchdog_segments: f64,
}

// The tables print 3.1416 and 3.14; they are the thesis's rounded values,
// kept verbatim, not approximations of pi to replace.

/// Full-speed velocity limits, thesis Table 6.3, rad/s.
#[allow(clippy::approx_constant)]
pub const CRS_A465_QD_MAX_RAD_S: [f64; JOINTS] = [3.14, 3.14, 3.14, 2.99, 3.02, 2.99];

impl Limits {
    /// CRS A465 limits (thesis Tables 6.2, 6.3) with velocities scaled by
    /// `velocity_scale` (0.05 in the thesis experiment) and a uniform
    /// acceleration limit. The thesis gives no acceleration limit; the
    /// duration and age bounds are tuning defaults the scenario overrides:
    /// 5 ms to 2 s segments (controllers run at 10-30 Hz), a 0.25 s
    /// maximum command age (2.5 periods at 10 Hz) and the watchdog after
    /// 3 segment durations (docs/DESIGN.md §7 (joint server)).
    pub fn crs_a465(velocity_scale: f64, qdd_max_rad_s2: f64) -> Self {
        let table = common::robot::JointLimits::crs_a465();
        Self {
            q_min_rad: table.q_min_rad,
            q_max_rad: table.q_max_rad,
            qd_max_rad_s: CRS_A465_QD_MAX_RAD_S.map(|v| v * velocity_scale),
            qdd_max_rad_s2: [qdd_max_rad_s2; JOINTS],
            min_duration_s: 0.005,
            max_duration_s: 2.0,
            max_command_age_s: 0.25,
            watchdog_segments: 3.0,
        }
    }

    /// Checks that the limits themselves make sense (finite, ordered,
    /// positive), so that validation against them is meaningful.
    pub fn validate(&self) -> Result<(), LimitsError> {
        for j in 0..JOINTS {
            let bad = |field| {
                Err(LimitsError {
                    field,
                    joint: Some(j),
                })
            };
            let (lo, hi) = (self.q_min_rad[j], self.q_max_rad[j]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad("q_min_rad < q_max_rad");
            }
            if !(self.qd_max_rad_s[j].is_finite() && self.qd_max_rad_s[j] > 0.0) {
                return bad("qd_max_rad_s > 0");
            }
            if !(self.qdd_max_rad_s2[j].is_finite() && self.qdd_max_rad_s2[j] > 0.0) {
                return bad("qdd_max_rad_s2 > 0");
            }
        }
        let (lo, hi) = (self.min_duration_s, self.max_duration_s);
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return Err(LimitsError {
                field: "0 < min_duration_s <= max_duration_s",
                joint: None,
            });
        }
        if !(self.max_command_age_s.is_finite() && self.max_command_age_s > 0.0) {
            return Err(LimitsError {
                field: "max_command_age_s > 0",
                joint: None,
            });
        }
        if !(self.watchdog_segments.is_finite() && self.watchdog_segments >= 1.0) {
            return Err(LimitsError {
                field: "watchdog_segments >= 1",
                joint: None,
            });
        }
        Ok(())
    }
}

/// Limits that violate their own consistency rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LimitsError {
    /// The rule that failed, e.g. `"qd_max_rad_s > 0"`.
    pub field: &'static str,
    /// Joint index 0..6, if the rule is per joint.
    pub joint: Option<usize>,
}

impl fmt::Display for LimitsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.joint {
            Some(j) => write!(f, "invalid limits: joint q{} needs {}", j + 1, self.field),
            None => write!(f, "invalid limits: needs {}", self.field),
        }
    }
}

impl std::error::Error for LimitsError {}

/// Rejects a command whose stamp is more than `max_age_s` before `now_ns`,
/// or (a clock mismatch, not a race) more than `max_age_s` after it. Both
/// stamps are CLOCK_MONOTONIC ns. A stamp slightly after `now_ns` is normal:
/// the loop reads its clock at the cycle start, the command may be newer.
pub fn check_fresh(now_ns: u64, stamp_ns: u64, max_age_s: f64) -> Result<(), Rejection> {
    let age_s = (i128::from(now_ns) - i128::from(stamp_ns)) as f64 * 1e-9;
    if age_s.abs() > max_age_s {
        return Err(Rejection::Stale { age_s, max_age_s });
    }
    Ok(())
}

/// Validates a command against the current reference and the limits and,
/// if it passes, returns the quintic from `current_ref` to (`q_target_rad`,
/// `qd_target_rad_s`, 0) over `duration_s`. Checks run cheapest first.
pub fn validate_command(
    current_ref: &JointRef,
    q_target_rad: &[f64; JOINTS],
    qd_target_rad_s: &[f64; JOINTS],
    duration_s: f64,
    limits: &Limits,
) -> Result<Quintic, Rejection> {
    let finite = |field, v: &[f64; JOINTS]| match v.iter().position(|x| !x.is_finite()) {
        Some(j) => Err(Rejection::NotFinite {
            field,
            joint: Some(j),
        }),
        None => Ok(()),
    };
    finite("q_target", q_target_rad)?;
    finite("qd_target", qd_target_rad_s)?;
    if !duration_s.is_finite() {
        return Err(Rejection::NotFinite {
            field: "duration_s",
            joint: None,
        });
    }
    // The reference is ours, but a corrupted one must never start a segment.
    finite("current reference q", &current_ref.q)?;
    finite("current reference qd", &current_ref.qd)?;
    finite("current reference qdd", &current_ref.qdd)?;
    let (min_s, max_s) = (limits.min_duration_s, limits.max_duration_s);
    if !(duration_s >= min_s && duration_s <= max_s) {
        return Err(Rejection::BadDuration {
            value_s: duration_s,
            min_s,
            max_s,
        });
    }
    for j in 0..JOINTS {
        let (min_rad, max_rad) = (limits.q_min_rad[j], limits.q_max_rad[j]);
        let q_rad = q_target_rad[j];
        if !(q_rad >= min_rad && q_rad <= max_rad) {
            return Err(Rejection::TargetOutOfLimits {
                joint: j,
                q_rad,
                min_rad,
                max_rad,
            });
        }
        let (qd_rad_s, limit_rad_s) = (qd_target_rad_s[j], limits.qd_max_rad_s[j]);
        if qd_rad_s.abs() > limit_rad_s {
            return Err(Rejection::TargetVelocityOutOfLimits {
                joint: j,
                qd_rad_s,
                limit_rad_s,
            });
        }
    }
    let seg = Quintic::new(current_ref, q_target_rad, qd_target_rad_s, duration_s).ok_or(
        Rejection::NotFinite {
            field: "segment",
            joint: None,
        },
    )?;
    let ext = seg.extrema();
    for j in 0..JOINTS {
        let (min_rad, max_rad) = (limits.q_min_rad[j], limits.q_max_rad[j]);
        // A reference already outside a limit (an arm started outside its
        // range) may move back in, never further out.
        let q0 = current_ref.q[j];
        let (lo, hi) = (min_rad.min(q0), max_rad.max(q0));
        for extremum_rad in [ext.q_min_rad[j], ext.q_max_rad[j]] {
            if extremum_rad < lo - ROUNDING_SLACK || extremum_rad > hi + ROUNDING_SLACK {
                return Err(Rejection::PathOutOfLimits {
                    joint: j,
                    extremum_rad,
                    min_rad,
                    max_rad,
                });
            }
        }
        let (peak_rad_s, limit_rad_s) = (ext.qd_abs_max_rad_s[j], limits.qd_max_rad_s[j]);
        if peak_rad_s > limit_rad_s + ROUNDING_SLACK {
            return Err(Rejection::VelocityInfeasible {
                joint: j,
                peak_rad_s,
                limit_rad_s,
            });
        }
        let (peak_rad_s2, limit_rad_s2) = (ext.qdd_abs_max_rad_s2[j], limits.qdd_max_rad_s2[j]);
        if peak_rad_s2 > limit_rad_s2 + ROUNDING_SLACK {
            return Err(Rejection::AccelerationInfeasible {
                joint: j,
                peak_rad_s2,
                limit_rad_s2,
            });
        }
    }
    let end = seg.end();
    if let Some(d) = common::trajectory::stopping::end_cannot_stop(
        &end.q,
        &end.qd,
        &limits.q_min_rad,
        &limits.q_max_rad,
        &limits.qdd_max_rad_s2,
    ) {
        return Err(Rejection::CannotStop {
            joint: d.joint,
            stop_rad: d.stop_rad,
            bound_rad: d.bound_rad,
            limit_rad: if end.qd[d.joint] > 0.0 {
                limits.q_max_rad[d.joint]
            } else {
                limits.q_min_rad[d.joint]
            },
        });
    }
    Ok(seg)
}

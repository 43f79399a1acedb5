//! The true object motion in a record (`sim/truth`, scenario
//! `[truth.object_motion]`) and how well the observer's twist estimate
//! (`vision/pose`, `PoseEstimate::object_twist_base`) followed it: for the
//! run summary and the report's `object_velocity` plot.
//!
//! The true twist is the plain finite difference of consecutive `sim/truth`
//! object poses bTo (100 Hz), not smoothed:
//!
//!   v = (p_{k+1} - p_k) / dt            (velocity of the object-frame origin),
//!   w = log(R_{k+1} R_k^T) / dt         (angular velocity, base frame),
//!
//! the convention of the observer's state. The simulation integrates a
//! piecewise-constant twist exactly, so inside a segment the quotient IS the
//! segment's twist; only the interval straddling a segment boundary shows an
//! average. `dt` is the publisher's stamp difference (`header.stamp_ns`; the
//! receive stamps when a stamp is missing or not increasing: the recorder
//! drains in batches, so receive stamps jitter by milliseconds, while the
//! stamps only carry the joint loop's wake-up lateness, tens of us, i.e.
//! ~0.3 % of a 10 ms step). Each quotient holds on `[recv_k, recv_{k+1})` of
//! the record's receive-time axis (`recv_ns`), like every other series of
//! the summary and the plots.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::reader::Record;
use crate::msg::control_state;

/// Least true speed of the object origin counted as motion, m/s (the
/// round-off of a still pose is ~1e-14 m/s at 100 Hz).
pub const MOVING_SPEED_M_S: f64 = 1e-6;
/// Least true angular rate counted as motion, rad/s.
pub const MOVING_RATE_RAD_S: f64 = 1e-6;
/// How long after each motion interval the velocity error still counts, s:
/// the estimate must also come back to rest.
pub const SETTLE_WINDOW_S: f64 = 1.0;
/// Largest estimate lag searched, s, and the search step, s.
pub const MAX_LAG_S: f64 = 1.0;
pub const LAG_STEP_S: f64 = 0.01;

/// The true twist `[vx, vy, vz, wx, wy, wz]` (m/s, rad/s, base frame) over
/// one interval between two `sim/truth` samples, `[from_ns, to_ns)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthTwist {
    pub from_ns: u64,
    pub to_ns: u64,
    pub twist: [f64; 6],
}

impl TruthTwist {
    /// Velocity of the object origin, m/s.
    pub fn linear(&self) -> Vector3<f64> {
        Vector3::new(self.twist[0], self.twist[1], self.twist[2])
    }

    /// Angular velocity, rad/s.
    pub fn angular(&self) -> Vector3<f64> {
        Vector3::new(self.twist[3], self.twist[4], self.twist[5])
    }

    /// The object moved over this interval (either threshold exceeded).
    pub fn is_moving(&self) -> bool {
        self.linear().norm() > MOVING_SPEED_M_S || self.angular().norm() > MOVING_RATE_RAD_S
    }
}

/// How far the estimated twist was from the truth (`summary.json` field
/// `object_velocity_error`), over the valid estimates received while the
/// object moved and for [`SETTLE_WINDOW_S`] after each motion interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectVelocityError {
    /// Valid estimates in the window.
    pub samples: usize,
    /// RMS of |v_est - v_true|, m/s.
    pub linear_rms_m_s: f64,
    /// Largest |v_est - v_true|, m/s.
    pub linear_max_m_s: f64,
    /// RMS of |w_est - w_true|, rad/s.
    pub angular_rms_rad_s: f64,
    /// Largest |w_est - w_true|, rad/s.
    pub angular_max_rad_s: f64,
    /// Delay of the true velocity (0 to [`MAX_LAG_S`] in [`LAG_STEP_S`])
    /// that fits the estimated one best: least mean |v_est(t) -
    /// v_true(t - lag)|^2 over the window, s (`None` under 2 samples or
    /// without true linear motion, [`MOVING_SPEED_M_S`]).
    #[serde(default)]
    pub linear_lag_s: Option<f64>,
    /// The same for the angular velocity, s.
    #[serde(default)]
    pub angular_lag_s: Option<f64>,
}

/// The true object motion of a record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjectMotionTruth {
    /// One twist per pair of consecutive `sim/truth` samples, in time order.
    pub twists: Vec<TruthTwist>,
    /// Maximal runs of moving intervals, `[start_ns, end_ns]` receive
    /// stamps: the last sample at rest before, the first at rest after.
    pub moving: Vec<(u64, u64)>,
}

impl ObjectMotionTruth {
    /// Differentiates the record's `sim/truth` object poses.
    pub fn of_record(record: &Record) -> ObjectMotionTruth {
        let samples: Vec<_> = record
            .sim_truth()
            .map(|(recv, s)| (recv, s.header.stamp_ns, s.b_t_o.to_isometry()))
            .collect();
        let mut twists = Vec::with_capacity(samples.len().saturating_sub(1));
        for pair in samples.windows(2) {
            let ((r0, s0, p0), (r1, s1, p1)) = (&pair[0], &pair[1]);
            let dt_ns = if *s0 != 0 && s1 > s0 {
                s1 - s0
            } else {
                r1.saturating_sub(*r0)
            };
            if dt_ns == 0 || r1 <= r0 {
                continue;
            }
            let dt_s = dt_ns as f64 * 1e-9;
            let v = (p1.translation.vector - p0.translation.vector) / dt_s;
            let w = (p1.rotation * p0.rotation.inverse()).scaled_axis() / dt_s;
            twists.push(TruthTwist {
                from_ns: *r0,
                to_ns: *r1,
                twist: [v.x, v.y, v.z, w.x, w.y, w.z],
            });
        }
        let mut moving: Vec<(u64, u64)> = Vec::new();
        for t in twists.iter().filter(|t| t.is_moving()) {
            match moving.last_mut() {
                Some(last) if last.1 == t.from_ns => last.1 = t.to_ns,
                _ => moving.push((t.from_ns, t.to_ns)),
            }
        }
        ObjectMotionTruth { twists, moving }
    }

    /// The true object pose changed during the record.
    pub fn moved(&self) -> bool {
        !self.moving.is_empty()
    }

    /// Receive stamp from which the object stays still: the first sample at
    /// its final pose. `None` if it never moved or still moved at the last
    /// sample.
    pub fn still_at_ns(&self) -> Option<u64> {
        let (_, end) = *self.moving.last()?;
        let last = self.twists.last()?;
        (!last.is_moving()).then_some(end)
    }

    /// The true twist at `t_ns` (the interval holding it); `None` outside
    /// the sampled span.
    pub fn twist_at(&self, t_ns: u64) -> Option<&TruthTwist> {
        let i = self.twists.partition_point(|t| t.to_ns <= t_ns);
        self.twists.get(i).filter(|t| t.from_ns <= t_ns)
    }

    /// Whether `t_ns` lies in a motion interval or within
    /// [`SETTLE_WINDOW_S`] after one.
    pub fn in_error_window(&self, t_ns: u64) -> bool {
        let settle_ns = (SETTLE_WINDOW_S * 1e9) as u64;
        self.moving
            .iter()
            .any(|&(a, b)| t_ns >= a && t_ns <= b.saturating_add(settle_ns))
    }

    /// The estimate against the truth over the error window; `None` when the
    /// object never moved or no valid estimate fell in the window.
    pub fn velocity_error(&self, record: &Record) -> Option<ObjectVelocityError> {
        let estimates: Vec<Estimate> = record
            .poses()
            .filter(|(t, p)| {
                p.valid != 0
                    && p.object_twist_base.iter().all(|x| x.is_finite())
                    && self.in_error_window(*t)
            })
            .map(|(t_ns, p)| {
                let x = p.object_twist_base;
                Estimate {
                    t_ns,
                    v: Vector3::new(x[0], x[1], x[2]),
                    w: Vector3::new(x[3], x[4], x[5]),
                }
            })
            .collect();
        let mut n = 0usize;
        let (mut sv2, mut sw2, mut max_v, mut max_w) = (0.0, 0.0, 0.0f64, 0.0f64);
        for e in &estimates {
            let Some(truth) = self.twist_at(e.t_ns) else {
                continue;
            };
            let dv = (e.v - truth.linear()).norm();
            let dw = (e.w - truth.angular()).norm();
            n += 1;
            sv2 += dv * dv;
            sw2 += dw * dw;
            max_v = max_v.max(dv);
            max_w = max_w.max(dw);
        }
        (n > 0).then(|| ObjectVelocityError {
            samples: n,
            linear_rms_m_s: (sv2 / n as f64).sqrt(),
            linear_max_m_s: max_v,
            angular_rms_rad_s: (sw2 / n as f64).sqrt(),
            angular_max_rad_s: max_w,
            linear_lag_s: self.best_lag_s(&estimates, Part::Linear),
            angular_lag_s: self.best_lag_s(&estimates, Part::Angular),
        })
    }

    /// The truth delay that best fits `estimates` in one part of the twist
    /// (`part` picks linear or angular; see [`ObjectVelocityError`]).
    fn best_lag_s(&self, estimates: &[Estimate], part: Part) -> Option<f64> {
        let moves = estimates
            .iter()
            .filter_map(|e| self.twist_at(e.t_ns))
            .any(|t| part.truth(t).norm() > part.moving_threshold());
        if estimates.len() < 2 || !moves {
            return None;
        }
        let steps = (MAX_LAG_S / LAG_STEP_S).round() as u64;
        let mut best: Option<(f64, f64)> = None;
        for k in 0..=steps {
            let lag_ns = (k as f64 * LAG_STEP_S * 1e9).round() as u64;
            let (mut sum, mut m) = (0.0, 0usize);
            for e in estimates {
                let Some(truth) = e.t_ns.checked_sub(lag_ns).and_then(|s| self.twist_at(s)) else {
                    continue;
                };
                sum += (part.estimate(e) - part.truth(truth)).norm_squared();
                m += 1;
            }
            // A shift that loses most samples off the truth's start is no fit.
            if 2 * m < estimates.len() {
                continue;
            }
            let mean = sum / m as f64;
            if best.is_none_or(|(c, _)| mean < c) {
                best = Some((mean, k as f64 * LAG_STEP_S));
            }
        }
        best.map(|(_, lag)| lag)
    }
}

/// A valid estimate in the error window: receive stamp, v (m/s), w (rad/s).
struct Estimate {
    t_ns: u64,
    v: Vector3<f64>,
    w: Vector3<f64>,
}

/// The linear or the angular half of a twist.
#[derive(Clone, Copy)]
enum Part {
    Linear,
    Angular,
}

impl Part {
    fn estimate(self, e: &Estimate) -> Vector3<f64> {
        match self {
            Part::Linear => e.v,
            Part::Angular => e.w,
        }
    }

    /// [`MOVING_SPEED_M_S`] or [`MOVING_RATE_RAD_S`].
    fn moving_threshold(self) -> f64 {
        match self {
            Part::Linear => MOVING_SPEED_M_S,
            Part::Angular => MOVING_RATE_RAD_S,
        }
    }

    fn truth(self, t: &TruthTwist) -> Vector3<f64> {
        match self {
            Part::Linear => t.linear(),
            Part::Angular => t.angular(),
        }
    }
}

/// Receive stamp of the first converged control status at or after
/// `from_ns`, if the controller's final state is converged.
pub fn first_converged_from(record: &Record, from_ns: u64) -> Option<u64> {
    let (_, last) = record.control_status().last()?;
    if last.state != control_state::CONVERGED {
        return None;
    }
    record
        .control_status()
        .find(|(t, c)| *t >= from_ns && c.state == control_state::CONVERGED)
        .map(|(t, _)| t)
}

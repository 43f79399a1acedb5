//! Smooth stops (docs/DESIGN.md §7 (joint server): decelerate to rest within velocity and
//! acceleration limits).
//!
//! # The braking law
//!
//! From a reference state (q, v, a) a stop is the quintic to (q_stop, 0, 0)
//! over a duration `T`; `q_stop` is free. We take the minimum-jerk stop:
//! minimising the integral of jerk^2 with a free end position adds the
//! transversality condition q'''''(T) = 0, so the quintic coefficient c5
//! vanishes and the stop is a quartic. From the quintic boundary solution,
//! c5 = 0 gives
//!
//! ```text
//! q_stop = q + v T / 2 + a T^2 / 12
//! v(s)   = (1 - s)^2 [ v (1 + 2 s) + a T s ]          (s = t / T)
//! a(s)   = a (1 - s)(1 - 3 s) - 6 (v / T) s (1 - s)
//! ```
//!
//! With a = 0 (coasting, or the end of every segment) the velocity falls
//! monotonically from v to 0 (a smoothstep), never exceeds |v|, never
//! reverses, and the peak deceleration is 1.5 |v| / T at s = 1/2. The
//! shortest stop at the acceleration limit is then exactly
//! `T = 1.5 |v| / qdd_max` and its distance `v T / 2 = 0.75 v^2 / qdd_max`
//! (1.5 x the bang-bang distance: the price of a continuous acceleration).
//! All joints share one `T` (the slowest joint's), so a coasting arm stops
//! along its straight joint-space line.
//!
//! From a general state (a != 0) no closed form exists and the feasible set
//! of `T` need not be an interval (a large `T` makes `a T s` dominate the
//! velocity), so [`plan_stop`] searches `T` with the exact extrema of
//! `quintic`.

use crate::JOINTS;
use crate::safety::Limits;
use common::trajectory::{JointRef, Quintic};

pub use common::trajectory::stopping::{BRAKE_MARGIN_RAD, BrakeDelay, MIN_STOP_S, stop_position};

/// Geometric step of the duration search in [`plan_stop`].
const SEARCH_RATIO: f64 = 1.05;

/// The search stops at this multiple of its lower bound.
const SEARCH_SPAN: f64 = 64.0;

/// Relative rounding allowance on velocity and acceleration bounds.
const ULPS: f64 = 1.0 + 1e-12;

/// Bisection steps refining the first feasible duration (relative
/// resolution 0.05 / 2^40).
const BISECTIONS: usize = 40;

/// Shortest stop duration from a coasting state (see
/// `common::trajectory::stopping`), with the server's acceleration limits.
pub fn coast_stop_duration_s(qd_rad_s: &[f64; JOINTS], limits: &Limits) -> f64 {
    common::trajectory::stopping::coast_stop_duration_s(qd_rad_s, &limits.qdd_max_rad_s2)
}

/// The latest brake start for a coasting arm (see
/// `common::trajectory::stopping::coast_brake_delay_s`), with the server's
/// joint limits.
pub fn coast_brake_delay_s(
    q_rad: &[f64; JOINTS],
    qd_rad_s: &[f64; JOINTS],
    stop_s: f64,
    limits: &Limits,
) -> Option<BrakeDelay> {
    common::trajectory::stopping::coast_brake_delay_s(
        q_rad,
        qd_rad_s,
        stop_s,
        &limits.q_min_rad,
        &limits.q_max_rad,
    )
}

/// Shortest minimum-jerk stop from `from` that keeps |qdd| within the
/// acceleration limit, |qd| within the velocity limit, every joint inside
/// its position limits and, if possible, no joint reversing. Reversal is
/// given up only when no common duration allows it (a joint nearly stopped
/// while decelerating hard must reverse if the others need a long stop; it
/// does so within the limits). `None` if no duration up to 64x the lower
/// bound satisfies the limits (the caller then keeps its current, already
/// validated motion).
///
/// A reference already beyond a velocity or acceleration limit (impossible
/// after validation) is bounded by its own initial magnitude instead, since
/// a C2 stop cannot jump below it.
///
/// Search: `T >= max_j |v_j| / qdd_max_j` (velocity cannot fall faster), a
/// geometric scan in 5 % steps from there, then bisection between the last
/// infeasible and the first feasible duration. A feasible window narrower
/// than one 5 % step can be missed; a later one is then used.
pub fn plan_stop(from: &JointRef, limits: &Limits) -> Option<Quintic> {
    if !from.is_finite() {
        return None;
    }
    search_stop(from, limits, true).or_else(|| search_stop(from, limits, false))
}

/// The duration search of [`plan_stop`], with or without the no-reversal
/// constraint.
fn search_stop(from: &JointRef, limits: &Limits, no_reversal: bool) -> Option<Quintic> {
    let acc_bound: [f64; JOINTS] =
        std::array::from_fn(|j| limits.qdd_max_rad_s2[j].max(from.qdd[j].abs()));
    let t_lb = (0..JOINTS)
        .map(|j| from.qd[j].abs() / acc_bound[j])
        .fold(MIN_STOP_S, f64::max);
    let mut infeasible_below = None;
    let mut t = t_lb;
    while t <= SEARCH_SPAN * t_lb {
        if let Some(seg) = stop_if_feasible(from, limits, t, no_reversal) {
            let Some(mut lo) = infeasible_below else {
                return Some(seg);
            };
            let (mut hi, mut best) = (t, seg);
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                match stop_if_feasible(from, limits, mid, no_reversal) {
                    Some(s) => (hi, best) = (mid, s),
                    None => lo = mid,
                }
            }
            return Some(best);
        }
        infeasible_below = Some(t);
        t *= SEARCH_RATIO;
    }
    None
}

/// The stop of duration `t_s` if it satisfies every constraint of
/// [`plan_stop`].
fn stop_if_feasible(
    from: &JointRef,
    limits: &Limits,
    t_s: f64,
    no_reversal: bool,
) -> Option<Quintic> {
    for j in 0..JOINTS {
        let (v, a) = (from.qd[j], from.qdd[j]);
        // No reversal: v(s) / (1 - s)^2 is linear in s, from v to 3v + aT.
        if no_reversal && v * (3.0 * v + a * t_s) < 0.0 {
            return None;
        }
    }
    let q_stop: [f64; JOINTS] =
        std::array::from_fn(|j| stop_position(from.q[j], from.qd[j], from.qdd[j], t_s));
    let seg = Quintic::new(from, &q_stop, &[0.0; JOINTS], t_s)?;
    let ext = seg.extrema();
    for j in 0..JOINTS {
        let acc = limits.qdd_max_rad_s2[j].max(from.qdd[j].abs());
        let vel = limits.qd_max_rad_s[j].max(from.qd[j].abs());
        let lo = limits.q_min_rad[j].min(from.q[j]);
        let hi = limits.q_max_rad[j].max(from.q[j]);
        // Nothing here needs forgiving, and a search allowed a slack would
        // spend all of it: positions are strict, and velocity and
        // acceleration get only a few ulps (their bound may be the start
        // value itself, which `v T / T` reproduces only to rounding).
        if ext.qdd_abs_max_rad_s2[j] > acc * ULPS
            || ext.qd_abs_max_rad_s[j] > vel * ULPS
            || ext.q_min_rad[j] < lo
            || ext.q_max_rad[j] > hi
        {
            return None;
        }
    }
    Some(seg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits::crs_a465(1.0, 10.0)
    }

    #[test]
    fn coasting_stop_is_the_analytic_quartic() {
        let lim = limits();
        let mut from = JointRef::at_rest([0.1, 1.5, -1.0, 0.0, 0.2, -0.3]);
        from.qd = [1.2, -0.4, 0.0, 2.5, 0.1, -3.0];
        let t = coast_stop_duration_s(&from.qd, &lim);
        assert!((t - 1.5 * 3.0 / 10.0).abs() < 1e-15);
        let seg = plan_stop(&from, &lim).expect("feasible");
        // The search finds the analytic minimum (to rounding).
        assert!(
            (seg.duration_s() - t).abs() < 1e-9 * t,
            "{}",
            seg.duration_s()
        );
        let ext = seg.extrema();
        let end = seg.end();
        for j in 0..JOINTS {
            assert!(ext.qdd_abs_max_rad_s2[j] <= 10.0 * (1.0 + 1e-12));
            assert!(ext.qd_abs_max_rad_s[j] <= from.qd[j].abs() + 1e-12);
            let d = from.qd[j] * seg.duration_s() / 2.0;
            assert!((end.q[j] - from.q[j] - d).abs() < 1e-12);
        }
        // Jerk-optimal free end: c5 = 0 makes the stop a quartic, so the
        // third derivative of position is linear: check via samples.
        let jerk = |t: f64| {
            let h = 1e-4;
            (seg.sample(t + h).qdd[5] - seg.sample(t - h).qdd[5]) / (2.0 * h)
        };
        let tt = seg.duration_s();
        let (j1, j2, j3) = (jerk(0.25 * tt), jerk(0.5 * tt), jerk(0.75 * tt));
        assert!((j1 + j3 - 2.0 * j2).abs() < 1e-6 * j1.abs().max(1.0));
    }

    #[test]
    fn general_stop_respects_every_limit() {
        let lim = limits();
        // Mid-segment states: accelerating, decelerating, velocity zero.
        let q = [0.0, 1.5, -1.5, 0.0, 0.0, 0.0];
        // The last case has no common non-reversing stop: q2 (0.5 rad/s,
        // -9 rad/s^2) must stop within 3 v / |a| = 0.167 s, q6 (2.9 rad/s)
        // needs about 0.21 s at 20 rad/s^2.
        let cases = [
            ([1.0; JOINTS], [8.0; JOINTS], true),
            ([1.0; JOINTS], [-6.0; JOINTS], true),
            ([0.0; JOINTS], [5.0; JOINTS], true),
            (
                [-2.0, 0.5, 1.0, -1.0, 0.0, 2.9],
                [3.0, -9.0, 0.0, 4.0, 1.0, -2.0],
                false,
            ),
        ];
        for (qd, qdd, monotone) in cases {
            let from = JointRef { q, qd, qdd };
            let seg = plan_stop(&from, &lim).unwrap_or_else(|| panic!("infeasible {from:?}"));
            let (ext, end) = (seg.extrema(), seg.end());
            for j in 0..JOINTS {
                assert!(ext.qdd_abs_max_rad_s2[j] <= 10.0 + 1e-9);
                assert!(ext.qd_abs_max_rad_s[j] <= lim.qd_max_rad_s[j] + 1e-9);
                assert_eq!((end.qd[j], end.qdd[j]), (0.0, 0.0));
            }
            assert_eq!(search_stop(&from, &lim, true).is_some(), monotone);
            // Never reverses when it can: velocity keeps its initial sign.
            for i in (0..=1000).filter(|_| monotone) {
                let r = seg.sample(seg.duration_s() * f64::from(i) / 1000.0);
                for j in 0..JOINTS {
                    let s = if from.qd[j] != 0.0 {
                        from.qd[j]
                    } else {
                        from.qdd[j]
                    };
                    assert!(r.qd[j] * s >= -1e-12, "joint {j} reverses: {}", r.qd[j]);
                }
            }
            // Shortest: a slightly shorter stop breaks a limit.
            let shorter = seg.duration_s() * (1.0 - 1e-6);
            assert!(
                seg.duration_s() <= MIN_STOP_S * (1.0 + 1e-12)
                    || stop_if_feasible(&from, &lim, shorter, monotone).is_none()
            );
        }
    }

    #[test]
    fn stop_near_a_limit_is_refused_when_it_cannot_stay_inside() {
        let lim = limits();
        let mut from = JointRef::at_rest([2.98, 1.0, -1.0, 0.0, 0.0, 0.0]);
        from.qd[0] = 3.0; // 0.675 rad needed, 0.0045 rad left
        assert!(plan_stop(&from, &lim).is_none());
        let d = coast_brake_delay_s(
            &from.q,
            &from.qd,
            coast_stop_duration_s(&from.qd, &lim),
            &lim,
        )
        .expect("moving");
        assert_eq!(d.joint, 0);
        assert!(d.delay_s < 0.0);
    }

    #[test]
    fn brake_delay_lands_the_stop_on_the_margin() {
        let lim = limits();
        let (q, mut qd) = ([0.0; JOINTS], [0.0; JOINTS]);
        qd[1] = -0.5;
        let q = {
            let mut q = q;
            q[1] = 1.0;
            q
        };
        let t = coast_stop_duration_s(&qd, &lim);
        let d = coast_brake_delay_s(&q, &qd, t, &lim).expect("moving");
        let q_at_brake = q[1] + qd[1] * d.delay_s;
        let stop = stop_position(q_at_brake, qd[1], 0.0, t);
        assert!((stop - (lim.q_min_rad[1] + BRAKE_MARGIN_RAD)).abs() < 1e-12);
        assert_eq!(d.joint, 1);
    }
}

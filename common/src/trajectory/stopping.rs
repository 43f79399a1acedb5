//! Whether a state can still stop before the joint limits: the rule the joint
//! server enforces on every segment's end (a segment ending too fast toward a
//! limit is rejected as CANNOT_STOP) and that controllers apply before they
//! send, from this one place, with one margin.
//!
//! A coasting joint (acceleration 0) stops with the minimum-jerk quartic of
//! duration T = 1.5 |v| / qdd_max (the joint server's braking law), travelling
//! v T / 2; all joints share the slowest joint's T.

use crate::msg::JOINTS;

/// Distance a stop keeps from a joint limit, rad: absorbs the rounding of the
/// brake instant so a stop never lands past the limit. The braking bound of
/// joint j is [q_min + margin, q_max - margin].
pub const BRAKE_MARGIN_RAD: f64 = 1e-6;

/// Shortest stop duration, s: a stop from (almost) rest still takes a
/// sensible time rather than a degenerate `T -> 0`.
pub const MIN_STOP_S: f64 = 0.01;

/// End position of the minimum-jerk stop of duration `t_s` from (q, v, a).
pub fn stop_position(q_rad: f64, qd_rad_s: f64, qdd_rad_s2: f64, t_s: f64) -> f64 {
    q_rad + qd_rad_s * t_s / 2.0 + qdd_rad_s2 * t_s * t_s / 12.0
}

/// Shortest stop duration from a coasting state at `qd_rad_s`, s:
/// `max_j 1.5 |v_j| / qdd_max_j`, at least [`MIN_STOP_S`].
pub fn coast_stop_duration_s(qd_rad_s: &[f64; JOINTS], qdd_max_rad_s2: &[f64; JOINTS]) -> f64 {
    (0..JOINTS)
        .map(|j| 1.5 * qd_rad_s[j].abs() / qdd_max_rad_s2[j])
        .fold(MIN_STOP_S, f64::max)
}

/// When a coasting arm must start braking, for the joint that must brake
/// first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeDelay {
    /// Time from the coasting state until braking must start, s; negative
    /// if it is already too late.
    pub delay_s: f64,
    /// The joint that sets the delay.
    pub joint: usize,
    /// Where that joint would stop if it braked right now, rad.
    pub stop_rad: f64,
    /// The braking bound that joint's stop must respect (its limit in the
    /// direction of motion, less [`BRAKE_MARGIN_RAD`]), rad.
    pub bound_rad: f64,
}

/// The latest brake start for an arm coasting at `qd_rad_s` from `q_rad`,
/// braking with the coast stop of duration `stop_s`: a joint moving toward a
/// limit travels `v stop_s / 2` while braking, so it must start braking when
/// it is that far from its braking bound. `None` if no joint moves.
pub fn coast_brake_delay_s(
    q_rad: &[f64; JOINTS],
    qd_rad_s: &[f64; JOINTS],
    stop_s: f64,
    q_min_rad: &[f64; JOINTS],
    q_max_rad: &[f64; JOINTS],
) -> Option<BrakeDelay> {
    let mut first: Option<BrakeDelay> = None;
    for j in 0..JOINTS {
        let v = qd_rad_s[j];
        if v == 0.0 {
            continue;
        }
        let stop_rad = stop_position(q_rad[j], v, 0.0, stop_s);
        let bound_rad = if v > 0.0 {
            q_max_rad[j] - BRAKE_MARGIN_RAD
        } else {
            q_min_rad[j] + BRAKE_MARGIN_RAD
        };
        let delay_s = (bound_rad - stop_rad) / v;
        if first.is_none_or(|f| delay_s < f.delay_s) {
            first = Some(BrakeDelay {
                delay_s,
                joint: j,
                stop_rad,
                bound_rad,
            });
        }
    }
    first
}

/// The joint whose coast stop from the end state (q, qd, qdd = 0) of a
/// segment would pass its braking bound, if any: such a segment is rejected
/// by the joint server (CANNOT_STOP).
pub fn end_cannot_stop(
    q_rad: &[f64; JOINTS],
    qd_rad_s: &[f64; JOINTS],
    q_min_rad: &[f64; JOINTS],
    q_max_rad: &[f64; JOINTS],
    qdd_max_rad_s2: &[f64; JOINTS],
) -> Option<BrakeDelay> {
    let stop_s = coast_stop_duration_s(qd_rad_s, qdd_max_rad_s2);
    coast_brake_delay_s(q_rad, qd_rad_s, stop_s, q_min_rad, q_max_rad).filter(|d| d.delay_s < 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_coasting_at_its_bound_cannot_stop_and_one_short_of_it_can() {
        let q_min = [-1.8151; JOINTS];
        let q_max = [1.8151; JOINTS];
        let qdd = [1.0; JOINTS];
        let mut qd = [0.0; JOINTS];
        qd[4] = -0.1;
        // Stop: T = 0.15 s, travel v T / 2 = -0.0075 rad.
        let mut q = [0.0; JOINTS];
        q[4] = -1.8151 + 0.0075 + BRAKE_MARGIN_RAD + 1e-9;
        assert_eq!(end_cannot_stop(&q, &qd, &q_min, &q_max, &qdd), None);
        q[4] -= 2e-9;
        let d = end_cannot_stop(&q, &qd, &q_min, &q_max, &qdd).expect("too fast");
        assert_eq!(d.joint, 4);
        assert!((d.bound_rad - (-1.8151 + BRAKE_MARGIN_RAD)).abs() < 1e-15);
        assert!(d.stop_rad < d.bound_rad);
    }
}

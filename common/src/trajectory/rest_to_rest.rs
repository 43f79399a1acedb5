//! Rest-to-rest segments along a straight joint line: how a planned path
//! (thesis 5.5, linear joint interpolation between certified waypoints) is
//! executed by the joint server. A quintic with zero velocity and
//! acceleration at both ends is q0 + (q1 - q0) s(t) with one scalar s for
//! every joint, so the reference never leaves the segment the planner
//! certified, whatever its timing.

use super::JointRef;
use super::command::{CommandLimits, SegmentCommand, fits};
use crate::msg::JOINTS;

/// Peak |ds/dt| T of the minimum-jerk profile s = 10 u^3 - 15 u^4 + 6 u^5.
const PEAK_VELOCITY_FACTOR: f64 = 1.875;
/// Peak |d2s/dt2| T^2 of the same profile (10 / sqrt 3).
const PEAK_ACCELERATION_FACTOR: f64 = 5.773_502_691_896_258;
/// Lengthenings of the duration tried (1 % each) when rounding leaves the
/// first duration a hair over a limit.
const LENGTHENINGS: usize = 8;

/// The shortest rest-to-rest segment from `from_rad` to `to_rad` within the
/// usable shares of the velocity and acceleration limits, and no shorter than
/// `min_duration_s`. `None` for non-finite input, an end outside the joint
/// limits, or a non-positive `min_duration_s`.
pub fn rest_to_rest_command(
    from_rad: &[f64; JOINTS],
    to_rad: &[f64; JOINTS],
    min_duration_s: f64,
    limits: &CommandLimits,
) -> Option<SegmentCommand> {
    let finite = from_rad.iter().chain(to_rad).all(|q| q.is_finite());
    if !finite || min_duration_s.is_nan() || min_duration_s <= 0.0 {
        return None;
    }
    let inside = |q: &[f64; JOINTS]| {
        (0..JOINTS).all(|j| limits.q_min_rad[j] <= q[j] && q[j] <= limits.q_max_rad[j])
    };
    if !inside(from_rad) || !inside(to_rad) {
        return None;
    }
    let mut t = (0..JOINTS)
        .map(|j| {
            let dq = (to_rad[j] - from_rad[j]).abs();
            let v = limits.velocity_share * limits.qd_max_rad_s[j];
            let a = limits.accel_share * limits.qdd_max_rad_s2[j];
            (PEAK_VELOCITY_FACTOR * dq / v).max((PEAK_ACCELERATION_FACTOR * dq / a).sqrt())
        })
        .fold(min_duration_s, f64::max);
    let start = JointRef::at_rest(*from_rad);
    let rest = [0.0; JOINTS];
    for _ in 0..LENGTHENINGS {
        if fits(&start, to_rad, &rest, t, limits) {
            return Some(SegmentCommand {
                q_target_rad: *to_rad,
                qd_target_rad_s: rest,
                duration_s: t,
                change_scale: 1.0,
                fits: true,
            });
        }
        t *= 1.01;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{Quintic, VELOCITY_HEADROOM};

    fn limits() -> CommandLimits {
        CommandLimits {
            q_min_rad: [-3.0; JOINTS],
            q_max_rad: [3.0; JOINTS],
            qd_max_rad_s: [0.157, 0.157, 0.157, 0.15, 0.151, 0.15],
            qdd_max_rad_s2: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
            velocity_share: VELOCITY_HEADROOM,
            accel_share: VELOCITY_HEADROOM,
        }
    }

    #[test]
    fn a_long_move_is_velocity_bound_and_stays_on_the_line() {
        let from = [0.1, -0.2, 0.3, 0.0, 1.0, -1.0];
        let to = [1.1, -0.7, 0.3, 0.4, 0.2, -1.1];
        let l = limits();
        let c = rest_to_rest_command(&from, &to, 0.01, &l).expect("segment");
        // Joint 0 moves 1 rad at 0.95 x 0.157 rad/s: T = 1.875 / 0.149.
        assert!((c.duration_s - 1.875 / (0.95 * 0.157)).abs() < 0.02 * c.duration_s);
        let q = Quintic::between(
            &JointRef::at_rest(from),
            &JointRef::at_rest(to),
            c.duration_s,
        )
        .expect("quintic");
        let e = q.extrema();
        for j in 0..JOINTS {
            assert!(
                e.qd_abs_max_rad_s[j] <= 0.95 * l.qd_max_rad_s[j] + 1e-12,
                "joint {j}"
            );
            assert!(e.qdd_abs_max_rad_s2[j] <= 0.95 * l.qdd_max_rad_s2[j] + 1e-12);
        }
        // Every sample lies on the straight joint segment, at one common s.
        for k in 0..=200 {
            let r = q.sample(c.duration_s * k as f64 / 200.0);
            let s = (r.q[0] - from[0]) / (to[0] - from[0]);
            for j in 0..JOINTS {
                let on_line = from[j] + s * (to[j] - from[j]);
                assert!((r.q[j] - on_line).abs() < 1e-12, "sample {k} joint {j}");
            }
        }
    }

    #[test]
    fn a_short_move_is_acceleration_bound_and_respects_the_minimum() {
        let from = [0.0; JOINTS];
        let mut to = from;
        to[3] = 1e-3;
        let c = rest_to_rest_command(&from, &to, 0.01, &limits()).expect("segment");
        let t_acc = (PEAK_ACCELERATION_FACTOR * 1e-3 / (0.95 * 8.0)).sqrt();
        let t_vel = PEAK_VELOCITY_FACTOR * 1e-3 / (0.95 * 0.15);
        // At the limit to rounding: at most a few 1 % lengthenings over it.
        let least = t_acc.max(t_vel);
        assert!(
            least <= c.duration_s && c.duration_s <= 1.05 * least,
            "{} s for {least} s",
            c.duration_s
        );
        let still = rest_to_rest_command(&from, &from, 0.25, &limits()).expect("no move");
        assert_eq!(still.duration_s, 0.25);
        assert_eq!(still.q_target_rad, from);
    }

    #[test]
    fn bad_input_is_refused() {
        let l = limits();
        let mut nan = [0.0; JOINTS];
        nan[2] = f64::NAN;
        assert!(rest_to_rest_command(&nan, &[0.0; JOINTS], 0.1, &l).is_none());
        assert!(rest_to_rest_command(&[0.0; JOINTS], &[3.5; JOINTS], 0.1, &l).is_none());
        assert!(rest_to_rest_command(&[0.0; JOINTS], &[0.1; JOINTS], 0.0, &l).is_none());
    }
}

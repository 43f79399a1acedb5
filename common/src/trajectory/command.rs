//! Turning a controller's planned joint velocity into a joint-server
//! segment that the server accepts: the quintic from the CURRENT reference
//! state must stay inside the velocity, acceleration and position limits over
//! its whole duration (the server checks exactly that, docs/DESIGN.md §7 (joint server)).
//!
//! Commanding (q(1|k), qdot(1|k)) directly fails that check: from rest, arriving
//! at q0 + v T with velocity v needs a velocity peak above v. A segment whose
//! displacement is the mean of the start and end velocities times T,
//! q_T = q0 + T (v0 + v1) / 2 + a0 T^2 / 12, blends v0 into v1 without
//! overshoot instead (the minimum-jerk velocity transition).

use super::{JointRef, Quintic};
use crate::config::RobotConfig;
use crate::msg::JOINTS;

/// Default share of the velocity and acceleration limits a command may use:
/// headroom for the QP solver's feasibility tolerance (about 1e-6
/// relative), for the reference moving on between a controller's reading
/// and the command's arrival, and for the drives, whose MEASURED velocity
/// overshoots the reference by a few percent in transients (3.4 % seen on
/// the simulated conrod run).
pub const VELOCITY_HEADROOM: f64 = 0.95;

/// Halvings of the velocity change (or doublings of a stop's duration)
/// tried to fit a segment into the limits.
const SHAPING_TRIES: usize = 12;

/// Limits a command must respect, and the share of them it may use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    pub q_min_rad: [f64; JOINTS],
    pub q_max_rad: [f64; JOINTS],
    pub qd_max_rad_s: [f64; JOINTS],
    pub qdd_max_rad_s2: [f64; JOINTS],
    /// Share of `qd_max_rad_s` usable, in (0, 1].
    pub velocity_share: f64,
    /// Share of `qdd_max_rad_s2` usable, in (0, 1].
    pub accel_share: f64,
}

impl CommandLimits {
    /// The scenario robot's limits in force (velocity scale applied) with the
    /// default [`VELOCITY_HEADROOM`].
    pub fn of_robot(robot: &RobotConfig) -> Self {
        CommandLimits {
            q_min_rad: robot.q_min_rad,
            q_max_rad: robot.q_max_rad,
            qd_max_rad_s: robot.scaled_qd_max_rad_s(),
            qdd_max_rad_s2: robot.qdd_max_rad_s2,
            velocity_share: VELOCITY_HEADROOM,
            accel_share: VELOCITY_HEADROOM,
        }
    }
}

/// A segment for the joint server.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentCommand {
    pub q_target_rad: [f64; JOINTS],
    pub qd_target_rad_s: [f64; JOINTS],
    /// Segment duration, s (a stop may need longer than asked).
    pub duration_s: f64,
    /// Share of the planned velocity change from the reference's velocity
    /// kept (1 = as planned, 0 = a stop).
    pub change_scale: f64,
    /// The segment's quintic fits the limits (false only when not even the
    /// longest stop tried does).
    pub fits: bool,
}

/// The blend's end point: q + T (qd + v1) / 2 + qdd T^2 / 12.
pub fn blend_target_rad(current: &JointRef, v1: &[f64; JOINTS], duration_s: f64) -> [f64; JOINTS] {
    let t = duration_s;
    core::array::from_fn(|j| {
        current.q[j] + t * (current.qd[j] + v1[j]) / 2.0 + current.qdd[j] * t * t / 12.0
    })
}

/// The segment from `current` that reaches velocity `v_planned` after
/// `duration_s` within the limits. The planned velocity is first scaled
/// uniformly into the usable velocity limits (direction kept); if the blend
/// still exceeds a velocity, acceleration or joint limit, the change from the
/// reference's velocity is halved until it fits (a convex combination, so it
/// stays inside the velocity limits), and failing that the arm is stopped
/// ([`stop_command`]). `None` only for non-finite input or a non-positive
/// duration.
pub fn velocity_command(
    current: &JointRef,
    v_planned_rad_s: &[f64; JOINTS],
    duration_s: f64,
    limits: &CommandLimits,
) -> Option<SegmentCommand> {
    if duration_s.is_nan() || duration_s <= 0.0 || !current.is_finite() {
        return None;
    }
    if !v_planned_rad_s.iter().all(|v| v.is_finite()) {
        return None;
    }
    let over = (0..JOINTS)
        .map(|j| v_planned_rad_s[j].abs() / (limits.velocity_share * limits.qd_max_rad_s[j]))
        .fold(1.0_f64, f64::max);
    let v_des: [f64; JOINTS] = core::array::from_fn(|j| v_planned_rad_s[j] / over);
    let mut scale = 1.0;
    for _ in 0..SHAPING_TRIES {
        let v1: [f64; JOINTS] =
            core::array::from_fn(|j| current.qd[j] + scale * (v_des[j] - current.qd[j]));
        let q1 = blend_target_rad(current, &v1, duration_s);
        if fits(current, &q1, &v1, duration_s, limits) {
            return Some(SegmentCommand {
                q_target_rad: q1,
                qd_target_rad_s: v1,
                duration_s,
                change_scale: scale,
                fits: true,
            });
        }
        scale *= 0.5;
    }
    stop_command(current, duration_s, limits)
}

/// A stop from `current`: at rest after at least `duration_s`, lengthened
/// (from the time the usable acceleration needs, then doubling) until the
/// quintic fits the limits. At rest this is "stay where you are".
pub fn stop_command(
    current: &JointRef,
    duration_s: f64,
    limits: &CommandLimits,
) -> Option<SegmentCommand> {
    if duration_s.is_nan() || duration_s <= 0.0 || !current.is_finite() {
        return None;
    }
    // The blend's peak acceleration is 1.5 |dv| / T from zero acceleration.
    let mut t = (0..JOINTS)
        .map(|j| 1.5 * current.qd[j].abs() / (limits.accel_share * limits.qdd_max_rad_s2[j]))
        .filter(|t| t.is_finite())
        .fold(duration_s, f64::max);
    let rest = [0.0; JOINTS];
    let first_t = t;
    for _ in 0..SHAPING_TRIES {
        let q1 = blend_target_rad(current, &rest, t);
        if fits(current, &q1, &rest, t, limits) {
            return Some(stop_at(q1, t, true));
        }
        t *= 2.0;
    }
    // Nothing fits (e.g. a joint limit too close): the gentlest stop anyway;
    // the joint server rejects it if it must and brakes on its own.
    Some(stop_at(
        blend_target_rad(current, &rest, first_t),
        first_t,
        false,
    ))
}

fn stop_at(q_target_rad: [f64; JOINTS], duration_s: f64, fits: bool) -> SegmentCommand {
    SegmentCommand {
        q_target_rad,
        qd_target_rad_s: [0.0; JOINTS],
        duration_s,
        change_scale: 0.0,
        fits,
    }
}

/// The joint server's own check (docs/DESIGN.md §7 (joint server)) with the usable shares.
pub(super) fn fits(
    current: &JointRef,
    q1: &[f64; JOINTS],
    v1: &[f64; JOINTS],
    duration_s: f64,
    l: &CommandLimits,
) -> bool {
    let Some(segment) = Quintic::new(current, q1, v1, duration_s) else {
        return false;
    };
    // The server also rejects a segment whose end cannot stop before the
    // limits (same rule, same margin: `stopping`).
    if super::stopping::end_cannot_stop(q1, v1, &l.q_min_rad, &l.q_max_rad, &l.qdd_max_rad_s2)
        .is_some()
    {
        return false;
    }
    let e = segment.extrema();
    // A reference already beyond the usable share (but inside the hard
    // limit) may stay where it is, never go further.
    let usable = |share: f64, limit: f64, now: f64| (share * limit).max(now.abs().min(limit));
    (0..JOINTS).all(|j| {
        e.q_min_rad[j] >= l.q_min_rad[j]
            && e.q_max_rad[j] <= l.q_max_rad[j]
            && e.qd_abs_max_rad_s[j] <= usable(l.velocity_share, l.qd_max_rad_s[j], current.qd[j])
            && e.qdd_abs_max_rad_s2[j] <= usable(l.accel_share, l.qdd_max_rad_s2[j], current.qdd[j])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> CommandLimits {
        CommandLimits {
            q_min_rad: [-3.0; JOINTS],
            q_max_rad: [3.0; JOINTS],
            qd_max_rad_s: [0.157; JOINTS],
            qdd_max_rad_s2: [5.0; JOINTS],
            velocity_share: VELOCITY_HEADROOM,
            accel_share: VELOCITY_HEADROOM,
        }
    }

    fn peak(current: &JointRef, c: &SegmentCommand, t: f64) -> super::super::Extrema {
        Quintic::new(current, &c.q_target_rad, &c.qd_target_rad_s, t)
            .expect("segment")
            .extrema()
    }

    #[test]
    fn from_rest_to_the_velocity_limit_the_segment_never_overshoots() {
        let current = JointRef::at_rest([0.1; JOINTS]);
        let v = [0.157, -0.157, 0.05, 0.0, 0.1, -0.157];
        let c = velocity_command(&current, &v, 0.1, &limits()).expect("command");
        let e = peak(&current, &c, 0.1);
        for j in 0..JOINTS {
            assert!(
                e.qd_abs_max_rad_s[j] <= VELOCITY_HEADROOM * 0.157 + 1e-12,
                "joint {j}"
            );
            assert!(c.qd_target_rad_s[j].abs() <= VELOCITY_HEADROOM * 0.157 + 1e-12);
        }
        // Uniform scaling keeps the direction.
        assert!((c.qd_target_rad_s[2] / c.qd_target_rad_s[0] - 0.05 / 0.157).abs() < 1e-12);
        assert_eq!(c.change_scale, 1.0);
    }

    #[test]
    fn a_reversal_beyond_the_acceleration_limit_is_scaled_down() {
        let current = JointRef {
            q: [0.0; JOINTS],
            qd: [0.15; JOINTS],
            qdd: [0.0; JOINTS],
        };
        let mut tight = limits();
        // A stop from 0.15 rad/s in 0.1 s needs 2.25 rad/s^2; a reversal more.
        tight.qdd_max_rad_s2 = [2.5; JOINTS];
        let c = velocity_command(&current, &[-0.15; JOINTS], 0.1, &tight).expect("command");
        let e = peak(&current, &c, 0.1);
        let limit = VELOCITY_HEADROOM * 2.5 + 1e-12;
        assert!(e.qdd_abs_max_rad_s2.iter().all(|a| *a <= limit), "{e:?}");
        // The reversal is cut short: half the change, from 0.15 to about 0 rad/s.
        assert_eq!(c.change_scale, 0.5);
        assert!(c.qd_target_rad_s.iter().all(|v| v.abs() < 0.01), "{c:?}");
        let gentle = velocity_command(&current, &[0.1; JOINTS], 0.1, &tight).expect("command");
        assert_eq!(gentle.change_scale, 1.0, "a gentle change is kept");
    }

    #[test]
    fn near_a_joint_limit_it_stops_instead_of_crossing() {
        let current = JointRef {
            q: [2.999; JOINTS],
            qd: [0.0; JOINTS],
            qdd: [0.0; JOINTS],
        };
        let c = velocity_command(&current, &[0.157; JOINTS], 0.1, &limits()).expect("command");
        let e = peak(&current, &c, c.duration_s);
        assert!(e.q_max_rad.iter().all(|q| *q <= 3.0), "{e:?}");
        assert!(velocity_command(&current, &[f64::NAN; JOINTS], 0.1, &limits()).is_none());
        assert!(velocity_command(&current, &[0.0; JOINTS], 0.0, &limits()).is_none());
    }
}

#[cfg(test)]
mod stop_tests {
    use super::*;

    #[test]
    fn a_fast_stop_takes_longer_than_asked_to_respect_the_acceleration_limit() {
        let limits = CommandLimits {
            q_min_rad: [-3.0; JOINTS],
            q_max_rad: [3.0; JOINTS],
            qd_max_rad_s: [1.0; JOINTS],
            qdd_max_rad_s2: [1.0; JOINTS],
            velocity_share: 1.0,
            accel_share: 1.0,
        };
        let moving = JointRef {
            q: [0.0; JOINTS],
            qd: [0.8; JOINTS],
            qdd: [0.0; JOINTS],
        };
        let c = stop_command(&moving, 0.1, &limits).expect("stop");
        assert!(c.fits && c.duration_s >= 1.2 - 1e-12, "{c:?}");
        let e = Quintic::new(&moving, &c.q_target_rad, &c.qd_target_rad_s, c.duration_s)
            .expect("segment")
            .extrema();
        assert!(
            e.qdd_abs_max_rad_s2.iter().all(|a| *a <= 1.0 + 1e-12),
            "{e:?}"
        );
        let at_rest = JointRef::at_rest([0.5; JOINTS]);
        let c = stop_command(&at_rest, 0.1, &limits).expect("stop");
        assert_eq!((c.q_target_rad, c.duration_s), ([0.5; JOINTS], 0.1));
    }

    /// The pure-mode rejection of issue 10: q5 driven toward its lower limit
    /// must never end a segment the server would refuse as CANNOT_STOP.
    #[test]
    fn segments_toward_a_limit_always_leave_room_to_brake_by_the_servers_rule() {
        let l = CommandLimits {
            q_min_rad: [-1.8151; JOINTS],
            q_max_rad: [1.8151; JOINTS],
            qd_max_rad_s: [0.157; JOINTS],
            qdd_max_rad_s2: [0.3; JOINTS],
            velocity_share: VELOCITY_HEADROOM,
            accel_share: VELOCITY_HEADROOM,
        };
        for i in 0..400 {
            let gap = 1e-7 * 1.05_f64.powi(i);
            let current = JointRef {
                q: [-1.8151 + gap; JOINTS],
                qd: [-0.02; JOINTS],
                qdd: [0.0; JOINTS],
            };
            let Some(c) = velocity_command(&current, &[-0.157; JOINTS], 0.1, &l) else {
                continue;
            };
            if !c.fits {
                continue;
            }
            let refused = super::super::stopping::end_cannot_stop(
                &c.q_target_rad,
                &c.qd_target_rad_s,
                &l.q_min_rad,
                &l.q_max_rad,
                &l.qdd_max_rad_s2,
            );
            assert_eq!(refused, None, "gap {gap}: {c:?}");
        }
    }
}

//! Turning a controller's planned joint velocity into a joint-server
//! segment that the server accepts: the quintic from the CURRENT reference
//! state must stay inside the velocity, acceleration and position limits over
//! its whole duration (the server checks exactly that, DESIGN §9).
//!
//! Commanding (q(1|k), qdot(1|k)) directly fails that check: from rest, arriving
//! at q0 + v T with velocity v needs a velocity peak above v. A segment whose
//! displacement is the mean of the start and end velocities times T,
//! q_T = q0 + T (v0 + v1) / 2 + a0 T^2 / 12, blends v0 into v1 without
//! overshoot instead (the minimum-jerk velocity transition).

use super::{JointRef, Quintic};
use crate::msg::JOINTS;

/// Largest share of a velocity or acceleration limit a command may use:
/// headroom for the QP solver's feasibility tolerance (about 1e-6 relative)
/// and for the drives, whose MEASURED velocity overshoots the reference by a
/// few percent in transients (3.4 % seen on the simulated conrod run).
pub const VELOCITY_HEADROOM: f64 = 0.95;

/// Limits a command must respect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    pub q_min_rad: [f64; JOINTS],
    pub q_max_rad: [f64; JOINTS],
    pub qd_max_rad_s: [f64; JOINTS],
    pub qdd_max_rad_s2: [f64; JOINTS],
}

/// A segment for the joint server: target position and velocity at the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityCommand {
    pub q_target_rad: [f64; JOINTS],
    pub qd_target_rad_s: [f64; JOINTS],
    /// Share of the planned velocity kept (1 = as planned, 0 = stop).
    pub scale: f64,
}

/// The segment from `current` that reaches velocity `v_planned` after
/// `duration_s` without overshooting any limit, scaling the planned velocity
/// down uniformly (by 20 % per try, 20 tries, then a stop) if the blend would
/// exceed a velocity, acceleration or joint limit. `None` only for
/// non-finite input or a non-positive duration.
pub fn velocity_command(
    current: &JointRef,
    v_planned_rad_s: &[f64; JOINTS],
    duration_s: f64,
    limits: &CommandLimits,
) -> Option<VelocityCommand> {
    if duration_s.is_nan()
        || duration_s <= 0.0
        || !current.is_finite()
        || !v_planned_rad_s.iter().all(|v| v.is_finite())
    {
        return None;
    }
    let headroom = (0..JOINTS)
        .map(|j| v_planned_rad_s[j].abs() / (VELOCITY_HEADROOM * limits.qd_max_rad_s[j]))
        .fold(1.0_f64, f64::max);
    let mut scale = 1.0 / headroom;
    for _ in 0..20 {
        let v1: [f64; JOINTS] = core::array::from_fn(|j| scale * v_planned_rad_s[j]);
        let t = duration_s;
        let q1: [f64; JOINTS] = core::array::from_fn(|j| {
            current.q[j] + t * (current.qd[j] + v1[j]) / 2.0 + current.qdd[j] * t * t / 12.0
        });
        if within_limits(current, &q1, &v1, t, limits) {
            return Some(VelocityCommand {
                q_target_rad: q1,
                qd_target_rad_s: v1,
                scale,
            });
        }
        scale *= 0.8;
    }
    // A stop from the current state: never faster than now.
    Some(VelocityCommand {
        q_target_rad: current.stopping_point_rad(duration_s),
        qd_target_rad_s: [0.0; JOINTS],
        scale: 0.0,
    })
}

fn within_limits(
    current: &JointRef,
    q1: &[f64; JOINTS],
    v1: &[f64; JOINTS],
    duration_s: f64,
    l: &CommandLimits,
) -> bool {
    let Some(segment) = Quintic::new(current, q1, v1, duration_s) else {
        return false;
    };
    let e = segment.extrema();
    (0..JOINTS).all(|j| {
        e.q_min_rad[j] >= l.q_min_rad[j]
            && e.q_max_rad[j] <= l.q_max_rad[j]
            && e.qd_abs_max_rad_s[j] <= VELOCITY_HEADROOM * l.qd_max_rad_s[j]
            && e.qdd_abs_max_rad_s2[j] <= VELOCITY_HEADROOM * l.qdd_max_rad_s2[j]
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
        }
    }

    fn peak(current: &JointRef, c: &VelocityCommand, t: f64) -> super::super::Extrema {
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
        assert!(c.scale > 0.9, "scale {}", c.scale);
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
        assert!(c.scale < 0.2, "the reversal is cut short: {}", c.scale);
        let gentle = velocity_command(&current, &[0.1; JOINTS], 0.1, &tight).expect("command");
        assert!(
            gentle.scale > 0.99,
            "a gentle change is kept: {}",
            gentle.scale
        );
    }

    #[test]
    fn near_a_joint_limit_it_stops_instead_of_crossing() {
        let current = JointRef {
            q: [2.999; JOINTS],
            qd: [0.0; JOINTS],
            qdd: [0.0; JOINTS],
        };
        let c = velocity_command(&current, &[0.157; JOINTS], 0.1, &limits()).expect("command");
        let e = peak(&current, &c, 0.1);
        assert!(e.q_max_rad.iter().all(|q| *q <= 3.0), "{e:?}");
        assert!(velocity_command(&current, &[f64::NAN; JOINTS], 0.1, &limits()).is_none());
        assert!(velocity_command(&current, &[0.0; JOINTS], 0.0, &limits()).is_none());
    }
}

//! The object's motion as the observer estimates it (thesis 4.3, eqs.
//! 4.25, 4.34): the object-frame ORIGIN moves at a constant velocity v_o and
//! the object turns at a constant angular velocity w_o, both in the base
//! frame (services/observer/src/motion.rs). The exact motion is then
//!   b p_o(t) = b p_o + v_o t,   bRo(t) = exp([w_o]x t) bRo,
//! which the MPC's prediction over its horizon and the vision-loss coast
//! use, holding the estimated twist constant.

use common::msg::PoseEstimate;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// A non-zero object twist in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectTwist {
    /// Velocity of the object-frame origin, base frame, m/s.
    pub v_m_s: Vector3<f64>,
    /// Angular velocity, base frame, rad/s.
    pub w_rad_s: Vector3<f64>,
}

impl ObjectTwist {
    /// From `PoseEstimate::object_twist_base` (v m/s, omega rad/s). `None`
    /// for a still object (all zero: the prediction stays exactly the static
    /// one) and for a non-finite twist (nothing to extrapolate with).
    pub fn from_base(twist: &[f64; 6]) -> Option<Self> {
        if !twist.iter().all(|v| v.is_finite()) || twist.iter().all(|v| *v == 0.0) {
            return None;
        }
        Some(ObjectTwist {
            v_m_s: Vector3::new(twist[0], twist[1], twist[2]),
            w_rad_s: Vector3::new(twist[3], twist[4], twist[5]),
        })
    }

    /// bTo after `t_s` seconds of this motion from `b_t_o` (negative `t_s`
    /// goes back).
    pub fn advance(&self, b_t_o: &Isometry3<f64>, t_s: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(b_t_o.translation.vector + self.v_m_s * t_s),
            UnitQuaternion::from_scaled_axis(self.w_rad_s * t_s) * b_t_o.rotation,
        )
    }
}

/// The object pose bTo at a known time with the twist it moves at: what a
/// valid `vision/pose` says, extrapolated to other times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectEstimate {
    pub b_t_o: Isometry3<f64>,
    /// `None`: a still object.
    pub twist: Option<ObjectTwist>,
    /// When `b_t_o` held (the exposure of the features it came from), ns.
    pub at_ns: u64,
}

impl ObjectEstimate {
    /// From a valid estimate with a finite pose; its time is the exposure
    /// (`origin_ns`), or the send time if it carries none.
    pub fn from_msg(p: &PoseEstimate) -> Option<Self> {
        let finite = p
            .b_t_o
            .xyz_m
            .iter()
            .chain(&p.b_t_o.zyx_rad)
            .all(|v| v.is_finite());
        if p.valid == 0 || !finite {
            return None;
        }
        let at_ns = match p.header.origin_ns {
            0 => p.header.stamp_ns,
            t => t,
        };
        Some(ObjectEstimate {
            b_t_o: p.b_t_o.to_isometry(),
            twist: ObjectTwist::from_base(&p.object_twist_base),
            at_ns,
        })
    }

    /// This estimate, but still (its pose as it was) once it is older than
    /// `max_age_s` at `now_ns`: an observer that stopped reporting gives no
    /// ground for extrapolating its last twist without bound.
    pub fn still_if_older(self, now_ns: u64, max_age_s: f64) -> Self {
        if signed_s(now_ns, self.at_ns) > max_age_s {
            ObjectEstimate {
                twist: None,
                ..self
            }
        } else {
            self
        }
    }

    /// bTo at `now_ns` (the pose itself for a still object).
    pub fn at(&self, now_ns: u64) -> Isometry3<f64> {
        match &self.twist {
            None => self.b_t_o,
            Some(t) => t.advance(&self.b_t_o, signed_s(now_ns, self.at_ns)),
        }
    }
}

/// `a_ns - b_ns` in seconds, either sign.
fn signed_s(a_ns: u64, b_ns: u64) -> f64 {
    if a_ns >= b_ns {
        (a_ns - b_ns) as f64 * 1e-9
    } else {
        -((b_ns - a_ns) as f64 * 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::geometry::{rotation_from_zyx, theta_r_from_rotation};

    /// Euler-integrates d p/dt = v, dR/dt = [w]x R in tiny steps: the
    /// observer's continuous model, against the closed form.
    #[test]
    fn advance_integrates_the_observer_motion_model() {
        let twist = ObjectTwist::from_base(&[0.02, -0.01, 0.03, 0.2, -0.4, 0.3]).expect("moving");
        let start = Isometry3::from_parts(
            Translation3::new(-0.28, 0.51, 0.14),
            rotation_from_zyx([2.5, -0.3, 0.9]),
        );
        let (t_end, steps) = (0.8, 80_000);
        let h = t_end / f64::from(steps);
        let mut p = start.translation.vector;
        let mut r = start.rotation;
        for _ in 0..steps {
            p += twist.v_m_s * h;
            r = UnitQuaternion::from_scaled_axis(twist.w_rad_s * h) * r;
        }
        let closed = twist.advance(&start, t_end);
        // 80 000 rounded additions: 1e-12 m is well below their sum's error.
        assert!((closed.translation.vector - p).amax() < 1e-10);
        let dr = theta_r_from_rotation(closed.rotation.inverse() * r).norm();
        assert!(dr < 1e-9, "{dr} rad");
        // The origin's velocity is v whatever the rotation: a point off the
        // origin also moves with w x r.
        let back = twist.advance(&closed, -t_end);
        assert!((back.to_homogeneous() - start.to_homogeneous()).amax() < 1e-12);
    }

    #[test]
    fn a_still_or_broken_twist_is_no_motion() {
        assert_eq!(ObjectTwist::from_base(&[0.0; 6]), None);
        assert_eq!(
            ObjectTwist::from_base(&[0.1, 0.0, f64::NAN, 0.0, 0.0, 0.0]),
            None
        );
        let mut msg = PoseEstimate {
            header: Default::default(),
            c_t_o: Default::default(),
            object_twist_base: [0.0; 6],
            covariance: [0.0; 144],
            b_t_o: common::msg::Pose {
                xyz_m: [0.1, 0.2, 0.3],
                zyx_rad: [0.1, 0.2, 0.3],
            },
            features_used: 4,
            valid: 1,
        };
        msg.header.origin_ns = 5_000_000_000;
        let still = ObjectEstimate::from_msg(&msg).expect("valid");
        assert_eq!(still.at(9_000_000_000), still.b_t_o, "exactly the pose");
        msg.object_twist_base = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0];
        let moving = ObjectEstimate::from_msg(&msg).expect("valid");
        let x = |ns| moving.at(ns).translation.x;
        assert!((x(7_000_000_000) - 0.3).abs() < 1e-12, "2 s at 0.1 m/s");
        assert!((x(4_000_000_000) - 0.0).abs() < 1e-12, "1 s before");
        let aged = moving.still_if_older(5_400_000_000, 0.5);
        assert_eq!(aged, moving, "0.4 s old: still moving");
        let stale = moving.still_if_older(5_600_000_000, 0.5);
        assert_eq!((stale.twist, stale.at(9_000_000_000)), (None, moving.b_t_o));
        msg.valid = 0;
        assert!(ObjectEstimate::from_msg(&msg).is_none());
    }
}

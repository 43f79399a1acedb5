//! The true object pose over time from `[truth.object_motion]`.
//!
//! Convention (the observer's state, `PoseEstimate::object_twist_base` and
//! `services/observer/src/motion.rs`): a twist `[v; w]` is the velocity `v`
//! (m/s) of the OBJECT-FRAME ORIGIN in the base frame and the angular
//! velocity `w` (rad/s) in the base frame, the object turning about its own
//! origin. Over a segment of constant twist lasting `dt` this integrates
//! exactly to
//!
//!   b p_o(t0 + dt) = b p_o(t0) + v dt,
//!   bRo(t0 + dt)   = exp([w]x dt) bRo(t0)   (the SO(3) exponential map),
//!
//! i.e. the origin moves on a straight line while the object spins about it.
//! (This is not the SE(3) exponential of a base-frame screw, whose `v` is
//! the velocity of the point at the base origin.) So the EKF's estimated
//! twist can be compared with [`twist_at`] directly.

use common::config::ObjectMotion;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The true object pose bTo at `t_s` seconds since the run start, starting
/// from `b_t_o_start` (`truth.object_pose`). Each segment contributes the
/// part of it that lies before `t_s`; before the first segment, between
/// segments and after the last the object rests. `motion` must be validated
/// (segments in time order, not overlapping); `None` means a still object.
pub fn pose_at(
    b_t_o_start: &Isometry3<f64>,
    motion: Option<&ObjectMotion>,
    t_s: f64,
) -> Isometry3<f64> {
    let Some(motion) = motion else {
        return *b_t_o_start;
    };
    let mut origin = b_t_o_start.translation.vector;
    let mut rotation = b_t_o_start.rotation;
    for segment in &motion.segments {
        if t_s <= segment.start_s {
            // Time order: no later segment has started either.
            break;
        }
        let dt_s = (t_s - segment.start_s).min(segment.duration_s);
        origin += Vector3::from(segment.velocity_m_s) * dt_s;
        // Left-multiplied: w is in the base frame, and rotating about the
        // object origin leaves the origin where the translation put it.
        let turn =
            UnitQuaternion::from_scaled_axis(Vector3::from(segment.angular_velocity_rad_s) * dt_s);
        rotation = turn * rotation;
    }
    Isometry3::from_parts(Translation3::from(origin), rotation)
}

/// The true object twist `[vx, vy, vz, wx, wy, wz]` (m/s, rad/s, base
/// frame, velocity of the object origin) at `t_s`. A segment covers
/// `[start_s, start_s + duration_s)`: at its end the twist is already the
/// next segment's, or zero.
pub fn twist_at(motion: Option<&ObjectMotion>, t_s: f64) -> [f64; 6] {
    let segment = motion.and_then(|m| {
        m.segments
            .iter()
            .find(|s| t_s >= s.start_s && t_s < s.end_s())
    });
    match segment {
        Some(s) => {
            let [vx, vy, vz] = s.velocity_m_s;
            let [wx, wy, wz] = s.angular_velocity_rad_s;
            [vx, vy, vz, wx, wy, wz]
        }
        None => [0.0; 6],
    }
}

/// When the object stops for good, s since the run start: the end of the
/// last segment that moves it (segments with a zero twist do not count); 0
/// for a still object. From then on `pose_at` is constant.
pub fn still_after_s(motion: Option<&ObjectMotion>) -> f64 {
    motion
        .map(|m| {
            m.segments
                .iter()
                .filter(|s| s.is_moving())
                .map(|s| s.end_s())
                .fold(0.0, f64::max)
        })
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::config::MotionSegment;
    use common::geometry::{rotation_from_zyx, theta_r_from_rotation};
    use std::f64::consts::{FRAC_PI_2, PI};

    fn segment(start_s: f64, duration_s: f64, v: [f64; 3], w: [f64; 3]) -> MotionSegment {
        MotionSegment {
            start_s,
            duration_s,
            velocity_m_s: v,
            angular_velocity_rad_s: w,
        }
    }

    fn motion(segments: Vec<MotionSegment>) -> ObjectMotion {
        ObjectMotion { segments }
    }

    fn start_pose() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.13, 0.46, 0.17),
            rotation_from_zyx([2.356, 0.17, 0.0]),
        )
    }

    /// Largest difference of two poses: translation in m, rotation in rad.
    fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
        let dp = (a.translation.vector - b.translation.vector).norm();
        let dr = theta_r_from_rotation(a.rotation * b.rotation.inverse()).norm();
        dp.max(dr)
    }

    #[test]
    fn no_motion_is_the_start_pose_at_every_time() {
        let b_t_o = start_pose();
        for t in [-1.0, 0.0, 5.0, 1e4] {
            assert_eq!(pose_at(&b_t_o, None, t), b_t_o);
            assert_eq!(twist_at(None, t), [0.0; 6]);
        }
        let empty = motion(vec![]);
        assert_eq!(pose_at(&b_t_o, Some(&empty), 3.0), b_t_o);
        assert_eq!(still_after_s(None), 0.0);
        assert_eq!(still_after_s(Some(&empty)), 0.0);
    }

    #[test]
    fn pure_translation_moves_the_origin_and_keeps_the_orientation() {
        let b_t_o = start_pose();
        let m = motion(vec![segment(1.0, 2.0, [0.05, -0.02, 0.01], [0.0; 3])]);
        let expect = |dt: f64| {
            let mut p = b_t_o;
            p.translation.vector += Vector3::new(0.05, -0.02, 0.01) * dt;
            p
        };
        for (t, dt) in [(0.5, 0.0), (1.0, 0.0), (2.0, 1.0), (3.0, 2.0), (10.0, 2.0)] {
            let p = pose_at(&b_t_o, Some(&m), t);
            assert!(pose_error(&p, &expect(dt)) < 1e-12, "t = {t}");
        }
        assert_eq!(twist_at(Some(&m), 2.0), [0.05, -0.02, 0.01, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn pure_rotation_turns_about_the_object_origin_in_base_axes() {
        // A quarter turn about base z over 2 s: the origin stays put and the
        // object's x axis, which points along base x at the start, ends
        // along base y.
        let b_t_o = Isometry3::translation(0.2, 0.4, 0.1);
        let m = motion(vec![segment(
            0.0,
            2.0,
            [0.0; 3],
            [0.0, 0.0, FRAC_PI_2 / 2.0],
        )]);
        let end = pose_at(&b_t_o, Some(&m), 2.0);
        assert!((end.translation.vector - b_t_o.translation.vector).norm() < 1e-15);
        let x_axis = end.rotation * Vector3::x();
        assert!((x_axis - Vector3::y()).norm() < 1e-12, "{x_axis}");
        // Base axes, not object axes: with the object tilted first, a turn
        // about base z still maps base x to base y.
        let tilted = Isometry3::from_parts(
            Translation3::new(0.2, 0.4, 0.1),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.3, 0.0, 0.0)),
        );
        let end = pose_at(&tilted, Some(&m), 2.0);
        let base_x_in_object = tilted.rotation.inverse() * Vector3::x();
        let moved = end.rotation * base_x_in_object;
        assert!((moved - Vector3::y()).norm() < 1e-12, "{moved}");
        // Half way the angle is half a quarter turn.
        let mid = pose_at(&b_t_o, Some(&m), 1.0);
        assert!((mid.rotation.angle() - PI / 4.0).abs() < 1e-12);
    }

    #[test]
    fn translation_and_rotation_together_keep_a_straight_origin_path() {
        let b_t_o = start_pose();
        let v = [0.03, 0.01, -0.02];
        let w = [0.2, -0.4, 0.6];
        let m = motion(vec![segment(0.5, 3.0, v, w)]);
        let t = 2.0;
        let p = pose_at(&b_t_o, Some(&m), t);
        let dt = t - 0.5;
        let origin = b_t_o.translation.vector + Vector3::from(v) * dt;
        let rotation = UnitQuaternion::from_scaled_axis(Vector3::from(w) * dt) * b_t_o.rotation;
        let expect = Isometry3::from_parts(Translation3::from(origin), rotation);
        assert!(pose_error(&p, &expect) < 1e-12);
        // A point off the origin is NOT on a straight line: it circles.
        let point = nalgebra::Point3::new(0.05, 0.0, 0.0);
        let a = b_t_o * point;
        let b = pose_at(&b_t_o, Some(&m), 1.5) * point;
        let c = p * point;
        let off_line = ((b - a) - (c - a) * (1.0 / 1.5)).norm();
        assert!(off_line > 1e-3, "{off_line}");
    }

    #[test]
    fn several_segments_compose_in_time_order_with_rests_between() {
        let b_t_o = start_pose();
        let m = motion(vec![
            segment(1.0, 1.0, [0.1, 0.0, 0.0], [0.0, 0.0, 0.5]),
            segment(3.0, 2.0, [0.0, 0.05, 0.0], [0.3, 0.0, 0.0]),
            segment(5.0, 1.0, [0.0; 3], [0.0; 3]),
        ]);
        let after_first = {
            let mut p = b_t_o;
            p.translation.vector += Vector3::new(0.1, 0.0, 0.0);
            p.rotation = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.5)) * p.rotation;
            p
        };
        // Inside the first, between, inside the second, after the last.
        let inside = pose_at(&b_t_o, Some(&m), 1.5);
        assert!((inside.translation.x - (b_t_o.translation.x + 0.05)).abs() < 1e-12);
        for t in [2.0, 2.5, 3.0] {
            assert!(pose_error(&pose_at(&b_t_o, Some(&m), t), &after_first) < 1e-12);
        }
        let after_second = {
            let mut p = after_first;
            p.translation.vector += Vector3::new(0.0, 0.1, 0.0);
            p.rotation = UnitQuaternion::from_scaled_axis(Vector3::new(0.6, 0.0, 0.0)) * p.rotation;
            p
        };
        for t in [5.0, 5.5, 7.0, 100.0] {
            assert!(pose_error(&pose_at(&b_t_o, Some(&m), t), &after_second) < 1e-12);
        }
        assert_eq!(twist_at(Some(&m), 0.5), [0.0; 6]);
        assert_eq!(twist_at(Some(&m), 1.0)[0], 0.1);
        assert_eq!(twist_at(Some(&m), 2.0), [0.0; 6], "end is exclusive");
        assert_eq!(twist_at(Some(&m), 4.0)[3], 0.3);
        assert_eq!(twist_at(Some(&m), 5.5), [0.0; 6]);
        // The zero-twist third segment does not delay the stop.
        assert_eq!(still_after_s(Some(&m)), 5.0);
    }

    #[test]
    fn pose_is_continuous_across_segment_boundaries() {
        let b_t_o = start_pose();
        let m = motion(vec![
            segment(0.0, 1.0, [0.2, -0.1, 0.05], [1.0, -0.5, 2.0]),
            segment(1.0, 1.0, [-0.3, 0.2, 0.0], [-2.0, 1.0, 0.3]),
        ]);
        let eps = 1e-9;
        for boundary in [0.0, 1.0, 2.0] {
            let before = pose_at(&b_t_o, Some(&m), boundary - eps);
            let after = pose_at(&b_t_o, Some(&m), boundary + eps);
            // A jump would be of the order of the twist (0.1 to 2 per s).
            assert!(pose_error(&before, &after) < 1e-8, "t = {boundary}");
        }
    }

    #[test]
    fn time_derivative_of_the_pose_is_the_twist() {
        let b_t_o = start_pose();
        let m = motion(vec![
            segment(0.2, 1.0, [0.2, -0.1, 0.05], [1.0, -0.5, 2.0]),
            segment(1.5, 2.0, [-0.3, 0.2, 0.0], [-2.0, 1.0, 0.3]),
        ]);
        let h = 1e-6;
        for t in [0.1, 0.5, 1.1, 1.3, 1.6, 2.9, 4.0] {
            let plus = pose_at(&b_t_o, Some(&m), t + h);
            let minus = pose_at(&b_t_o, Some(&m), t - h);
            let v_fd = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
            // Base-frame angular velocity: the left increment R+ R-^-1.
            let w_fd = theta_r_from_rotation(plus.rotation * minus.rotation.inverse()) / (2.0 * h);
            let twist = twist_at(Some(&m), t);
            for k in 0..3 {
                assert!((v_fd[k] - twist[k]).abs() < 1e-8, "t = {t}: v {v_fd}");
                assert!((w_fd[k] - twist[3 + k]).abs() < 1e-8, "t = {t}: w {w_fd}");
            }
        }
    }
}

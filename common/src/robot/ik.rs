//! Closed-form inverse kinematics of the A465 structure: the wrist axes 4, 5, 6
//! meet at the wrist centre, so position (q1..q3) and orientation (q4..q6)
//! decouple.

use super::{ArmModel, JointLimits, JointVector};
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::f64::consts::{PI, TAU};

/// Wrist centre closer than this to the base z axis: q1 is arbitrary.
const SHOULDER_SINGULAR_EPS_M: f64 = 1e-12;
/// |sin q5| below this: only q4 + q6 is determined.
const WRIST_SINGULAR_EPS: f64 = 1e-12;
/// |sin q3| may exceed 1 by this much (rounding at full stretch or fold).
const REACH_TOL: f64 = 1e-10;
/// Joint values this close to a limit are snapped onto it.
const LIMIT_SNAP_RAD: f64 = 1e-12;
/// Solutions closer than this (max abs joint difference) are the same.
const DUPLICATE_TOL_RAD: f64 = 1e-9;

impl ArmModel {
    /// Every joint vector within the limits that reaches flange pose `b_t_e`:
    /// each geometric solution (shoulder x elbow x wrist) with every in-limit
    /// 2 pi-shift of each joint. Empty when the pose is unreachable or not
    /// finite. At the wrist singularity (sin q5 = 0) one representative of the
    /// family is returned, with q4 = 0 before shifting; at the shoulder
    /// singularity (wrist centre on the base axis) q1 = 0 or pi.
    pub fn inverse_kinematics(&self, b_t_e: &Isometry3<f64>) -> Vec<JointVector> {
        let mut solutions: Vec<JointVector> = Vec::new();
        for geometric in self.inverse_kinematics_unfiltered(b_t_e) {
            for q in in_limit_equivalents(&geometric, &self.limits) {
                if !solutions
                    .iter()
                    .any(|s| max_abs_difference(s, &q) < DUPLICATE_TOL_RAD)
                {
                    solutions.push(q);
                }
            }
        }
        solutions
    }

    /// The geometric solutions (up to 8), each joint wrapped to (-pi, pi], not
    /// filtered by the joint limits.
    pub fn inverse_kinematics_unfiltered(&self, b_t_e: &Isometry3<f64>) -> Vec<JointVector> {
        let p_e = b_t_e.translation.vector;
        let r_e = b_t_e.rotation.to_rotation_matrix().into_inner();
        if !p_e.iter().chain(r_e.iter()).all(|x| x.is_finite()) {
            return Vec::new();
        }
        let d1 = self.dh[0].d_m;
        let a2 = self.dh[1].a_m;
        let d4 = self.dh[3].d_m;
        let d6 = self.dh[5].d_m;
        let p_w = p_e - r_e * Vector3::new(0.0, 0.0, d6);
        // No shoulder offset: the wrist centre lies in the vertical plane at
        // angle q1 (or q1 + pi with the arm reaching backwards).
        let q1_front = if p_w.x.hypot(p_w.y) < SHOULDER_SINGULAR_EPS_M {
            0.0
        } else {
            p_w.y.atan2(p_w.x)
        };
        let mut solutions: Vec<JointVector> = Vec::new();
        for q1 in [q1_front, q1_front + PI] {
            let (s1, c1) = q1.sin_cos();
            // Wrist centre in frame 1: (r, h) = a2 (c2, s2) + d4 (-s23, c23).
            let r = c1 * p_w.x + s1 * p_w.y;
            let h = p_w.z - d1;
            let s3 = (a2 * a2 + d4 * d4 - r * r - h * h) / (2.0 * a2 * d4);
            if s3.abs() > 1.0 + REACH_TOL {
                return Vec::new();
            }
            let s3 = s3.clamp(-1.0, 1.0);
            let c3_abs = (1.0 - s3 * s3).max(0.0).sqrt();
            for c3 in [c3_abs, -c3_abs] {
                let q3 = s3.atan2(c3);
                // (r, h) is (a2 - d4 s3, d4 c3) rotated by q2.
                let q2 = h.atan2(r) - (d4 * c3).atan2(a2 - d4 * s3);
                let b_t_3 =
                    self.dh[0].transform(q1) * self.dh[1].transform(q2) * self.dh[2].transform(q3);
                let r_36 = b_t_3.rotation.to_rotation_matrix().into_inner().transpose() * r_e;
                for [q4, q5, q6] in wrist_solutions(&r_36) {
                    let q = [q1, q2, q3, q4, q5, q6].map(wrap_angle);
                    if !solutions
                        .iter()
                        .any(|s| max_wrapped_difference(s, &q) < DUPLICATE_TOL_RAD)
                    {
                        solutions.push(q);
                    }
                }
            }
        }
        solutions
    }
}

/// (q4, q5, q6) with 3R6 = Rz(q4) Ry(-q5) Rz(q6), the rotation of
/// A4 A5 A6 (Rx(pi/2) Rz(q5) Rx(-pi/2) = Ry(-q5)).
fn wrist_solutions(r_36: &Matrix3<f64>) -> Vec<[f64; 3]> {
    let sin_q5_abs = r_36[(0, 2)].hypot(r_36[(1, 2)]);
    if sin_q5_abs < WRIST_SINGULAR_EPS {
        return vec![wrist_from_q4(r_36, 0.0)];
    }
    // Third column is (-c4 s5, -s4 s5, c5); this q4 is the sin q5 > 0 branch.
    let q4 = (-r_36[(1, 2)]).atan2(-r_36[(0, 2)]);
    vec![wrist_from_q4(r_36, q4), wrist_from_q4(r_36, q4 + PI)]
}

/// q5, q6 from Rz(q4)^T 3R6 = Ry(-q5) Rz(q6): solving them after q4 keeps the
/// orientation exact even where q4 itself is poorly conditioned (small q5).
fn wrist_from_q4(r: &Matrix3<f64>, q4: f64) -> [f64; 3] {
    let (s4, c4) = q4.sin_cos();
    let q5 = (-(c4 * r[(0, 2)] + s4 * r[(1, 2)])).atan2(r[(2, 2)]);
    let q6 = (c4 * r[(1, 0)] - s4 * r[(0, 0)]).atan2(c4 * r[(1, 1)] - s4 * r[(0, 1)]);
    [q4, q5, q6]
}

/// Angle in (-pi, pi].
pub(crate) fn wrap_angle(angle_rad: f64) -> f64 {
    let wrapped = angle_rad.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

/// Every combination of per-joint 2 pi-shifts of `q` inside the limits.
fn in_limit_equivalents(q: &JointVector, limits: &JointLimits) -> Vec<JointVector> {
    let mut combinations = vec![*q];
    for joint in 0..6 {
        let values = joint_equivalents(q[joint], limits.q_min_rad[joint], limits.q_max_rad[joint]);
        combinations = combinations
            .iter()
            .flat_map(|base| {
                values.iter().map(move |&value| {
                    let mut shifted = *base;
                    shifted[joint] = value;
                    shifted
                })
            })
            .collect();
    }
    combinations
}

/// angle + 2 pi k for every integer k that lands in [min, max]; the limit
/// range is validated to at most 4 pi, so this is at most three values.
fn joint_equivalents(angle_rad: f64, min_rad: f64, max_rad: f64) -> Vec<f64> {
    let k_min = ((min_rad - LIMIT_SNAP_RAD - angle_rad) / TAU).ceil();
    let k_max = ((max_rad + LIMIT_SNAP_RAD - angle_rad) / TAU).floor();
    let mut values = Vec::new();
    let mut k = k_min;
    while k <= k_max {
        values.push((angle_rad + k * TAU).clamp(min_rad, max_rad));
        k += 1.0;
    }
    values
}

fn max_abs_difference(a: &JointVector, b: &JointVector) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

pub(crate) fn max_wrapped_difference(a: &JointVector, b: &JointVector) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| wrap_angle(x - y).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::theta_r_from_rotation;
    use crate::robot::tests::random_in_limits;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use std::f64::consts::FRAC_PI_2;

    /// (position error m, rotation error rad) of reaching `target` with q.
    fn pose_error(arm: &ArmModel, q: &JointVector, target: &Isometry3<f64>) -> (f64, f64) {
        let reached = arm.flange_pose(q);
        let position = (reached.translation.vector - target.translation.vector).norm();
        let rotation = theta_r_from_rotation(reached.rotation.inverse() * target.rotation).norm();
        (position, rotation)
    }

    #[test]
    fn round_trip_on_random_configurations() {
        let arm = ArmModel::crs_a465();
        let mut rng = StdRng::seed_from_u64(2024);
        let mut tested = 0;
        while tested < 1000 {
            let q = random_in_limits(&mut rng, arm.limits());
            // At sin q5 = 0 the IK returns one representative of a family
            // (q4 + q6 fixed), not necessarily the sample; close to it q4 is
            // recovered with error ~1e-16 / |sin q5|, so only samples that
            // would exceed the 1e-7 comparison tolerance are skipped.
            if q[4].sin().abs() < 1e-6 {
                continue;
            }
            tested += 1;
            let target = arm.flange_pose(&q);
            assert_eq!(arm.inverse_kinematics_unfiltered(&target).len(), 8, "{q:?}");
            let solutions = arm.inverse_kinematics(&target);
            for s in &solutions {
                assert!(arm.limits().contains(s), "{s:?} outside limits");
                let (dp, dr) = pose_error(&arm, s, &target);
                assert!(dp < 1e-9 && dr < 1e-9, "q {q:?} sol {s:?}: {dp} m {dr} rad");
            }
            assert!(
                solutions
                    .iter()
                    .any(|s| max_wrapped_difference(s, &q) < 1e-7),
                "sample {q:?} not among {solutions:?}"
            );
        }
    }

    #[test]
    fn singular_poses_give_finite_solutions() {
        let arm = ArmModel::crs_a465();
        for q in [
            // Straight up: shoulder, elbow and wrist singular at once.
            [0.0, FRAC_PI_2, -FRAC_PI_2, 0.0, 0.0, 0.0],
            // Wrist singular only.
            [0.4, 1.2, -2.0, 0.7, 0.0, -0.3],
        ] {
            let target = arm.flange_pose(&q);
            let solutions = arm.inverse_kinematics(&target);
            assert!(!solutions.is_empty(), "{q:?}");
            for s in &solutions {
                assert!(s.iter().all(|x| x.is_finite()));
                let (dp, dr) = pose_error(&arm, s, &target);
                assert!(dp < 1e-9 && dr < 1e-9, "{s:?}: {dp} m {dr} rad");
            }
            // The family representative has q4 = 0 (or its 2 pi-shifts).
            assert!(solutions.iter().any(|s| wrap_angle(s[3]).abs() < 1e-12));
        }
    }

    #[test]
    fn unreachable_and_invalid_poses_give_no_solution() {
        let arm = ArmModel::crs_a465();
        let far = Isometry3::translation(1.5, 0.0, 0.3);
        assert!(arm.inverse_kinematics(&far).is_empty());
        assert!(arm.inverse_kinematics_unfiltered(&far).is_empty());
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.3);
        assert!(arm.inverse_kinematics(&nan).is_empty());
    }

    #[test]
    fn shifts_cover_q3_below_minus_pi() {
        // q3 = -3.3 wraps to +2.98, outside the limits; only the -2 pi shift
        // brings it back, and the IK must find it.
        let arm = ArmModel::crs_a465();
        let q = [0.2, 2.5, -3.3, 0.3, 0.8, -0.4];
        assert!(arm.limits().contains(&q));
        let solutions = arm.inverse_kinematics(&arm.flange_pose(&q));
        assert!(solutions.iter().any(|s| max_abs_difference(s, &q) < 1e-7));
        let q4_limits = JointLimits::crs_a465();
        let (min, max) = (q4_limits.q_min_rad[3], q4_limits.q_max_rad[3]);
        assert_eq!(joint_equivalents(PI, min, max).len(), 2);
        assert!(joint_equivalents(3.0, -2.9845, 2.9845).is_empty());
    }
}

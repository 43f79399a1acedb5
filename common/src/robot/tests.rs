//! Forward kinematics against hand-computed poses, Jacobians against central
//! finite differences, model validation.

use super::*;
use crate::geometry::{pose_from_spec, ry, theta_r_from_rotation};
use nalgebra::{Matrix3, UnitQuaternion};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A configuration drawn uniformly inside the limits.
pub(crate) fn random_in_limits(rng: &mut StdRng, limits: &JointLimits) -> JointVector {
    std::array::from_fn(|i| rng.random_range(limits.q_min_rad[i]..=limits.q_max_rad[i]))
}

/// The thesis's hand-measured eTc (docs/DESIGN.md §6 (truth and model)).
pub(crate) fn model_e_t_c() -> Isometry3<f64> {
    pose_from_spec([0.0, -0.085, 0.070], "Rz(90) Rx(-12.5)").expect("valid spec")
}

fn assert_pose(actual: &Isometry3<f64>, p_m: [f64; 3], r: &UnitQuaternion<f64>) {
    let dp = (actual.translation.vector - Vector3::from(p_m)).amax();
    let dr = theta_r_from_rotation(actual.rotation.inverse() * r).norm();
    assert!(
        dp < 1e-12 && dr < 1e-12,
        "{actual} vs {p_m:?} {r}: {dp} m, {dr} rad"
    );
}

#[test]
fn forward_kinematics_matches_hand_computed_poses() {
    let arm = ArmModel::crs_a465();
    let identity = UnitQuaternion::identity();
    // q = 0: frame 1 at d1 with z1 = -y0; the upper arm runs a2 along +x;
    // A3 = Rx(-pi/2) undoes A1's twist, so the forearm (d4) and the flange
    // offset (d6) stack up along +z: (a2, 0, d1 + d4 + d6).
    let frames = arm.link_frames(&[0.0; 6]);
    assert_pose(&frames[2], [0.3048, 0.0, 0.3302], &(rx(FRAC_PI_2)).rotation);
    assert_pose(&frames[4], [0.3048, 0.0, 0.6604], &(rx(FRAC_PI_2)).rotation);
    assert_pose(&frames[6], [0.3048, 0.0, 0.7366], &identity);
    // Straight up: d1 + a2 + d4 + d6 = 1.0414 m.
    let up = [0.0, FRAC_PI_2, -FRAC_PI_2, 0.0, 0.0, 0.0];
    assert_pose(&arm.flange_pose(&up), [0.0, 0.0, 1.0414], &identity);
    // q1 = q5 = pi/2: the wrist (3R5 = Rx(pi/2) Rz(pi/2) Rx(-pi/2) = Ry(-pi/2))
    // points the flange back along -x of the q1 = 0 arm, d6 short of the wrist
    // centre (a2, 0, d1 + d4); q1 then turns all of it onto +y.
    let q = [FRAC_PI_2, 0.0, 0.0, 0.0, FRAC_PI_2, 0.0];
    let r = (rz(FRAC_PI_2) * ry(-FRAC_PI_2)).rotation;
    assert_pose(&arm.flange_pose(&q), [0.0, 0.3048 - 0.0762, 0.6604], &r);
    let r_matrix = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
    assert!((r.to_rotation_matrix().into_inner() - r_matrix).amax() < 1e-15);
    // bTc = bTe eTc.
    let e_t_c = model_e_t_c();
    let b_t_c = arm.camera_pose(&q, &e_t_c);
    assert!(
        (b_t_c.translation.vector - (arm.flange_pose(&q) * e_t_c).translation.vector).amax()
            < 1e-15
    );
}

/// Central differences of a pose-valued function of q: columns are
/// [d position; omega], both in the coordinates given by `to_local`.
fn fd_jacobian(
    pose: impl Fn(&JointVector) -> Isometry3<f64>,
    q: &JointVector,
    to_local: &UnitQuaternion<f64>,
) -> Matrix6<f64> {
    let h = 1e-6;
    let mut j = Matrix6::zeros();
    for i in 0..6 {
        let (mut plus, mut minus) = (*q, *q);
        plus[i] += h;
        minus[i] -= h;
        let (tp, tm) = (pose(&plus), pose(&minus));
        let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
        // R(q+h) R(q-h)^T = exp(2h [omega]x), omega in base coordinates.
        let omega = theta_r_from_rotation(tp.rotation * tm.rotation.inverse()) / (2.0 * h);
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&(to_local * v));
        j.fixed_view_mut::<3, 1>(3, i)
            .copy_from(&(to_local * omega));
    }
    j
}

#[test]
fn jacobian_base_matches_finite_differences() {
    let arm = ArmModel::crs_a465();
    let mut rng = StdRng::seed_from_u64(1);
    for _ in 0..100 {
        let q = random_in_limits(&mut rng, arm.limits());
        let fd = fd_jacobian(|q| arm.flange_pose(q), &q, &UnitQuaternion::identity());
        let error = (arm.jacobian_base(&q) - fd).amax();
        assert!(error < 1e-6, "{q:?}: {error}");
    }
}

#[test]
fn jacobian_camera_matches_finite_differences() {
    let arm = ArmModel::crs_a465();
    let e_t_c = model_e_t_c();
    let mut rng = StdRng::seed_from_u64(2);
    for _ in 0..100 {
        let q = random_in_limits(&mut rng, arm.limits());
        // Camera-frame screw: base-frame rates of the camera pose rotated
        // into the camera frame.
        let c_r_b = arm.camera_pose(&q, &e_t_c).rotation.inverse();
        let fd = fd_jacobian(|q| arm.camera_pose(q, &e_t_c), &q, &c_r_b);
        let error = (arm.jacobian_camera(&q, &e_t_c) - fd).amax();
        assert!(error < 1e-6, "{q:?}: {error}");
    }
}

#[test]
fn joint_limits_report_the_first_violation() {
    let limits = JointLimits::crs_a465();
    assert!(limits.contains(&[0.0, 1.0, -1.0, 0.0, 0.0, 0.0]));
    assert!(limits.contains(&limits.q_min_rad) && limits.contains(&limits.q_max_rad));
    let v = limits.first_violation(&[0.0, 1.0, 0.5, 9.0, 0.0, 0.0]);
    assert_eq!(
        v.map(|v| (v.joint, v.value_rad, v.max_rad)),
        Some((2, 0.5, 0.4189))
    );
    let nan = limits.first_violation(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(nan.map(|v| v.joint), Some(1));
}

#[test]
fn model_validation_rejects_what_the_ik_cannot_handle() {
    let a465 = ArmModel::crs_a465();
    let ok = ArmModel::new(*a465.dh(), *a465.limits());
    assert_eq!(ok.as_ref().ok(), Some(&a465));
    let mut offset = *a465.dh();
    offset[2].a_m = 0.02;
    assert!(matches!(
        ArmModel::new(offset, *a465.limits()),
        Err(RobotError::UnsupportedDh {
            row: 2,
            field: "a_m",
            ..
        })
    ));
    let mut zero_forearm = *a465.dh();
    zero_forearm[3].d_m = 0.0;
    assert!(ArmModel::new(zero_forearm, *a465.limits()).is_err());
    let mut inverted = *a465.limits();
    inverted.q_min_rad[4] = 2.0;
    assert!(matches!(
        ArmModel::new(*a465.dh(), inverted),
        Err(RobotError::InvalidLimits { joint: 4, .. })
    ));
}

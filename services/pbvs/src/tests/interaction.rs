//! L_PBVS (eqs. 4.7-4.9) against central finite differences of the error
//! along camera twists, in both error frames; the closed-form inverse (eq.
//! 4.16 corrected); theta -> 0 and theta near pi.

use std::f64::consts::PI;

use common::geometry::pose_from_spec;
use nalgebra::{Isometry3, Matrix3, Matrix6, Unit, UnitQuaternion, Vector3, Vector6};

use crate::{
    ErrorFrame, PoseError, interaction_matrix, interaction_matrix_inverse, l_theta_r,
    l_theta_r_inverse,
};

const FRAMES: [ErrorFrame; 2] = [ErrorFrame::Target, ErrorFrame::Camera];

/// The error after the camera moves with `twist` (current-camera
/// coordinates, v of the camera origin) for `t` seconds: the camera frame
/// becomes c Tc1 = (exp([omega]x t), v t), exact to first order in t.
fn error_after(
    frame: ErrorFrame,
    c_t_o: &Isometry3<f64>,
    c_star_t_o: &Isometry3<f64>,
    twist: &Vector6<f64>,
    t: f64,
) -> Vector6<f64> {
    let c_t_c1 = Isometry3::new(twist.fixed_rows::<3>(0) * t, twist.fixed_rows::<3>(3) * t);
    PoseError::new(frame, &(c_t_c1.inverse() * c_t_o), c_star_t_o)
        .expect("finite")
        .e
}

/// (e(t = h) - e(t = -h)) / 2h along `twist`.
fn rate(
    frame: ErrorFrame,
    c_t_o: &Isometry3<f64>,
    c_star_t_o: &Isometry3<f64>,
    twist: &Vector6<f64>,
    h: f64,
) -> Vector6<f64> {
    (error_after(frame, c_t_o, c_star_t_o, twist, h)
        - error_after(frame, c_t_o, c_star_t_o, twist, -h))
        / (2.0 * h)
}

/// A desired c*To (object 0.3 m ahead, seen from above) and the current cTo
/// of a camera displaced from the desired one by `offset_m` and turned by
/// `theta` about `axis` (c*Tc).
fn poses(
    theta: f64,
    axis: Vector3<f64>,
    offset_m: Vector3<f64>,
) -> (Isometry3<f64>, Isometry3<f64>) {
    let c_star_t_o = pose_from_spec([0.03, -0.02, 0.30], "Rz(20) Rx(165)").expect("spec");
    let c_star_t_c = Isometry3::from_parts(
        offset_m.into(),
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), theta),
    );
    (c_star_t_c.inverse() * c_star_t_o, c_star_t_o)
}

/// Poses over the whole rotation range, several axes and offsets, from a
/// fixed xorshift sequence.
fn cases() -> Vec<(Isometry3<f64>, Isometry3<f64>)> {
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % 2_000_001) as f64 / 1_000_000.0 - 1.0
    };
    let mut out = Vec::new();
    for theta in [
        0.0,
        1e-9,
        1e-4,
        0.999e-3,
        1.001e-3,
        0.3,
        1.5,
        2.5,
        3.0,
        PI - 1e-3,
    ] {
        for _ in 0..3 {
            let axis = Vector3::new(next(), next(), next()) + Vector3::new(0.0, 0.0, 1e-3);
            let offset = Vector3::new(next(), next(), next()) * 0.2;
            out.push(poses(theta, axis, offset));
        }
    }
    out
}

#[test]
fn the_error_rate_along_every_camera_twist_is_l_times_the_twist() {
    let h = 1e-6;
    for frame in FRAMES {
        for (c_t_o, c_star_t_o) in cases() {
            let error = PoseError::new(frame, &c_t_o, &c_star_t_o).expect("finite");
            let l = interaction_matrix(&error);
            for k in 0..6 {
                let twist = Vector6::ith(k, 1.0);
                let fd = rate(frame, &c_t_o, &c_star_t_o, &twist, h);
                let gap = (l * twist - fd).amax();
                assert!(
                    gap < 1e-6,
                    "{frame:?} theta {:.6} column {k}: {} vs {fd}",
                    error.rotation_rad(),
                    l * twist
                );
            }
            // And along a generic twist (linearity, not only columns).
            let twist = Vector6::new(0.02, -0.05, 0.03, 0.4, -0.2, 0.7);
            let fd = rate(frame, &c_t_o, &c_star_t_o, &twist, h);
            assert!((l * twist - fd).amax() < 1e-6, "{frame:?}");
        }
    }
}

#[test]
fn the_rate_stays_l_v_just_below_pi() {
    // theta r jumps across pi, so the steps must stay below it.
    for frame in FRAMES {
        for margin in [1e-2, 1e-4] {
            let (c_t_o, c_star_t_o) = poses(
                PI - margin,
                Vector3::new(0.2, -0.5, 1.0),
                Vector3::new(0.05, 0.02, -0.1),
            );
            let error = PoseError::new(frame, &c_t_o, &c_star_t_o).expect("finite");
            let l = interaction_matrix(&error);
            let h = margin * 1e-3;
            for k in 0..6 {
                let twist = Vector6::ith(k, 1.0);
                let fd = rate(frame, &c_t_o, &c_star_t_o, &twist, h);
                let gap = (l * twist - fd).amax();
                assert!(gap < 1e-5, "{frame:?} pi - {margin} column {k}: gap {gap}");
            }
        }
    }
}

#[test]
fn the_closed_form_inverse_inverts_l_and_gives_exponential_decrease() {
    let (h, lambda) = (1e-6, 0.7);
    for frame in FRAMES {
        for (c_t_o, c_star_t_o) in cases() {
            let error = PoseError::new(frame, &c_t_o, &c_star_t_o).expect("finite");
            let (l, l_inv) = (
                interaction_matrix(&error),
                interaction_matrix_inverse(&error),
            );
            assert!(
                (l_inv * l - Matrix6::identity()).amax() < 1e-12,
                "{frame:?}"
            );
            assert!(
                (l * l_inv - Matrix6::identity()).amax() < 1e-12,
                "{frame:?}"
            );
            // v = -lambda L^-1 e makes e_dot = -lambda e (eq. 4.17).
            let twist = -lambda * l_inv * error.e;
            let fd = rate(frame, &c_t_o, &c_star_t_o, &twist, h);
            assert!((fd + lambda * error.e).amax() < 1e-6, "{frame:?}: {fd}");
        }
    }
}

#[test]
fn theta_r_is_fixed_by_l_theta_r_so_the_printed_eq_4_16_gives_the_same_law() {
    for theta in [0.0, 1e-12, 1e-6, 1e-3, 0.2, 1.0, 2.5, PI - 1e-9, PI] {
        let w = Vector3::new(-0.2, 0.9, 0.4).normalize() * theta;
        assert!((l_theta_r(&w) * w - w).amax() < 1e-14, "{theta}");
        assert!((l_theta_r_inverse(&w) * w - w).amax() < 1e-14, "{theta}");
    }
}

#[test]
fn l_theta_r_tends_to_the_identity_and_is_continuous_at_the_series_switch() {
    // theta -> 0: L = I + [w]x / 2 + O(theta^2), no 0/0.
    for theta in [0.0, 1e-300, 1e-12, 1e-8] {
        let w = Vector3::new(1.0, -2.0, 0.5).normalize() * theta;
        let (l, l_inv) = (l_theta_r(&w), l_theta_r_inverse(&w));
        assert!(l.iter().chain(l_inv.iter()).all(|x| x.is_finite()));
        assert!((l - Matrix3::identity()).amax() <= theta, "{theta}");
        assert!((l_inv - Matrix3::identity()).amax() <= theta, "{theta}");
    }
    // Either side of the series threshold (1e-3 rad) and across theta: a
    // relative step of 2e-9 moves L by |dL/dtheta| (< 1) times 2e-9 theta.
    let axis = Vector3::new(0.3, 0.4, -0.2).normalize();
    for t in [1e-3, 0.01, 0.5, 2.0] {
        let (a, b) = (axis * t * (1.0 - 1e-9), axis * t * (1.0 + 1e-9));
        let bound = 2e-9 * t + 1e-15;
        assert!((l_theta_r(&a) - l_theta_r(&b)).amax() < bound, "{t}");
        assert!(
            (l_theta_r_inverse(&a) - l_theta_r_inverse(&b)).amax() < bound,
            "{t}"
        );
    }
}

#[test]
fn at_theta_pi_everything_is_finite_and_the_law_turns_back() {
    for axis in [Vector3::z(), Vector3::x(), Vector3::new(1.0, 2.0, -0.5)] {
        let (c_t_o, c_star_t_o) = poses(PI, axis, Vector3::new(0.02, 0.0, -0.01));
        for frame in FRAMES {
            let error = PoseError::new(frame, &c_t_o, &c_star_t_o).expect("finite");
            assert!((error.rotation_rad() - PI).abs() < 1e-12);
            let (l, l_inv) = (
                interaction_matrix(&error),
                interaction_matrix_inverse(&error),
            );
            assert!(l.iter().chain(l_inv.iter()).all(|x| x.is_finite()));
            assert!((l * l_inv - Matrix6::identity()).amax() < 1e-12);
            // The rotation block is normal with eigenvalues 1 and
            // (pi/2)(cot(pi/2) +- i): singular values 1 and pi/2.
            let sv = l.fixed_view::<3, 3>(3, 3).into_owned().singular_values();
            assert!((sv.min() - 1.0).abs() < 1e-9 && (sv.max() - PI / 2.0).abs() < 1e-9);
            // omega = -lambda theta r turns the camera back by 1 deg.
            let twist = -0.5 * l_inv * error.e;
            let t = 1f64.to_radians() / (0.5 * PI);
            let after = error_after(frame, &c_t_o, &c_star_t_o, &twist, t);
            let theta_after = after.fixed_rows::<3>(3).norm();
            assert!(
                (theta_after - (PI - 1f64.to_radians())).abs() < 1e-9,
                "{theta_after}"
            );
        }
    }
}

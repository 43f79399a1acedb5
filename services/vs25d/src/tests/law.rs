//! The error of eq. 3.4, its interaction matrix L_2.5D (eqs. 3.6-3.11)
//! against central finite differences along camera twists, the depth
//! ratios of eqs. 3.17 / 3.18 (and their off-plane generalisation), and the
//! whole step's e_dot = -lambda e (eq. 3.12).

use common::geometry::theta_r_from_rotation;
use nalgebra::Vector6;

use super::*;
use crate::homography::MethodChoice;
use crate::law::{
    ReferencePoint, interaction_matrix, l_omega, parallax_depth_ratios, plane_depth_ratios,
};
use crate::plane::select_plane_triple;
use crate::servo::{ReferenceDepth, Vs25dConfig, Vs25dInput, vs25d_twist};

/// The true e of eq. 3.4 for reference point `p` (world) seen from the
/// current camera `w_t_c`, the desired one being `w_t_cs`; theta r of c*Rc.
fn true_error(w_t_cs: &Isometry3<f64>, w_t_c: &Isometry3<f64>, p: &Point3<f64>) -> Vector6<f64> {
    let (x, xs) = (w_t_c.inverse() * p, w_t_cs.inverse() * p);
    let c_star_r_c = (w_t_cs.inverse() * w_t_c).rotation;
    let tr = theta_r_from_rotation(c_star_r_c);
    Vector6::new(
        x.x / x.z - xs.x / xs.z,
        x.y / x.z - xs.y / xs.z,
        (x.z / xs.z).ln(),
        tr.x,
        tr.y,
        tr.z,
    )
}

/// The camera moved along the twist `xi` (current-camera coordinates) for `h`.
fn moved(w_t_c: &Isometry3<f64>, xi: &Vector6<f64>, h: f64) -> Isometry3<f64> {
    w_t_c
        * Isometry3::new(
            h * xi.fixed_rows::<3>(0).into_owned(),
            h * xi.fixed_rows::<3>(3).into_owned(),
        )
}

/// Central difference of the true e along `xi`.
fn error_rate(
    w_t_cs: &Isometry3<f64>,
    w_t_c: &Isometry3<f64>,
    p: &Point3<f64>,
    xi: &Vector6<f64>,
) -> Vector6<f64> {
    let h = 1e-5;
    (true_error(w_t_cs, &moved(w_t_c, xi, h), p) - true_error(w_t_cs, &moved(w_t_c, xi, -h), p))
        / (2.0 * h)
}

/// Random scenes plus large rotations (150 deg about the optical axis, 100
/// deg about a tilted axis) seen from the tea box.
fn poses() -> Vec<(Isometry3<f64>, Isometry3<f64>)> {
    let points = tea_box();
    let mut rng = rng(21);
    let mut out: Vec<_> = (0..20)
        .map(|_| random_pair(&mut rng, &points, 0.15, 1.5))
        .collect();
    let target = centroid(&points);
    let w_t_cs = look_at(target + Vector3::new(0.05, -0.1, 0.5), target, 0.3);
    for (axis, angle) in [
        (Vector3::z(), 150f64),
        (Vector3::new(0.3, -0.2, 1.0), 100.0),
    ] {
        let turn = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(axis),
            angle.to_radians(),
        );
        out.push((
            w_t_cs,
            w_t_cs * Isometry3::from_parts(Translation3::identity(), turn),
        ));
    }
    out
}

#[test]
fn the_interaction_matrix_matches_finite_differences_of_the_error() {
    let points = tea_box();
    for (k, (w_t_cs, w_t_c)) in poses().iter().enumerate() {
        for (j, p) in points.iter().enumerate().step_by(3) {
            let e = true_error(w_t_cs, w_t_c, p);
            let x = w_t_c.inverse() * p;
            let d_star = 0.47;
            let theta_r = e.fixed_rows::<3>(3).into_owned();
            let l = interaction_matrix(x.x / x.z, x.y / x.z, x.z / d_star, d_star, &theta_r);
            for axis in 0..6 {
                let xi = Vector6::ith(axis, 1.0);
                let fd = error_rate(w_t_cs, w_t_c, p, &xi);
                let analytic = l.column(axis).into_owned();
                let err = (fd - analytic).norm() / analytic.norm().max(1.0);
                assert!(
                    err < 1e-6,
                    "pose {k} point {j} twist {axis}: {err:e}\n{fd}{analytic}"
                );
            }
        }
    }
}

#[test]
fn l_omega_is_continuous_at_its_series_switch_and_fixes_theta_r() {
    let r = Vector3::new(0.3, -0.5, 0.8).normalize();
    // Below 1e-3 rad the series replaces (1 - (theta/2) cot(theta/2)) / theta^2.
    for theta in [0.999e-3, 1.001e-3, 0.02] {
        let half: f64 = 0.5 * theta;
        let c = (1.0 - half / half.tan()) / (theta * theta);
        let w = common::geometry::skew(&(r * theta));
        let closed = Matrix3::identity() + 0.5 * w + c * w * w;
        assert!(
            (l_omega(&(r * theta)) - closed).amax() < 1e-12,
            "theta {theta}"
        );
    }
    // L_omega theta r = theta r: the rotation block of eq. 3.15 is I.
    for theta in [1e-6, 0.5, 2.0, 3.1] {
        let tr = r * theta;
        assert!((l_omega(&tr) * tr - tr).amax() < 1e-12);
    }
}

#[test]
fn the_depth_ratios_are_those_of_the_scene() {
    let points = tea_box();
    let mut rng = rng(22);
    for trial in 0..40 {
        let (w_t_cs, w_t_c) = random_pair(&mut rng, &points, 0.15, 1.5);
        let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
        let plane = select_plane_triple(&cur, &des).expect("triple");
        let t = truth(&w_t_cs, &w_t_c, &points, plane);
        let solution = crate::decomposition::HomographyDecomposition {
            rotation: t.rotation,
            t_over_d: t.t_over_d(),
            normal: t.normal,
            scale: 1.0,
            normal_observable: true,
        };
        for j in 0..points.len() {
            let reference = ReferencePoint {
                current: cur[j],
                desired: des[j],
            };
            let (z, z_star) = (
                (w_t_c.inverse() * points[j]).z,
                (w_t_cs.inverse() * points[j]).z,
            );
            let depth = if plane.contains(&j) {
                plane_depth_ratios(&solution, &reference).expect("on pi")
            } else {
                parallax_depth_ratios(&solution, &reference, None).expect("off pi")
            };
            let what = format!("trial {trial} point {j}");
            assert!((depth.z_over_z_star - z / z_star).abs() < 1e-9, "{what}");
            assert!((depth.rho1 - z / t.d_star).abs() < 1e-9, "{what}");
            let beta = t.d_star / z_star - t.normal.dot(&crate::plane::homogeneous(des[j]));
            assert!((depth.parallax - beta).abs() < 1e-9, "{what}");
            // A remembered parallax gives the same.
            let again = parallax_depth_ratios(&solution, &reference, Some(beta)).expect("beta");
            assert!((again.z_over_z_star - z / z_star).abs() < 1e-9, "{what}");
        }
    }
}

#[test]
fn a_step_makes_the_true_error_decay_at_rate_lambda() {
    // e_dot = L v_c = -lambda e (eq. 3.12) on the TRUE error, for a
    // reference point on pi and one off it: estimation, decomposition,
    // error, L and the sign of the law all have to be right.
    let points = tea_box();
    let mut rng = rng(23);
    let lambda = 0.8;
    let mut off_plane_steps = 0;
    for trial in 0..40 {
        let (w_t_cs, w_t_c) = random_pair(&mut rng, &points, 0.15, 1.5);
        let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
        let plane = select_plane_triple(&cur, &des).expect("triple");
        let t = truth(&w_t_cs, &w_t_c, &points, plane);
        let off = (0..points.len())
            .find(|j| !plane.contains(j))
            .expect("off-plane point");
        for reference in [plane[1], off] {
            let mut config = Vs25dConfig::new(lambda, t.d_star, MethodChoice::VirtualParallax);
            config.min_parallax = 1e-3;
            let input = Vs25dInput {
                current: &cur,
                desired: &des,
                plane: Some(plane),
                reference,
                previous: None,
            };
            let out = vs25d_twist(&input, &config).expect("step");
            let what = format!("trial {trial} reference {reference}");
            let e = true_error(&w_t_cs, &w_t_c, &points[reference]);
            assert!((out.error - e).amax() < 1e-9, "{what}: e {}{e}", out.error);
            let rate = error_rate(&w_t_cs, &w_t_c, &points[reference], &out.twist);
            let err = (rate + lambda * e).norm() / e.norm();
            assert!(
                err < 1e-6,
                "{what}: e_dot {rate} vs -lambda e {}",
                -lambda * e
            );
            if reference == off {
                let depth = out.diagnostics.reference_depth;
                assert_eq!(depth, ReferenceDepth::ParallaxMeasured, "{what}");
                off_plane_steps += 1;
            }
        }
    }
    assert_eq!(off_plane_steps, 40);
}

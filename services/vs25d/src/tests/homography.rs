//! Appendix A on exact data: the estimated H is the Euclidean homography
//! R + (t/d*) n*^T of the chosen plane, by either method.

use super::*;
use crate::homography::{
    HomographyMethod, MethodChoice, estimate_auto, estimate_planar, estimate_virtual_parallax,
    transfer_rms,
};
use crate::linalg::svd3;
use crate::plane::{second_plane_triple, select_plane_triple};

/// H = R + (t/d*) n*^T to 1e-9, and the properties the law relies on:
/// sigma_2 = 1, det H = d / d*, (H m*)_3 = Z / Z* at the plane points.
fn assert_euclidean(
    h: &nalgebra::Matrix3<f64>,
    truth: &Truth,
    w_t_cs: &Isometry3<f64>,
    w_t_c: &Isometry3<f64>,
    points: &[Point3<f64>],
    plane: [usize; 3],
    what: &str,
) {
    let diff = max_abs_diff(h, &truth.h);
    assert!(
        diff < 1e-9,
        "{what}: |H - H_true| = {diff:e}\n{h}{}",
        truth.h
    );
    let (_, s, _) = svd3(h).expect("svd");
    assert!((s[1] - 1.0).abs() < 1e-9, "{what}: sigma_2 {}", s[1]);
    // d = distance of the plane from the current camera.
    let c_t_cs = w_t_c.inverse() * w_t_cs;
    let n_c = c_t_cs.rotation * truth.normal;
    let d = truth.d_star + n_c.dot(&c_t_cs.translation.vector);
    assert!(
        (h.determinant() - d / truth.d_star).abs() < 1e-9,
        "{what}: det H"
    );
    for i in plane {
        let z_star = (w_t_cs.inverse() * points[i]).z;
        let z = (w_t_c.inverse() * points[i]).z;
        let m_star = crate::plane::homogeneous(normalized(w_t_cs, &points[i..=i])[0]);
        let third = (h * m_star).z;
        assert!((third - z / z_star).abs() < 1e-9, "{what}: (H m*)_3");
    }
}

#[test]
fn the_virtual_parallax_recovers_the_euclidean_homography_of_the_chosen_plane() {
    let mut rng = rng(1);
    for (name, points) in [("conrod", conrod()), ("tea box", tea_box())] {
        for trial in 0..60 {
            let (w_t_cs, w_t_c) = random_pair(&mut rng, &points, 0.15, 1.5);
            let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
            let first = select_plane_triple(&cur, &des).expect("a triple");
            let second = second_plane_triple(&cur, &des, first).expect("a second triple");
            for plane in [first, second] {
                let h = estimate_virtual_parallax(&cur, &des, plane).expect("H");
                assert_eq!(h.method, HomographyMethod::VirtualParallax);
                let what = format!("{name} trial {trial} plane {plane:?}");
                let t = truth(&w_t_cs, &w_t_c, &points, plane);
                assert_euclidean(&h.matrix, &t, &w_t_cs, &w_t_c, &points, plane, &what);
                assert!(
                    h.null_space_ratio < 1e-6,
                    "{what}: ratio {}",
                    h.null_space_ratio
                );
            }
        }
    }
}

#[test]
fn the_virtual_parallax_works_with_the_minimum_of_eight_points() {
    let mut rng = rng(2);
    let points: Vec<_> = tea_box().into_iter().take(8).collect();
    for _ in 0..20 {
        let (w_t_cs, w_t_c) = random_pair(&mut rng, &points, 0.1, 0.5);
        let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
        let plane = select_plane_triple(&cur, &des).expect("a triple");
        let h = estimate_virtual_parallax(&cur, &des, plane).expect("H");
        let t = truth(&w_t_cs, &w_t_c, &points, plane);
        assert_euclidean(&h.matrix, &t, &w_t_cs, &w_t_c, &points, plane, "8 points");
    }
}

#[test]
fn the_planar_method_recovers_the_homography_of_a_planar_target() {
    let mut rng = rng(3);
    let points = planar_card();
    for trial in 0..60 {
        let (w_t_cs, w_t_c) = random_pair(&mut rng, &points, 0.15, 3.0);
        let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
        let h = estimate_planar(&cur, &des).expect("H");
        assert_eq!(h.method, HomographyMethod::Planar);
        // Any triple of the card spans its plane.
        let t = truth(&w_t_cs, &w_t_c, &points, [0, 1, 3]);
        let what = format!("card trial {trial}");
        assert_euclidean(&h.matrix, &t, &w_t_cs, &w_t_c, &points, [0, 1, 3], &what);
        assert!(transfer_rms(&h.matrix, &cur, &des) < 1e-12);
        // Four points suffice.
        let h4 = estimate_planar(&cur[..4], &des[..4]).expect("H of 4");
        assert!(max_abs_diff(&h4.matrix, &t.h) < 1e-9, "{what}: 4 points");
    }
}

#[test]
fn auto_takes_the_planar_fit_exactly_when_there_is_no_parallax() {
    let mut rng = rng(4);
    let tol = 1e-3;
    // A planar target: planar, whatever the motion.
    let card = planar_card();
    let (w_t_cs, w_t_c) = random_pair(&mut rng, &card, 0.15, 1.0);
    let (cur, des) = (normalized(&w_t_c, &card), normalized(&w_t_cs, &card));
    let plane = select_plane_triple(&cur, &des).expect("triple");
    let (h, rms) = estimate_auto(&cur, &des, plane, tol).expect("H");
    assert_eq!(h.method, HomographyMethod::Planar);
    assert!(rms < 1e-12);
    // A box seen after a translation: the parallax is measurable.
    let points = tea_box();
    let (w_t_cs, w_t_c) = random_pair(&mut rng, &points, 0.15, 1.0);
    let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
    let plane = select_plane_triple(&cur, &des).expect("triple");
    let (h, rms) = estimate_auto(&cur, &des, plane, tol).expect("H");
    assert_eq!(h.method, HomographyMethod::VirtualParallax, "rms {rms}");
    assert!(rms > tol);
    let t = truth(&w_t_cs, &w_t_c, &points, plane);
    assert!(max_abs_diff(&h.matrix, &t.h) < 1e-9);
    // The same box after a pure rotation (about the camera centre): every
    // plane's H is R; auto finds it, the virtual parallax cannot.
    let turned = Isometry3::from_parts(
        w_t_cs.translation,
        w_t_cs.rotation * UnitQuaternion::from_euler_angles(0.1, -0.05, 2.5),
    );
    let cur = normalized(&turned, &points);
    let (h, rms) = estimate_auto(&cur, &des, plane, tol).expect("H");
    assert_eq!(h.method, HomographyMethod::Planar);
    assert!(rms < 1e-12, "rms {rms}");
    let r = (turned.inverse() * w_t_cs).rotation.to_rotation_matrix();
    assert!(max_abs_diff(&h.matrix, r.matrix()) < 1e-9, "{}", h.matrix);
    assert!(estimate_virtual_parallax(&cur, &des, plane).is_err());
    // The tolerance is honoured: with none, a noisy planar fit is refused
    // (the virtual parallax is tried instead).
    let (cur, des) = (normalized(&w_t_c, &card), normalized(&w_t_cs, &card));
    let noisy: Vec<_> = cur
        .iter()
        .map(|p| [p[0] + sym(&mut rng, 1e-4), p[1]])
        .collect();
    let strict = estimate_auto(&noisy, &des, [0, 1, 2], 0.0).map(|(h, _)| h.method);
    assert_ne!(strict, Ok(HomographyMethod::Planar));
    assert_eq!(
        estimate_auto(&noisy, &des, [0, 1, 2], tol)
            .expect("H")
            .0
            .method,
        HomographyMethod::Planar
    );
    assert_eq!(MethodChoice::VirtualParallax.min_points(), 8);
    assert_eq!(MethodChoice::Auto.min_points(), 4);
}

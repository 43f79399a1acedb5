//! Eq. 5.13 on its own and the sweep lemma (steps 3-4 of the module doc)
//! checked against sampled kinematics.

use common::msg::Joints;
use nalgebra::Point3;
use rand::Rng;

use super::rng;
use super::scene::{conrod, lerp, moved};
use crate::dvc::{axis_distance_bounds_m, segment_passes};

#[test]
fn segment_test_fails_on_nan_and_on_equality() {
    assert!(segment_passes(0.3, 0.2, 0.2));
    assert!(!segment_passes(0.4, 0.2, 0.2), "equality is not enough");
    assert!(!segment_passes(0.0, 0.0, 0.5) && !segment_passes(0.0, 0.5, -1e-12));
    for (a, b, c) in [
        (f64::NAN, 1.0, 1.0),
        (0.1, f64::NAN, 1.0),
        (0.1, 1.0, f64::NAN),
    ] {
        assert!(!segment_passes(a, b, c));
    }
    let mut da = [0.3; 6];
    da[2] = f64::NAN;
    let (_, sweep) = axis_distance_bounds_m(&[0.1; 6], &da, &[0.3; 6]);
    assert!(sweep.is_nan(), "a NaN distance must not vanish into a min");
}

/// Step 3 of the module doc, checked by sampling: the sampled distance to
/// every joint axis stays below rho_j, and the camera-frame path length of
/// the point below the sweep. Distances and lengths come from the oracle's
/// own kinematics.
#[test]
fn axis_bounds_cover_the_sampled_motion() {
    let scene = conrod();
    let mut rng = rng(3);
    let mut tightest: f64 = 0.0;
    for case in 0..60 {
        let qa: Joints = std::array::from_fn(|j| scene.q_start[j] + rng.random_range(-1.0..1.0));
        let span = [0.01, 0.3, 1.5][case % 3];
        let mut qb: Joints = std::array::from_fn(|j| qa[j] + rng.random_range(-span..span));
        if case % 5 == 0 {
            qb = moved(&qa, 0, span); // one joint: the bound is exact
        }
        let p = Point3::new(
            rng.random_range(-0.8..0.8),
            rng.random_range(-0.8..0.8),
            rng.random_range(0.0..1.2),
        );
        let points = [p];
        let oracle = scene.oracle(&points);
        let axes = |q: &Joints| -> Joints {
            let frames = oracle.link_frames(q);
            std::array::from_fn(|j| {
                let o = frames[j].fixed_view::<3, 1>(0, 3).into_owned();
                let z = frames[j].fixed_view::<3, 1>(0, 2).into_owned();
                z.cross(&(p.coords - o)).norm()
            })
        };
        let dq: Joints = std::array::from_fn(|j| (qb[j] - qa[j]).abs());
        let (rho, sweep) = axis_distance_bounds_m(&dq, &axes(&qa), &axes(&qb));
        let check = scene.check(points.to_vec());
        let theirs = check.sweep_bounds_m(&qa, &qb).expect("finite")[0];
        assert!(
            (theirs - sweep).abs() <= 1e-12 * sweep.max(1.0),
            "{theirs} vs {sweep}"
        );
        let n = 2000;
        let mut length = 0.0;
        let mut prev = oracle.points_in_camera(&qa)[0];
        for i in 0..=n {
            let q = lerp(&qa, &qb, i as f64 / n as f64);
            let d = axes(&q);
            for (j, (d, rho)) in d.iter().zip(&rho).enumerate() {
                assert!(*d <= rho + 1e-12, "case {case} joint {j}: {d} > {rho}");
            }
            let now = oracle.points_in_camera(&q)[0];
            length += (now - prev).norm();
            prev = now;
        }
        assert!(
            length <= sweep + 1e-12,
            "case {case}: path {length} > sweep {sweep}"
        );
        if case % 5 == 0 {
            tightest = tightest.max(length / sweep);
        }
    }
    assert!(
        tightest > 0.999,
        "single-joint sweeps are exact: {tightest}"
    );
}

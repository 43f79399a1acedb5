//! DVC tests. Here: the frustum, input handling, the static and easy
//! cases; `sweep` checks the bound itself, `adversarial` and `random` judge
//! certificates against the dense-sampling oracle.

mod adversarial;
mod oracle;
mod random;
mod scene;
mod sweep;

use common::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Point3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::*;
use oracle::{Verdict, apply};
use scene::{conrod, moved};

pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

#[test]
fn conrod_start_is_a_visible_vertex() {
    let scene = conrod();
    let points = scene.conrod_points();
    assert!(scene.oracle(&points).inside(&scene.q_start));
    let margin = scene.check(points).margin(&scene.q_start).expect("finite");
    // The OBB spans ~100 x 80 px around a centred conrod: tens of mm to spare.
    assert!(margin.margin_m > 0.02, "{margin:?}");
}

#[test]
fn oracle_kinematics_match_the_arm_model() {
    let scene = conrod();
    let points = [Point3::new(0.3, -0.2, 0.4)];
    let oracle = scene.oracle(&points);
    let mut rng = rng(1);
    for _ in 0..200 {
        let q: Joints = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let ours = oracle.camera_pose(&q);
        let theirs = scene.arm.camera_pose(&q, &scene.e_t_c).to_homogeneous();
        assert!((ours - theirs).amax() < 1e-12, "{q:?}");
        let p_c = oracle.points_in_camera(&q)[0];
        assert!((apply(&ours, &p_c) - points[0]).norm() < 1e-12);
    }
}

fn skewed() -> CameraIntrinsics {
    CameraIntrinsics {
        skew_rad: 80f64.to_radians(),
        kv_px_per_m: 2.0e5,
        u0_px: 500.0,
        ..CameraIntrinsics::thesis_xc_hr70()
    }
}

#[test]
fn frustum_planes_are_the_pixel_roi() {
    let mut rng = rng(2);
    let mut agreed = [0usize; 2];
    for camera in [CameraIntrinsics::thesis_xc_hr70(), skewed()] {
        for _ in 0..200 {
            let u = [
                rng.random_range(-50.0..600.0),
                rng.random_range(650.0..1100.0),
            ];
            let v = [
                rng.random_range(-50.0..400.0),
                rng.random_range(420.0..800.0),
            ];
            let roi = Roi {
                u_min_px: u[0],
                u_max_px: u[1],
                v_min_px: v[0],
                v_max_px: v[1],
            };
            let z_min_m = rng.random_range(0.001..0.3);
            let frustum = Frustum::new(&camera, &roi, z_min_m).expect("valid");
            for plane in FrustumPlane::ALL {
                let (n, _) = frustum.plane(plane);
                assert!((n.norm() - 1.0).abs() < 1e-14);
            }
            for _ in 0..50 {
                // Spread about the field of view, so both answers are common.
                let z: f64 = rng.random_range(-0.3..2.0);
                let spread = 0.8 * z.abs() + 0.05;
                let p = Point3::new(
                    rng.random_range(-spread..spread),
                    rng.random_range(-spread..spread),
                    z,
                );
                let s = frustum.signed_distances_m(&p);
                let by_planes = s.iter().all(|&d| d >= 0.0);
                let by_pixels =
                    z >= z_min_m && camera.project(&p).is_some_and(|uv| roi.contains(uv));
                if s.iter().all(|d| d.abs() > 1e-9) {
                    assert_eq!(by_planes, by_pixels, "{p} {roi:?} {s:?}");
                    agreed[usize::from(by_pixels)] += 1;
                }
                // The foot on a side plane projects onto that ROI edge.
                for (k, edge) in [(0, roi.u_min_px), (1, roi.u_max_px)] {
                    let (n, _) = frustum.plane(FrustumPlane::ALL[k]);
                    let foot = p - n * s[k];
                    if let Some(uv) = camera.project(&foot).filter(|_| foot.z > 0.01) {
                        assert!((uv[0] - edge).abs() < 1e-6, "{uv:?} vs u = {edge}");
                    }
                }
                for (k, edge) in [(2, roi.v_min_px), (3, roi.v_max_px)] {
                    let (n, _) = frustum.plane(FrustumPlane::ALL[k]);
                    let foot = p - n * s[k];
                    if let Some(uv) = camera.project(&foot).filter(|_| foot.z > 0.01) {
                        assert!((uv[1] - edge).abs() < 1e-6, "{uv:?} vs v = {edge}");
                    }
                }
                assert!((s[4] - (z - z_min_m)).abs() < 1e-15);
            }
        }
    }
    // Both answers occur often enough for the agreement to mean something.
    assert!(agreed[0] > 1000 && agreed[1] > 1000, "{agreed:?}");
}

#[test]
fn invalid_input_is_an_error_not_a_panic() {
    let scene = conrod();
    let camera = scene.camera;
    let roi = scene.roi;
    let bad_rois = [
        Roi {
            u_min_px: 600.0,
            u_max_px: 500.0,
            ..roi
        },
        Roi {
            v_max_px: f64::NAN,
            ..roi
        },
        Roi {
            u_min_px: f64::NEG_INFINITY,
            ..roi
        },
    ];
    for bad in bad_rois {
        assert!(matches!(
            Frustum::new(&camera, &bad, 0.05),
            Err(DvcError::InvalidRoi { .. })
        ));
    }
    for z in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let e = Frustum::new(&camera, &roi, z);
        assert!(matches!(e, Err(DvcError::InvalidNearPlane { .. })), "{z}");
    }
    let bad_camera = CameraIntrinsics {
        focal_m: f64::NAN,
        ..camera
    };
    assert!(matches!(
        Frustum::new(&bad_camera, &roi, 0.05),
        Err(DvcError::Camera(_))
    ));

    let new = |points: Vec<Point3<f64>>, e_t_c: Isometry3<f64>, config: DvcConfig| {
        DvcCheck::new(scene.arm.clone(), e_t_c, scene.frustum(), points, config)
    };
    let ok = DvcConfig::default();
    let good = scene.conrod_points();
    assert_eq!(new(vec![], scene.e_t_c, ok), Err(DvcError::NoPoints));
    let nan_point = vec![Point3::new(0.1, f64::NAN, 0.2)];
    assert!(matches!(
        new(nan_point, scene.e_t_c, ok),
        Err(DvcError::NonFinitePoint { index: 0, .. })
    ));
    let mut nan_pose = scene.e_t_c;
    nan_pose.translation.vector.x = f64::INFINITY;
    assert_eq!(
        new(good.clone(), nan_pose, ok),
        Err(DvcError::NonFiniteCameraPose)
    );
    let deep = DvcConfig {
        max_depth: MAX_BISECTION_DEPTH + 1,
        ..ok
    };
    assert!(matches!(
        new(good.clone(), scene.e_t_c, deep),
        Err(DvcError::DepthTooLarge { .. })
    ));
    let tol = DvcConfig {
        tolerance_m: -1e-9,
        ..ok
    };
    assert!(matches!(
        new(good.clone(), scene.e_t_c, tol),
        Err(DvcError::InvalidTolerance { .. })
    ));

    let check = new(good, scene.e_t_c, ok).expect("valid");
    let q = scene.q_start;
    let mut bad = q;
    bad[3] = f64::NAN;
    let e = check.certify_segment(&q, &bad);
    assert!(matches!(
        e,
        Err(DvcError::NonFiniteJoints {
            which: SegmentEnd::B,
            joint: 3,
            ..
        })
    ));
    assert!(check.certify_segment(&bad, &q).is_err());
    assert!(check.margin(&bad).is_err() && check.sweep_bounds_m(&q, &bad).is_err());
    let (mut huge_a, mut huge_b) = (q, q);
    huge_a[0] = -1.5e308;
    huge_b[0] = 1.5e308;
    assert!(
        check.certify_segment(&huge_a, &huge_b).is_err(),
        "qb - qa overflows"
    );
    // Finite but absurd: refused, not certified, and without a panic.
    huge_b[0] = 1e300;
    let r = check.certify_segment(&q, &huge_b).expect("finite input");
    assert!(!r.is_certified(), "{r:?}");
}

#[test]
fn degenerate_segment_is_the_static_test() {
    let scene = conrod();
    let q = scene.q_start;
    let check = scene.check(scene.conrod_points());
    let r = check.certify_segment(&q, &q).expect("finite");
    assert!(r.is_certified() && r.pieces == 1, "{r:?}");
    let margin = check.margin(&q).expect("finite").margin_m;
    assert_eq!(r.min_margin_m, margin);
    let DvcOutcome::Certified {
        guaranteed_margin_m,
    } = r.outcome
    else {
        unreachable!()
    };
    assert!((guaranteed_margin_m - (margin - check.config().tolerance_m)).abs() < 1e-15);
    // One point behind the camera: the ends themselves fail.
    let mut points = scene.conrod_points();
    points.push(scene.arm.camera_pose(&q, &scene.e_t_c) * Point3::new(0.0, 0.0, -0.2));
    let r = scene
        .check(points.clone())
        .certify_segment(&q, &q)
        .expect("finite");
    let expected = DvcOutcome::EndpointOutside {
        which: SegmentEnd::A,
        point: points.len() - 1,
        plane: FrustumPlane::Near,
    };
    assert_eq!(r.outcome, expected);
    assert!(r.min_margin_m < -0.2);
}

#[test]
fn easy_short_segment_is_certified_without_bisection() {
    let scene = conrod();
    let points = scene.conrod_points();
    let check = scene.check(points.clone());
    let qa = scene.q_start;
    for signs in [[1.0; 6], [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]] {
        let qb: Joints = std::array::from_fn(|j| qa[j] + 0.01 * signs[j]);
        let r = check.certify_segment(&qa, &qb).expect("finite");
        assert!(r.is_certified() && r.pieces == 1, "{r:?}");
        assert!(matches!(
            scene.oracle(&points).judge(&qa, &qb),
            Verdict::Inside { .. }
        ));
    }
}

#[test]
fn depth_zero_is_the_plain_test_and_bisection_recovers() {
    let scene = conrod();
    let points = scene.conrod_points();
    let (qa, qb) = (scene.q_start, moved(&scene.q_start, 5, 1.6));
    assert!(matches!(
        scene.oracle(&points).judge(&qa, &qb),
        Verdict::Inside { .. }
    ));
    let plain = scene.check_with(
        points.clone(),
        DvcConfig {
            max_depth: 0,
            ..DvcConfig::default()
        },
    );
    let r = plain.certify_segment(&qa, &qb).expect("finite");
    assert_eq!(
        (r.outcome, r.pieces),
        (
            DvcOutcome::NotCertified {
                first_uncertified_t: 0.0
            },
            1
        )
    );
    let r = scene
        .check(points)
        .certify_segment(&qa, &qb)
        .expect("finite");
    assert!(r.is_certified() && r.pieces > 1, "{r:?}");
    let DvcOutcome::Certified {
        guaranteed_margin_m,
    } = r.outcome
    else {
        unreachable!()
    };
    assert!(0.0 < guaranteed_margin_m && guaranteed_margin_m <= r.min_margin_m);
}

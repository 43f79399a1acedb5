//! Segments built to trap the DVC, judged by the dense-sampling oracle:
//! grazing an ROI border at mid-segment, rotation about the (near) optical
//! axis, points at the apex, the wrist singularity and very long segments.

use common::msg::Joints;
use nalgebra::{Point3, Vector6};
use rand::Rng;

use super::oracle::{Verdict, assert_sound};
use super::scene::{Scene, conrod, lerp, moved};
use super::{FrustumPlane, rng};
use crate::dvc::{DvcOutcome, Roi};

/// The coordinate a border bounds (u for UMin/UMax, v for VMin/VMax), its
/// value, and which way is outside.
fn border(roi: &Roi, plane: FrustumPlane) -> (usize, f64, f64) {
    match plane {
        FrustumPlane::UMin => (0, roi.u_min_px, -1.0),
        FrustumPlane::UMax => (0, roi.u_max_px, 1.0),
        FrustumPlane::VMin => (1, roi.v_min_px, -1.0),
        FrustumPlane::VMax => (1, roi.v_max_px, 1.0),
        FrustumPlane::Near => unreachable!("not an image border"),
    }
}

/// A point that, at mid-segment, sits `outside_px` beyond `plane`'s border
/// (negative: inside) where its image path runs tangent to the border, so
/// it only grazes it; `None` if the path has no tangent point there.
fn grazing_point(
    scene: &Scene,
    qa: &Joints,
    qb: &Joints,
    plane: FrustumPlane,
    outside_px: f64,
) -> Option<Point3<f64>> {
    let (axis, edge, out) = border(&scene.roi, plane);
    let along = 1 - axis;
    let range = if along == 0 {
        (scene.roi.u_min_px, scene.roi.u_max_px)
    } else {
        (scene.roi.v_min_px, scene.roi.v_max_px)
    };
    let mid = lerp(qa, qb, 0.5);
    let place = |w: f64| {
        let mut uv = [0.0; 2];
        uv[axis] = edge + out * outside_px;
        uv[along] = w;
        scene.point_at_pixel(&mid, uv, 0.4)
    };
    // The image velocity across the border at mid-segment, by central
    // differences; its zero is the tangent point.
    let across = |w: f64| {
        let p = place(w);
        let at = |t: f64| {
            let p_c = scene
                .arm
                .camera_pose(&lerp(qa, qb, t), &scene.e_t_c)
                .inverse()
                * p;
            scene.camera.project(&p_c).map_or(f64::NAN, |uv| uv[axis])
        };
        at(0.5 + 1e-4) - at(0.5 - 1e-4)
    };
    let steps = 200;
    let ws: Vec<f64> = (0..=steps)
        .map(|i| range.0 + 2.0 + (range.1 - range.0 - 4.0) * i as f64 / steps as f64)
        .collect();
    let (mut lo, mut hi) = ws
        .windows(2)
        .map(|w| (w[0], w[1]))
        .find(|&(a, b)| across(a) * across(b) <= 0.0)?;
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if across(lo) * across(m) <= 0.0 {
            hi = m;
        } else {
            lo = m;
        }
    }
    Some(place(0.5 * (lo + hi)))
}

#[test]
fn grazing_a_border_at_mid_segment_is_never_certified() {
    let scene = conrod();
    let q = scene.q_start;
    let mut built = 0;
    let mut certified_inside_grazes = 0;
    let sides = [
        FrustumPlane::UMin,
        FrustumPlane::UMax,
        FrustumPlane::VMin,
        FrustumPlane::VMax,
    ];
    // q6 turns the image about a centre near its top right (the camera sits
    // off the flange axis); q1 about a far one, so its arcs barely bend.
    let segments = [
        (5, 0.02),
        (5, 0.05),
        (5, 0.15),
        (5, 0.3),
        (5, 0.8),
        (0, 0.02),
        (0, 0.05),
        (0, 0.1),
    ];
    for (joint, half_rad) in segments {
        let (qa, qb) = (moved(&q, joint, -half_rad), moved(&q, joint, half_rad));
        for plane in sides {
            let Some(out) = grazing_point(&scene, &qa, &qb, plane, 0.05) else {
                continue;
            };
            let points = [out];
            let oracle = scene.oracle(&points);
            // Only grazes count: inside at both ends, just outside at mid.
            if !(oracle.inside(&qa) && oracle.inside(&qb)) {
                continue;
            }
            built += 1;
            assert!(!oracle.inside(&lerp(&qa, &qb, 0.5)));
            let what = format!("graze joint {joint} +-{half_rad} {plane:?}");
            let r = scene
                .check(points.to_vec())
                .certify_segment(&qa, &qb)
                .expect("finite");
            let judged = assert_sound(&oracle, &qa, &qb, &r, &what);
            assert!(matches!(judged.verdict, Verdict::Leaves { .. }) && !judged.certified);
            // The same graze 0.05 px inside: whatever the DVC says must hold.
            let inside = grazing_point(&scene, &qa, &qb, plane, -0.05).expect("as above");
            let points = [inside];
            let r = scene
                .check(points.to_vec())
                .certify_segment(&qa, &qb)
                .expect("finite");
            let judged = assert_sound(&scene.oracle(&points), &qa, &qb, &r, &what);
            certified_inside_grazes += usize::from(judged.certified);
        }
    }
    eprintln!("grazes built: {built}, inside grazes certified: {certified_inside_grazes}");
    assert!(built >= 12, "too few tangent grazes constructed: {built}");
}

/// Points near the four ROI corners at q_start, depth 0.4 m.
fn corner_points(scene: &Scene, inset_px: f64) -> Vec<Point3<f64>> {
    let r = &scene.roi;
    let (u, v) = (
        [r.u_min_px + inset_px, r.u_max_px - inset_px],
        [r.v_min_px + inset_px, r.v_max_px - inset_px],
    );
    [[u[0], v[0]], [u[1], v[0]], [u[1], v[1]], [u[0], v[1]]]
        .map(|uv| scene.point_at_pixel(&scene.q_start, uv, 0.4))
        .to_vec()
}

#[test]
fn rotation_about_the_optical_axis_carries_corners_out() {
    let scene = conrod();
    let q = scene.q_start;
    let points = corner_points(&scene, 6.0);
    let oracle = scene.oracle(&points);
    let check = scene.check(points.clone());
    // A corner ~640 px from the centre moves ~1.3 px: stays in, certified.
    let qb = moved(&q, 5, 0.002);
    let r = check.certify_segment(&q, &qb).expect("finite");
    let judged = assert_sound(&oracle, &q, &qb, &r, "q6 by 0.002");
    assert!(judged.certified, "{r:?}");
    let tau = std::f64::consts::TAU;
    for delta in [0.02, 0.05, 0.3, 1.0, 3.0, -0.02, -tau] {
        let qb = moved(&q, 5, delta);
        let r = check.certify_segment(&q, &qb).expect("finite");
        let judged = assert_sound(&oracle, &q, &qb, &r, &format!("q6 by {delta}"));
        assert!(
            matches!(judged.verdict, Verdict::Leaves { .. }) && !judged.certified,
            "{delta}: {r:?}"
        );
    }
    // A full turn comes back to the start: both ends inside, the corners out
    // in between. The DVC must find the exit or give up, never certify.
    let qb = moved(&q, 5, tau);
    let r = check.certify_segment(&q, &qb).expect("finite");
    assert_sound(&oracle, &q, &qb, &r, "full q6 turn");
    assert!(!matches!(
        r.outcome,
        DvcOutcome::Certified { .. } | DvcOutcome::EndpointOutside { .. }
    ));
    // A half turn: a point 25 px above the ROI at mid-segment, straight
    // above the image's centre of rotation, is back inside a quarter turn
    // either way.
    let half = std::f64::consts::FRAC_PI_2;
    let (qa, qb) = (moved(&q, 5, -half), moved(&q, 5, half));
    let above = grazing_point(&scene, &qa, &qb, FrustumPlane::VMin, 25.0).expect("tangent");
    let out = [above];
    let oracle = scene.oracle(&out);
    assert!(
        oracle.inside(&qa) && oracle.inside(&qb),
        "ends must be inside"
    );
    let r = scene
        .check(out.to_vec())
        .certify_segment(&qa, &qb)
        .expect("finite");
    let judged = assert_sound(&oracle, &qa, &qb, &r, "half q6 turn");
    assert!(matches!(judged.verdict, Verdict::Leaves { .. }) && !judged.certified);
}

#[test]
fn points_at_the_apex_and_the_near_plane() {
    let mut scene = conrod();
    scene.z_min_m = 0.02;
    let q = scene.q_start;
    // Straight toward a point on the optical axis until it is 1 cm away.
    let on_axis = [scene.point_at_pixel(&q, [512.0, 384.0], 0.04)];
    let j = scene.arm.jacobian_camera(&q, &scene.e_t_c);
    let dq = j.try_inverse().expect("regular at the start")
        * Vector6::new(0.0, 0.0, 0.03, 0.0, 0.0, 0.0);
    let qb: Joints = std::array::from_fn(|i| q[i] + dq[i]);
    let r = scene
        .check(on_axis.to_vec())
        .certify_segment(&q, &qb)
        .expect("finite");
    assert_sound(&scene.oracle(&on_axis), &q, &qb, &r, "toward the apex");
    assert!(
        matches!(
            r.outcome,
            DvcOutcome::EndpointOutside {
                plane: FrustumPlane::Near,
                ..
            }
        ),
        "{r:?}"
    );
    // Random points 1-6 cm away with random short segments.
    let mut rng = rng(11);
    let (mut certified, mut left) = (0, 0);
    for case in 0..60 {
        let points = scene.random_points_in_view(&mut rng, &q, 3, 2.0, 0.021..0.06);
        let span = [0.002, 0.01, 0.04][case % 3];
        let qb: Joints = std::array::from_fn(|i| q[i] + rng.random_range(-span..span));
        let r = scene
            .check(points.clone())
            .certify_segment(&q, &qb)
            .expect("finite");
        let judged = assert_sound(
            &scene.oracle(&points),
            &q,
            &qb,
            &r,
            &format!("apex case {case}"),
        );
        certified += usize::from(judged.certified);
        left += usize::from(matches!(judged.verdict, Verdict::Leaves { .. }));
    }
    eprintln!("apex: {certified} of 60 certified, {left} leave");
    assert!(
        certified >= 5 && left >= 5,
        "both kinds must occur: {certified} {left}"
    );
}

#[test]
fn segments_at_the_wrist_singularity() {
    let scene = conrod();
    let mut rng = rng(12);
    let (mut certified, mut cases, mut refused_inside) = (0, 0, 0);
    for q5 in [0.0, 1e-9, -1e-6, 0.01] {
        let q = {
            let mut q = scene.q_start;
            q[4] = q5;
            q
        };
        let points = scene.random_points_in_view(&mut rng, &q, 8, 5.0, 0.2..0.7);
        let oracle = scene.oracle(&points);
        let check = scene.check(points.clone());
        let mut segments = vec![];
        // q4 and q6 turning against each other: at q5 = 0 the camera stands still.
        for d in [0.05, 0.3, 1.2] {
            let mut qb = moved(&q, 3, d);
            qb[5] -= d;
            segments.push((q, qb));
        }
        // Through the singularity, and random wrist motions around it.
        segments.push((moved(&q, 4, -0.05), moved(&q, 4, 0.05)));
        for _ in 0..6 {
            let qb: Joints = std::array::from_fn(|i| {
                let span = if i >= 3 { 0.4 } else { 0.02 };
                q[i] + rng.random_range(-span..span)
            });
            segments.push((q, qb));
        }
        for (i, (qa, qb)) in segments.into_iter().enumerate() {
            let r = check.certify_segment(&qa, &qb).expect("finite");
            let judged = assert_sound(&oracle, &qa, &qb, &r, &format!("wrist q5 = {q5}"));
            if q5 == 0.0 && i < 3 {
                // The camera stands still: bisection must get there.
                assert!(
                    judged.certified,
                    "static camera, q4 = -q6 by step {i}: {r:?}"
                );
            }
            certified += usize::from(judged.certified);
            cases += 1;
            let inside = matches!(judged.verdict, Verdict::Inside { .. });
            refused_inside += usize::from(inside && !judged.certified);
        }
    }
    eprintln!(
        "wrist singularity: {certified} of {cases} certified, {refused_inside} refused though inside"
    );
    assert!(certified > 0);
}

#[test]
fn very_long_segments_are_refused_or_bisected() {
    let scene = conrod();
    let mut rng = rng(13);
    let tau = std::f64::consts::TAU;
    let mut left_and_refused = 0;
    for case in 0..24 {
        let qa: Joints = if case == 0 {
            scene.q_start
        } else {
            std::array::from_fn(|i| {
                let l = scene.arm.limits();
                rng.random_range(l.q_min_rad[i]..l.q_max_rad[i])
            })
        };
        let points = scene.random_points_in_view(&mut rng, &qa, 6, 5.0, 0.2..0.8);
        let oracle = scene.oracle(&points);
        let check = scene.check(points.clone());
        // Same camera pose at both ends: full joint turns and the wrist flip.
        let mut flip = qa;
        flip[3] += std::f64::consts::PI;
        flip[4] = -flip[4];
        flip[5] += std::f64::consts::PI;
        let mut ends = vec![
            flip,
            moved(&qa, 0, tau),
            moved(&qa, 3, -tau),
            moved(&qa, 5, tau),
        ];
        ends.push(std::array::from_fn(|i| qa[i] + rng.random_range(-3.0..3.0)));
        for qb in ends {
            let r = check.certify_segment(&qa, &qb).expect("finite");
            let judged = assert_sound(&oracle, &qa, &qb, &r, &format!("long case {case}"));
            assert!(r.pieces < 1 << (check.config().max_depth + 1));
            if matches!(judged.verdict, Verdict::Leaves { .. }) {
                left_and_refused += 1;
            }
        }
    }
    // The start to the pre-grasp view of conrod.toml's [teach].
    let teach = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];
    let points = scene.conrod_points();
    let r = scene
        .check(points.clone())
        .certify_segment(&scene.q_start, &teach)
        .expect("finite");
    assert_sound(
        &scene.oracle(&points),
        &scene.q_start,
        &teach,
        &r,
        "start to teach",
    );
    eprintln!(
        "long segments that leave (all refused): {left_and_refused} of 120; start->teach {:?}",
        r.outcome
    );
    assert!(left_and_refused >= 60, "{left_and_refused}");
}

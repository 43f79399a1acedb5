//! The per-part travel bound (`prm::sweep`) against dense sampling: of the
//! hull points' path lengths directly, and of the certificate against the
//! clearance oracle. Also measures how many oracle-free segments each bound
//! certifies.

use common::msg::Joints;
use nalgebra::Point3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::super::SweepBound;
use super::super::sweep::{SegmentCertifier, part_travel_bound_m};
use super::oracle::Oracle;
use super::{env_count, model_with_bar, task_region};

fn random_segment(rng: &mut StdRng, max_step_rad: f64) -> (Joints, Joints) {
    let region = task_region();
    let qa: Joints =
        std::array::from_fn(|j| rng.random_range(region.lower_rad[j]..=region.upper_rad[j]));
    let qb: Joints = std::array::from_fn(|j| qa[j] + rng.random_range(-1.0..=1.0) * max_step_rad);
    (qa, qb)
}

#[test]
fn travel_bound_holds_for_every_hull_point() {
    let model = model_with_bar();
    let certifier = SegmentCertifier::new(model.clone(), SweepBound::PerPartSegment, 0);
    let arm = model.arm();
    let mut rng = StdRng::seed_from_u64(11);
    let dense = 200;
    let mut tightest: f64 = 0.0;
    for _ in 0..env_count("PRM_TEST_SEGMENTS", 60) {
        let (qa, qb) = random_segment(&mut rng, 1.5);
        let (a, b) = (certifier.sample(&qa), certifier.sample(&qb));
        let dq: Joints = std::array::from_fn(|j| (qb[j] - qa[j]).abs());
        for (pi, part) in model.parts().iter().enumerate() {
            let bound_m = part_travel_bound_m(
                &dq,
                &model.radius_bounds(),
                part.frame,
                &a.part_axis_m[pi],
                &b.part_axis_m[pi],
            );
            let mut lengths_m = vec![0.0; part.hull_points_m.len()];
            let mut previous: Option<Vec<Point3<f64>>> = None;
            for i in 0..=dense {
                let t = i as f64 / dense as f64;
                let q: Joints = std::array::from_fn(|j| qa[j] + t * (qb[j] - qa[j]));
                let frame = arm.link_frames(&q)[part.frame];
                let now: Vec<Point3<f64>> = part.hull_points_m.iter().map(|p| frame * p).collect();
                if let Some(before) = &previous {
                    for (k, (x, y)) in before.iter().zip(&now).enumerate() {
                        lengths_m[k] += (y - x).norm();
                    }
                }
                previous = Some(now);
            }
            let longest = lengths_m.iter().copied().fold(0.0, f64::max);
            assert!(
                longest <= bound_m + 1e-9,
                "part {}: path {longest} m > bound {bound_m} m",
                part.name
            );
            if bound_m > 0.0 {
                tightest = tightest.max(longest / bound_m);
            }
        }
    }
    // A bound far above every path would pass vacuously.
    assert!(tightest > 0.5, "largest path / bound ratio {tightest}");
}

#[test]
fn per_part_certificates_are_sound_and_include_eq_6_43() {
    let model = model_with_bar();
    let oracle = Oracle::new(&model);
    let radius = SegmentCertifier::new(model.clone(), SweepBound::RadiusBounds, 0);
    let per_part = SegmentCertifier::new(model.clone(), SweepBound::PerPartSegment, 0);
    let mut rng = StdRng::seed_from_u64(12);
    let (mut free, mut by_radius, mut by_part) = (0, 0, 0);
    let dense = env_count("PRM_TEST_DENSE", 64);
    for _ in 0..env_count("PRM_TEST_SEGMENTS", 300) {
        let (qa, qb) = random_segment(&mut rng, 0.4);
        let r = radius.certify(&qa, &qb).certified;
        let p = per_part.certify(&qa, &qb).certified;
        assert!(!r || p, "eq. 6.43 passes but the per-part test fails");
        if p {
            oracle.assert_segment_free(&qa, &qb, dense);
        }
        if oracle.segment_violation(&qa, &qb, dense).is_none() {
            free += 1;
            by_radius += usize::from(r);
            by_part += usize::from(p);
        }
    }
    println!("oracle-free {free}: eq. 6.43 certifies {by_radius}, per-part {by_part}");
    assert!(by_part > by_radius, "{by_part} <= {by_radius}");
}

/// The one-ended box certificate of the goal box (eq. 6.60 with the per-part
/// bound): every certified box keeps the margin at its 64 corners and at
/// random interior points by the oracle, and it certifies at least every box
/// the r_j test does (and more of them).
#[test]
fn per_part_boxes_keep_the_margin_and_include_the_radius_test() {
    let model = model_with_bar();
    let oracle = Oracle::new(&model);
    let certifier = SegmentCertifier::new(model.clone(), SweepBound::PerPartSegment, 0);
    let radii = model.radius_bounds();
    let mut rng = StdRng::seed_from_u64(61);
    let (mut by_radius, mut by_part) = (0, 0);
    for _ in 0..env_count("PRM_TEST_BOXES", 300) {
        let (q, _) = random_segment(&mut rng, 0.0);
        let scale = 10f64.powf(rng.random_range(-3.0..-0.7));
        let reach: Joints = std::array::from_fn(|_| scale * rng.random_range(0.0..=1.0));
        let centre = certifier.sample(&q);
        let sweep: f64 = (0..6).map(|j| radii[j] * reach[j]).sum();
        let radius_ok = centre.usable_m > 0.0 && sweep < centre.usable_m;
        let part_ok = certifier.box_passes(&centre, &reach);
        assert!(
            !radius_ok || part_ok,
            "the r_j test certifies a box the per-part test refuses at {q:?}"
        );
        by_radius += usize::from(radius_ok);
        by_part += usize::from(part_ok);
        if !part_ok {
            continue;
        }
        for c in 0..64 {
            let corner: Joints = std::array::from_fn(|j| {
                q[j] + if c & (1 << j) == 0 {
                    -reach[j]
                } else {
                    reach[j]
                }
            });
            oracle.assert_free(&corner);
        }
        for _ in 0..32 {
            let inside: Joints =
                std::array::from_fn(|j| q[j] + reach[j] * rng.random_range(-1.0..=1.0));
            oracle.assert_free(&inside);
        }
    }
    eprintln!("goal boxes certified: {by_radius} by r_j, {by_part} by the per-part bound");
    assert!(by_part > by_radius, "{by_part} <= {by_radius}");
}

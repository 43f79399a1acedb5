//! Random segments judged by the dense-sampling oracle: soundness asserted,
//! conservatism (segments the oracle finds inside that the DVC does not
//! certify) reported. `DVC_SEGMENTS=5000` for a full run.

use common::msg::Joints;
use rand::Rng;

use super::oracle::{Verdict, assert_sound};
use super::rng;
use super::scene::conrod;
use crate::dvc::DvcConfig;

fn segment_count() -> usize {
    std::env::var("DVC_SEGMENTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(400)
}

#[derive(Debug, Default)]
struct Tally {
    segments: usize,
    certified: usize,
    oracle_inside: usize,
    oracle_leaves: usize,
    unresolved: usize,
    /// Oracle inside, DVC not certified: the conservatism.
    refused_inside: usize,
    /// Oracle inside, the plain eq. 5.13 test (no bisection) fails.
    plain_refused_inside: usize,
    pieces: usize,
}

#[test]
fn random_segments_are_never_certified_unsoundly() {
    let scene = conrod();
    let conrod_points = scene.conrod_points();
    let limits = *scene.arm.limits();
    let mut rng = rng(21);
    let mut tally = Tally::default();
    let n = segment_count();
    for case in 0..n {
        // Even cases: the conrod from around the start; odd: random points
        // in view of a random configuration anywhere in the limits.
        let (qa, points): (Joints, _) = if case % 2 == 0 {
            let qa = std::array::from_fn(|j| scene.q_start[j] + rng.random_range(-0.15..0.15));
            (qa, conrod_points.clone())
        } else {
            let qa =
                std::array::from_fn(|j| rng.random_range(limits.q_min_rad[j]..limits.q_max_rad[j]));
            let points = scene.random_points_in_view(&mut rng, &qa, 8, 3.0, 0.1..1.0);
            (qa, points)
        };
        // Step sizes log-uniform over 0.003..0.6 rad (Euclidean).
        let step = 10f64.powf(rng.random_range(-2.5..-0.2));
        let dir: Joints = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
        let qb: Joints = std::array::from_fn(|j| qa[j] + step * dir[j] / norm);
        let check = scene.check(points.clone());
        let plain = scene.check_with(
            points.clone(),
            DvcConfig {
                max_depth: 0,
                ..DvcConfig::default()
            },
        );
        let oracle = scene.oracle(&points);
        let r = check.certify_segment(&qa, &qb).expect("finite");
        let judged = assert_sound(&oracle, &qa, &qb, &r, &format!("random case {case}"));
        tally.segments += 1;
        tally.pieces += r.pieces;
        tally.certified += usize::from(judged.certified);
        match judged.verdict {
            Verdict::Inside { .. } => {
                tally.oracle_inside += 1;
                tally.refused_inside += usize::from(!judged.certified);
                let p = plain.certify_segment(&qa, &qb).expect("finite");
                tally.plain_refused_inside += usize::from(!p.is_certified());
            }
            Verdict::Leaves { .. } => tally.oracle_leaves += 1,
            Verdict::Unresolved { .. } => tally.unresolved += 1,
        }
    }
    let inside = tally.oracle_inside.max(1) as f64;
    eprintln!(
        "DVC random segments: {tally:?}; conservatism (inside per oracle, not certified): \
         {:.1} % with bisection, {:.1} % for the plain eq. 5.13 test",
        100.0 * tally.refused_inside as f64 / inside,
        100.0 * tally.plain_refused_inside as f64 / inside,
    );
    // Both kinds must be common for the soundness check to mean anything.
    assert!(
        tally.oracle_inside >= n / 5 && tally.oracle_leaves >= n / 5,
        "{tally:?}"
    );
}

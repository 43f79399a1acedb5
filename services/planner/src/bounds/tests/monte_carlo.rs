//! Monte Carlo of thesis 6.7.4 (Figs. 6.11-6.13): perturbed object poses,
//! their closed-loop goals, and the linear and nonlinear bounds.

use super::*;
use common::campaign::run_seed;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Per joint, how many configurations fall outside [lower, upper].
fn outside(qs: &[JointVector], lower: &JointVector, upper: &JointVector) -> (usize, [usize; 6]) {
    let mut per_joint = [0; 6];
    let mut any = 0;
    for q in qs {
        let out: Vec<usize> = (0..6)
            .filter(|&j| q[j] < lower[j] || q[j] > upper[j])
            .collect();
        for &j in &out {
            per_joint[j] += 1;
        }
        any += usize::from(!out.is_empty());
    }
    (any, per_joint)
}

/// The campaign's sampler (same distribution, same seeding) applied to the
/// planner's nominal: around the campaign's own nominal the full 3 sigma box
/// holds unreachable goals (see the `dcc` tests), so no bounds exist there.
#[test]
fn thesis_perturbations_end_inside_the_nonlinear_bounds() {
    let goal = planner_goal();
    let delta = PoseDelta::thesis_6_7_4();
    let linear = goal.linear_bounds(&delta).expect("defined at the nominal");
    let bounds = goal
        .nonlinear_bounds(&delta, &NonlinearOptions::default())
        .expect("defined over the box");

    // The campaign's own perturbations (same sampler, same seeds per run).
    let mut goals = Vec::new();
    let mut beyond_box = 0;
    for index in 0..300 {
        let p = Perturbation::sample("thesis-6.7.4", run_seed(674, index)).expect("known");
        let d = PoseDeviation::from_perturbation(&p);
        // The bounds claim only the 3 sigma box; a Gaussian leaves it in
        // about 1.6 % of the samples (some axis beyond 3 sigma).
        if !delta.contains(&d) {
            beyond_box += 1;
            continue;
        }
        goals.push(goal.goal_at(&d).expect("defined in the box"));
    }
    assert!(goals.len() >= 100, "{} samples inside the box", goals.len());
    let (out_nonlinear, per_nonlinear) = outside(&goals, &bounds.lower_rad, &bounds.upper_rad);
    let (out_linear, per_linear) = outside(&goals, &linear.lower_rad(), &linear.upper_rad());
    eprintln!(
        "6.7.4 Monte Carlo: {} goals ({} samples beyond the 3 sigma box skipped); outside linear \
         bounds {} (per joint {:?}); outside nonlinear bounds {} (per joint {:?})",
        goals.len(),
        beyond_box,
        out_linear,
        per_linear,
        out_nonlinear,
        per_nonlinear
    );
    eprintln!("q_hat {:?}", goal.q_goal_rad());
    eprintln!(
        "linear    [{:?}, {:?}]",
        linear.lower_rad(),
        linear.upper_rad()
    );
    eprintln!("nonlinear [{:?}, {:?}]", bounds.lower_rad, bounds.upper_rad);
    eprintln!(
        "optimiser {:?}, branch margins {:?}",
        bounds.report, bounds.branch_margins
    );
    assert_eq!(out_nonlinear, 0, "per joint {per_nonlinear:?}");
    assert_eq!(bounds.report.unconverged, 0, "{:?}", bounds.report);

    // The bounds are attained (not merely loose): at the reported
    // deviations, inside the box, q_j is the bound less the margin.
    for j in 0..6 {
        for (d, bound, sign) in [
            (bounds.argmin[j], bounds.lower_rad[j], 1.0),
            (bounds.argmax[j], bounds.upper_rad[j], -1.0),
        ] {
            assert!(delta.contains(&d), "joint {j}: {d:?}");
            let q = goal.goal_at(&d).expect("defined");
            assert!(
                (q[j] - (bound + sign * bounds.margin_rad)).abs() < 1e-12,
                "joint {j}"
            );
        }
        // Asymmetric about q_hat in general, but containing it.
        assert!(
            bounds.lower_rad[j] < goal.q_goal_rad()[j]
                && goal.q_goal_rad()[j] < bounds.upper_rad[j]
        );
    }
}

#[test]
fn uniform_and_corner_samples_of_the_box_stay_inside_the_nonlinear_bounds() {
    // Gaussian samples rarely reach the box's corners, where the extremes
    // are: this samples the box uniformly and on its faces and corners.
    let goal = planner_goal();
    let delta = PoseDelta::thesis_6_7_4();
    let bounds = goal
        .nonlinear_bounds(&delta, &NonlinearOptions::default())
        .expect("defined over the box");
    let linear = goal.linear_bounds(&delta).expect("defined");
    let half = delta.to_vector();
    let mut rng = StdRng::seed_from_u64(6_7_3);
    let mut goals = Vec::new();
    for sample in 0..3000 {
        let fraction = nalgebra::Vector6::from_fn(|_, _| match sample % 3 {
            0 => rng.random_range(-1.0..=1.0),
            // Faces: some coordinates pinned to +-1.
            1 if rng.random_bool(0.5) => {
                if rng.random_bool(0.5) {
                    1.0
                } else {
                    -1.0
                }
            }
            1 => rng.random_range(-1.0..=1.0),
            _ => {
                if rng.random_bool(0.5) {
                    1.0
                } else {
                    -1.0
                }
            }
        });
        let d = PoseDeviation::from_vector(&half.component_mul(&fraction));
        goals.push(goal.goal_at(&d).expect("defined in the box"));
    }
    let (out_nonlinear, per_nonlinear) = outside(&goals, &bounds.lower_rad, &bounds.upper_rad);
    let (out_linear, per_linear) = outside(&goals, &linear.lower_rad(), &linear.upper_rad());
    eprintln!(
        "box samples: {} goals; outside linear bounds {} (per joint {:?}); outside nonlinear {} (per joint {:?})",
        goals.len(),
        out_linear,
        per_linear,
        out_nonlinear,
        per_nonlinear
    );
    assert_eq!(out_nonlinear, 0, "per joint {per_nonlinear:?}");
    // Some extremes are interior to a face (a z-y-x angle between its
    // limits): the local search must find what the corner sweep misses.
    let (mut corner_lo, mut corner_hi) = ([f64::INFINITY; 6], [f64::NEG_INFINITY; 6]);
    for bits in 0..64 {
        let fraction =
            nalgebra::Vector6::from_fn(|i, _| if (bits >> i) & 1 == 1 { 1.0 } else { -1.0 });
        let d = PoseDeviation::from_vector(&half.component_mul(&fraction));
        let q = goal.goal_at(&d).expect("defined at the corners");
        for (j, v) in q.iter().enumerate() {
            corner_lo[j] = corner_lo[j].min(*v);
            corner_hi[j] = corner_hi[j].max(*v);
        }
    }
    // (below the lowest corner, above the highest), rad.
    let gain: Vec<(f64, f64)> = (0..6)
        .map(|j| {
            (
                corner_lo[j] - (bounds.lower_rad[j] + bounds.margin_rad),
                (bounds.upper_rad[j] - bounds.margin_rad) - corner_hi[j],
            )
        })
        .collect();
    eprintln!("optimiser beyond the extreme corners, per joint (rad): {gain:?}");
    assert!(
        gain.iter().all(|(l, u)| *l >= -1e-12 && *u >= -1e-12),
        "{gain:?}"
    );
    assert!(
        gain.iter()
            .any(|(l, u)| l.max(*u) > 10.0 * bounds.margin_rad),
        "{gain:?}"
    );
    // The thesis's observation (Figs. 6.11-6.13): the first-order bounds
    // miss closed-loop goals that the nonlinear ones contain.
    assert!(out_linear > 0, "the linear bounds contain every sample");
}

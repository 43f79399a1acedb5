//! Property test of the DCC boxes (eq. 6.43 + bisection): no box reported
//! free contains a colliding configuration.

use common::msg::Joints;
use rand::Rng;
use rand::rngs::StdRng;

use super::{default_model, random_in_limits, rng};
use crate::{BoxResult, CollisionModel, DynamicCollisionCheck, JointBox, segment_is_free};

/// Segments checked; `DCC_SEGMENTS=10000` (with --release) for the full run.
fn segment_count() -> usize {
    std::env::var("DCC_SEGMENTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000)
}

/// A start within 0.1 m of an obstacle but outside the margin.
fn near_obstacle_start(model: &CollisionModel, rng: &mut StdRng) -> (Joints, f64) {
    loop {
        let q = random_in_limits(model, rng);
        let d = model.distance(&q);
        if d > model.safety_margin_m() + 1e-3 && d < 0.1 {
            return (q, d);
        }
    }
}

/// 64 corners plus `n` uniform points; returns the smallest distance found.
fn min_distance_in_box(model: &CollisionModel, b: &JointBox, n: usize, rng: &mut StdRng) -> f64 {
    let mut worst = f64::INFINITY;
    let mut q = [0.0; 6];
    for c in 0..64 {
        for (j, v) in q.iter_mut().enumerate() {
            *v = if c & (1 << j) == 0 {
                b.lower_rad[j]
            } else {
                b.upper_rad[j]
            };
        }
        worst = worst.min(model.distance(&q));
    }
    for _ in 0..n {
        for (j, v) in q.iter_mut().enumerate() {
            *v = if b.upper_rad[j] > b.lower_rad[j] {
                rng.random_range(b.lower_rad[j]..=b.upper_rad[j])
            } else {
                b.lower_rad[j]
            };
        }
        worst = worst.min(model.distance(&q));
    }
    worst
}

#[test]
fn boxes_near_obstacles_contain_no_collision() {
    let model = default_model();
    let mut rng = rng(2024);
    let (mut free, mut bounded, mut stuck) = (0, 0, 0);
    let mut tightest = f64::INFINITY;
    for _ in 0..segment_count() {
        let (qa, _) = near_obstacle_start(&model, &mut rng);
        let step = rng.random_range(0.05..0.8);
        let mut qb = qa;
        for v in &mut qb {
            *v += rng.random_range(-step..step);
        }
        let result = model.collision_free_box(&qa, &qb);
        let b = match result {
            BoxResult::Collision { distance_m } => panic!("start {qa:?} has d {distance_m}"),
            BoxResult::Free { joint_box } => {
                free += 1;
                joint_box
            }
            BoxResult::Bounded {
                joint_box,
                fraction,
                ..
            } => {
                if fraction > 0.0 {
                    bounded += 1;
                } else {
                    stuck += 1;
                }
                assert!(joint_box.contains(&qa));
                joint_box
            }
        };
        let d = min_distance_in_box(&model, &b, 200, &mut rng);
        assert!(d > model.safety_margin_m(), "box {b:?} from {qa:?}: d {d}");
        tightest = tightest.min(d);
    }
    eprintln!("free {free}, bounded {bounded}, point boxes {stuck}, min sampled d {tightest:.4} m");
    assert!(free + bounded > 0);
}

#[test]
fn eq_6_43_on_hand_numbers() {
    let r = [1.0, 0.5, 0.0, 0.0, 0.0, 0.0];
    let qa = [0.0; 6];
    let qb = [0.1, 0.2, 5.0, 0.0, 0.0, 0.0];
    // Sweep 0.1 + 0.1 = 0.2 m.
    assert!(segment_is_free(&r, &qa, &qb, 0.15, 0.06));
    assert!(!segment_is_free(&r, &qa, &qb, 0.10, 0.10));
    assert!(!segment_is_free(&r, &qa, &qb, f64::NAN, 1.0));
}

#[test]
fn far_from_obstacles_a_small_step_is_free_and_a_long_one_is_bisected() {
    let model = default_model();
    let up = [
        0.0,
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        0.0,
    ];
    let mut small = up;
    small[0] += 0.02;
    let b = JointBox::from_corners(&up, &small);
    assert_eq!(
        model.collision_free_box(&up, &small),
        BoxResult::Free { joint_box: b }
    );
    // Sweeping down into the books is never certified all the way.
    let down = [1.57, 0.85, -2.75, 0.0, -1.45, 0.0];
    let mut into_table = down;
    into_table[1] -= 1.2;
    match model.collision_free_box(&up, &into_table) {
        BoxResult::Bounded {
            fraction,
            certified_rad,
            ..
        } => {
            assert!(fraction > 0.0 && fraction < 1.0);
            assert!(model.distance(&certified_rad) > model.safety_margin_m());
        }
        other => panic!("expected a bounded box, got {other:?}"),
    }
}

#[test]
fn certify_plan_counts_consecutive_certified_steps() {
    let model = default_model();
    let up = [
        0.0,
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        0.0,
    ];
    let plan: Vec<Joints> = (1..=5)
        .map(|i| {
            let mut q = up;
            q[0] += 0.02 * i as f64;
            q
        })
        .collect();
    let c = model.certify_plan(&up, &plan);
    assert_eq!(c.certified_steps, 5);
    assert!(matches!(c.first_step, BoxResult::Free { .. }));
    let mut bad = plan.clone();
    bad.push([1.57, -0.35, -2.75, 0.0, -1.45, 0.0]);
    assert_eq!(model.certify_plan(&up, &bad).certified_steps, 5);
    let empty = model.certify_plan(&up, &[]);
    assert_eq!(empty.certified_steps, 0);
    assert!(matches!(empty.first_step, BoxResult::Free { .. }));
}

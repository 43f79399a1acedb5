//! Eq. 6.60: the certified box around the goal, and the verdicts.

use super::*;
use ::dcc::{CollisionModel, DISTANCE_TOLERANCE_M, DynamicCollisionCheck, JointBox};
use common::config::{CollisionConfig, PoseSpec};
use nalgebra::Point3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The robot of the default geometry with one 0.4 x 0.4 x 0.02 m slab under
/// the gripper, placed so that the goal keeps `usable_m` of usable clearance.
fn slab_under_gripper(q: &JointVector, usable_m: f64) -> CollisionModel {
    let base = CollisionConfig::default();
    let mut slab = base.obstacles[0].clone();
    slab.name = "slab".into();
    slab.size_m = [0.4, 0.4, 0.02];
    slab.excluded_parts.clear();
    let tip = ArmModel::crs_a465().flange_pose(q) * Point3::new(0.0, 0.0, 0.1);
    let mut z = tip.z - 0.3;
    for _ in 0..20 {
        slab.pose = PoseSpec {
            xyz_m: [tip.x, tip.y, z],
            rot_deg: String::new(),
        };
        let cfg = CollisionConfig {
            obstacles: vec![slab.clone()],
            ..base.clone()
        };
        let model = CollisionModel::new(&cfg).expect("valid geometry");
        let error = model.usable_distance_m(q) - usable_m;
        if error.abs() < 1e-9 {
            return model;
        }
        // Face to face, the clearance follows the slab's height one to one.
        z += error;
    }
    panic!("slab placement did not converge");
}

fn sweep_m(model: &CollisionModel, q: &JointVector, b: &JointBox) -> f64 {
    let r = model.radius_bounds();
    (0..6)
        .map(|j| r[j] * (q[j] - b.lower_rad[j]).max(b.upper_rad[j] - q[j]))
        .sum()
}

fn small_delta() -> PoseDelta {
    PoseDelta::thesis_6_7_4().scaled(0.1).expect("valid")
}

#[test]
fn certified_when_the_clearance_exceeds_the_sweep() {
    let goal = planner_goal();
    let q = goal.q_goal_rad();
    let bounds = goal
        .nonlinear_bounds(&small_delta(), &NonlinearOptions::default())
        .expect("defined");
    let needed = sweep_m(&slab_under_gripper(&q, 1.0), &q, &bounds.joint_box());
    // Room for twice the bounds: the box may grow about q_hat up to 1.998.
    let model = slab_under_gripper(&q, 2.0 * needed);
    let (verdict, _) = certify_closed_loop(
        &goal,
        &small_delta(),
        &model,
        &NonlinearOptions::default(),
        3.0,
    )
    .expect("valid input");
    let Certification::Certified(certified) = verdict else {
        panic!("expected a certified box, got {verdict:?}");
    };
    let b = certified.certified;
    assert!(
        (certified.growth - 0.999 * 2.0).abs() < 1e-9,
        "{}",
        certified.growth
    );
    assert!(certified.sweep_m < certified.usable_distance_m);
    let limits = goal.arm().limits();
    for j in 0..6 {
        let contains =
            b.lower_rad[j] <= bounds.lower_rad[j] && bounds.upper_rad[j] <= b.upper_rad[j];
        let in_limits =
            limits.q_min_rad[j] <= b.lower_rad[j] && b.upper_rad[j] <= limits.q_max_rad[j];
        assert!(contains && in_limits, "joint {j}: {b:?}");
    }
    // The certificate itself: every configuration in the box keeps the
    // margin. Checked at the corners and inside with the exact distance.
    let mut rng = StdRng::seed_from_u64(60);
    let mut closest = f64::INFINITY;
    for sample in 0..(64 + 300) {
        let qs: JointVector = std::array::from_fn(|j| {
            let t = if sample < 64 {
                f64::from(u8::from((sample >> j) & 1 == 1))
            } else {
                rng.random_range(0.0..=1.0)
            };
            b.lower_rad[j] + t * (b.upper_rad[j] - b.lower_rad[j])
        });
        closest = closest.min(model.distance(&qs));
    }
    eprintln!(
        "certified box: sweep {:.4} m of usable {:.4} m, closest sampled {closest:.4} m",
        certified.sweep_m, certified.usable_distance_m
    );
    assert!(
        closest > model.safety_margin_m() + DISTANCE_TOLERANCE_M,
        "{closest}"
    );
    // Growth 1 returns exactly the bounds.
    let exact = certify_bounds(&bounds.joint_box(), &q, limits, &model, 1.0).expect("valid");
    assert_eq!(
        exact.certified().map(|c| c.certified),
        Some(bounds.joint_box())
    );
}

#[test]
fn too_uncertain_when_an_obstacle_sits_within_the_sweep() {
    let goal = planner_goal();
    let q = goal.q_goal_rad();
    let bounds = goal
        .nonlinear_bounds(&small_delta(), &NonlinearOptions::default())
        .expect("defined");
    let needed = sweep_m(&slab_under_gripper(&q, 1.0), &q, &bounds.joint_box());
    let model = slab_under_gripper(&q, 0.5 * needed);
    // The goal itself is clear of the slab; the closed loop might not be.
    assert!(model.usable_distance_m(&q) > 0.0);
    let (verdict, _) = certify_closed_loop(
        &goal,
        &small_delta(),
        &model,
        &NonlinearOptions::default(),
        1.0,
    )
    .expect("valid input");
    match verdict {
        Certification::PoseTooUncertain {
            reason:
                TooUncertain::SweepExceedsClearance {
                    sweep_m,
                    usable_distance_m,
                },
        } => assert!(sweep_m > usable_distance_m),
        other => panic!("expected SweepExceedsClearance, got {other:?}"),
    }
    // A goal inside the slab's margin is refused as such.
    let touching = slab_under_gripper(&q, -1e-3);
    let verdict = certify_bounds(&bounds.joint_box(), &q, goal.arm().limits(), &touching, 1.0)
        .expect("valid input");
    assert!(matches!(
        verdict,
        Certification::PoseTooUncertain {
            reason: TooUncertain::GoalInCollision { .. }
        }
    ));
}

#[test]
fn too_uncertain_when_the_bounds_leave_the_limits_or_the_delta_is_huge() {
    let far = slab_under_gripper(&planner_goal().q_goal_rad(), 10.0);
    let options = NonlinearOptions::default();
    // The full 6.7.4 box around the planner's goal: some closed-loop goals
    // lie beyond joint 3's or joint 5's limits (Table 6.2).
    let goal = planner_goal();
    let (verdict, bounds) =
        certify_closed_loop(&goal, &PoseDelta::thesis_6_7_4(), &far, &options, 1.0)
            .expect("valid input");
    let bounds = bounds.expect("defined over the box");
    match verdict {
        Certification::PoseTooUncertain {
            reason:
                TooUncertain::LeavesJointLimits {
                    joint,
                    lower_rad,
                    upper_rad,
                    min_rad,
                    max_rad,
                },
        } => {
            assert!(lower_rad < min_rad || upper_rad > max_rad);
            assert_eq!(
                (lower_rad, upper_rad),
                (bounds.lower_rad[joint], bounds.upper_rad[joint])
            );
        }
        other => panic!("expected LeavesJointLimits, got {other:?}"),
    }
    // Three times that box reaches out of the workspace.
    let huge = PoseDelta::thesis_6_7_4().scaled(3.0).expect("valid");
    let (verdict, bounds) =
        certify_closed_loop(&goal, &huge, &far, &options, 1.0).expect("valid input");
    assert!(bounds.is_none());
    assert!(
        matches!(
            verdict,
            Certification::PoseTooUncertain {
                reason: TooUncertain::GoalUndefined { .. }
            }
        ),
        "{verdict:?}"
    );
    // The campaign's own goal sits near the arm's reach: already the 6.7.4
    // box holds unreachable closed-loop goals.
    let campaign = campaign_goal();
    let (verdict, _) =
        certify_closed_loop(&campaign, &PoseDelta::thesis_6_7_4(), &far, &options, 1.0)
            .expect("valid");
    assert!(
        matches!(
            verdict,
            Certification::PoseTooUncertain {
                reason: TooUncertain::GoalUndefined {
                    cause: GoalFailure::Unreachable,
                    ..
                }
            }
        ),
        "{verdict:?}"
    );
}

#[test]
fn certify_bounds_rejects_bad_input() {
    let goal = planner_goal();
    let q = goal.q_goal_rad();
    let model = slab_under_gripper(&q, 1.0);
    let limits = goal.arm().limits();
    let around = JointBox {
        lower_rad: q.map(|v| v - 0.01),
        upper_rad: q.map(|v| v + 0.01),
    };
    assert!(certify_bounds(&around, &q, limits, &model, 1.0).is_ok());
    let invalid =
        |r: Result<Certification, BoundsError>| matches!(r, Err(BoundsError::InvalidInput { .. }));
    assert!(invalid(certify_bounds(&around, &q, limits, &model, 0.5)));
    assert!(invalid(certify_bounds(
        &around,
        &q,
        limits,
        &model,
        f64::NAN
    )));
    let mut nan = around;
    nan.upper_rad[3] = f64::NAN;
    assert!(invalid(certify_bounds(&nan, &q, limits, &model, 1.0)));
    let mut outside = q;
    outside[1] += 0.1;
    assert!(invalid(certify_bounds(
        &around, &outside, limits, &model, 1.0
    )));
    let bad_limits = JointLimits {
        q_min_rad: [f64::NAN; 6],
        ..*limits
    };
    assert!(invalid(certify_bounds(
        &around,
        &q,
        &bad_limits,
        &model,
        1.0
    )));
}

/// How much of the 6.7.4 box the conrod goal's box can certify, by the r_j
/// sweep alone and with the per-part bound (reported; the per-part bound
/// must never certify less).
#[test]
fn the_per_part_bound_certifies_at_least_the_radius_fraction_of_the_thesis_box() {
    let goal = planner_goal();
    let q = goal.q_goal_rad();
    let model = CollisionModel::new(&conrod().model.collision).expect("geometry");
    let limits = goal.arm().limits();
    let largest = |per_part_allowed: bool| {
        let mut best = 0.0;
        for k in 1..=20 {
            let fraction = 0.01 * f64::from(k);
            let delta = PoseDelta::thesis_6_7_4().scaled(fraction).expect("valid");
            let Ok(bounds) = goal.nonlinear_bounds(&delta, &NonlinearOptions::default()) else {
                break;
            };
            let verdict =
                certify_bounds(&bounds.joint_box(), &q, limits, &model, 1.0).expect("valid");
            let ok = verdict
                .certified()
                .is_some_and(|b| per_part_allowed || !b.per_part);
            if !ok {
                break;
            }
            best = fraction;
        }
        best
    };
    let (by_radius, by_part) = (largest(false), largest(true));
    eprintln!(
        "conrod goal box: {:.0} % of the 6.7.4 box by r_j, {:.0} % with the per-part bound",
        100.0 * by_radius,
        100.0 * by_part
    );
    assert!(by_part >= by_radius);
}

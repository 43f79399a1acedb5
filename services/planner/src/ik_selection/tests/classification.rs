//! The candidates: eq. 5.6, the eight geometric solutions, joint limits and
//! collisions at the goal.

use super::*;
use common::config::PoseSpec;
use common::geometry::pose_from_spec;
use std::f64::consts::PI;

fn select(f: &Fixture, collision: &CollisionModel, c_t_o_desired: &Isometry3<f64>) -> IkSelection {
    let roi = Roi::from_image(&f.camera, 0.0).expect("valid ROI");
    let scene = f.scene();
    select_most_visible(
        &scene,
        collision,
        &f.q_start,
        c_t_o_desired,
        &roi,
        &coarse(),
    )
    .expect("valid input")
}

#[test]
fn desired_flange_pose_inverts_eq_5_2() {
    let f = Fixture::conrod();
    let q = [0.3, 1.2, -1.9, 0.4, 0.9, -0.5];
    let c_t_o = f.c_t_o_at(&q);
    let b_t_e = desired_flange_pose(&f.b_t_o, &c_t_o, &f.e_t_c);
    let (dp, dr) = pose_error(&b_t_e, &f.arm.flange_pose(&q));
    assert!(dp < 1e-12 && dr < 1e-12, "{dp} m {dr} rad");
    // Eq. 5.1 gives back the object pose the camera saw.
    let b_t_o = object_pose_from_view(&f.arm, &q, &f.e_t_c, &c_t_o);
    let (dp, dr) = pose_error(&b_t_o, &f.b_t_o);
    assert!(dp < 1e-12 && dr < 1e-12, "{dp} m {dr} rad");
}

#[test]
fn eight_distinct_solutions_reproduce_the_desired_pose() {
    let f = Fixture::conrod();
    let q_ref = [0.3, 1.2, -1.9, 0.4, 0.9, -0.5];
    let c_t_o = f.c_t_o_at(&q_ref);
    let selection = select(&f, &free_space(), &c_t_o);
    assert_eq!(selection.geometric_solutions, 8);
    let mut indices: Vec<usize> = selection
        .candidates
        .iter()
        .map(|c| c.solution_index)
        .collect();
    indices.dedup();
    assert_eq!(indices, (0..8).collect::<Vec<_>>());
    for c in &selection.candidates {
        let (dp, dr) = pose_error(&f.arm.flange_pose(&c.q_rad), &selection.b_t_e_desired);
        assert!(dp < 1e-9 && dr < 1e-9, "{:?}: {dp} m {dr} rad", c.q_rad);
        let (dp, dr) = pose_error(&f.c_t_o_at(&c.q_rad), &c_t_o);
        assert!(
            dp < 1e-9 && dr < 1e-9,
            "{:?}: cTo off by {dp} m {dr} rad",
            c.q_rad
        );
    }
    for (i, a) in selection.candidates.iter().enumerate() {
        for b in &selection.candidates[i + 1..] {
            let d = max_abs_difference(&a.q_rad, &b.q_rad);
            assert!(d > 1e-3, "{:?} and {:?} coincide", a.q_rad, b.q_rad);
        }
    }
    assert!(
        selection
            .candidates
            .iter()
            .any(|c| max_abs_difference(&c.q_rad, &q_ref) < 1e-9),
        "q_ref {q_ref:?} not among the candidates"
    );
}

#[test]
fn reaching_backwards_puts_joint_1_out_of_limits() {
    // q1 = 0 with the wrist centre in front: the four backward solutions
    // have q1 = pi, beyond the 2.9845 rad limit, and pi - 2 pi is beyond
    // -2.9845. The four forward ones keep q1 = 0.
    let f = Fixture::conrod();
    let q_ref = [0.0, 1.2, -1.9, 0.4, 0.9, -0.5];
    let selection = select(&f, &free_space(), &f.c_t_o_at(&q_ref));
    assert_eq!(selection.candidates.len(), 8);
    let (backward, forward): (Vec<_>, Vec<_>) = selection
        .candidates
        .iter()
        .partition(|c| matches!(c.class, IkClass::OutOfLimits { .. }));
    assert_eq!(backward.len(), 4);
    for c in backward {
        let IkClass::OutOfLimits { joint, value_rad } = c.class else {
            unreachable!("partitioned on OutOfLimits");
        };
        assert_eq!(joint, 0, "{:?}", c.q_rad);
        assert!((value_rad.abs() - PI).abs() < 1e-9, "{value_rad}");
    }
    for c in forward {
        assert!(c.q_rad[0].abs() < 1e-9, "{:?}", c.q_rad);
        assert!(f.arm.limits().contains(&c.q_rad), "{:?}", c.q_rad);
        assert!(matches!(c.class, IkClass::Feasible { .. }), "{:?}", c.class);
    }
}

#[test]
fn joint_3_beyond_minus_pi_is_reached_by_its_2_pi_shift() {
    // q3 = -3.3 wraps to +2.98, above the 0.4189 limit; only q3 - 2 pi is
    // inside [-3.5605, 0.4189]. Classifying the wrapped value would
    // wrongly reject this reachable solution.
    let f = Fixture::conrod();
    let q_ref = [0.2, 2.5, -3.3, 0.3, 0.8, -0.4];
    assert!(f.arm.limits().contains(&q_ref));
    let selection = select(&f, &free_space(), &f.c_t_o_at(&q_ref));
    let found = selection
        .candidates
        .iter()
        .find(|c| max_abs_difference(&c.q_rad, &q_ref) < 1e-9)
        .expect("the unwrapped q_ref is a candidate");
    assert!(
        matches!(found.class, IkClass::Feasible { .. }),
        "{:?}",
        found.class
    );
    let wrapped = f
        .arm
        .inverse_kinematics_unfiltered(&selection.b_t_e_desired);
    assert!(wrapped[found.solution_index][2] > 2.9, "{wrapped:?}");
}

#[test]
fn goal_inside_an_obstacle_is_in_collision() {
    // Gripper pointing down with the flange at (0.45, 0.1, 0.35): a 10 cm
    // block centred on the flange holds the flange box, gripper and wrist.
    let f = Fixture::conrod();
    let b_t_e = pose_from_spec([0.45, 0.1, 0.35], "Rx(180)").expect("pose parses");
    let c_t_o = (b_t_e * f.e_t_c).inverse() * f.b_t_o;
    let mut cfg = CollisionConfig {
        obstacles: Vec::new(),
        ..CollisionConfig::default()
    };
    let mut block = CollisionConfig::default().obstacles[0].clone();
    block.name = "block".into();
    block.size_m = [0.1; 3];
    block.pose = PoseSpec {
        xyz_m: [0.45, 0.1, 0.35],
        rot_deg: String::new(),
    };
    cfg.obstacles.push(block);
    let blocked = CollisionModel::new(&cfg).expect("builds");

    let clear = select(&f, &free_space(), &c_t_o);
    let in_limits = |s: &IkSelection| {
        s.candidates
            .iter()
            .filter(|c| !matches!(c.class, IkClass::OutOfLimits { .. }))
            .count()
    };
    assert!(in_limits(&clear) > 0, "{:?}", clear.candidates);
    assert!(clear.choice.is_ok() || clear.choice == Err(NoSolution::NoneContinuouslyVisible));

    let selection = select(&f, &blocked, &c_t_o);
    assert_eq!(in_limits(&selection), in_limits(&clear));
    for c in &selection.candidates {
        match c.class {
            IkClass::OutOfLimits { .. } => {}
            IkClass::InCollision { distance_m } => {
                assert!(distance_m <= blocked.safety_margin_m(), "{distance_m}");
                assert_eq!(distance_m, 0.0, "the flange is inside the block");
            }
            IkClass::Feasible { .. } => panic!("{:?} misses the block", c.q_rad),
        }
    }
    assert_eq!(selection.choice, Err(NoSolution::AllInCollision));
    assert!(selection.selected().is_none());
}

#[test]
fn a_block_at_one_elbow_rejects_only_the_solutions_that_put_it_there() {
    let f = Fixture::conrod();
    let q_ref = [0.3, 1.2, -1.9, 0.4, 0.9, -0.5];
    let c_t_o = f.c_t_o_at(&q_ref);
    // Elbow = origin of DH frame 3; the other elbow branch is ~10 cm away.
    let elbow = f.arm.link_frames(&q_ref)[3].translation.vector;
    let mut cfg = CollisionConfig {
        obstacles: Vec::new(),
        ..CollisionConfig::default()
    };
    let mut block = CollisionConfig::default().obstacles[0].clone();
    block.name = "block".into();
    block.size_m = [0.02; 3];
    block.pose = PoseSpec {
        xyz_m: elbow.into(),
        rot_deg: String::new(),
    };
    cfg.obstacles.push(block);
    let blocked = CollisionModel::new(&cfg).expect("builds");
    let selection = select(&f, &blocked, &c_t_o);
    for c in &selection.candidates {
        if matches!(c.class, IkClass::OutOfLimits { .. }) {
            continue;
        }
        let same_elbow = (f.arm.link_frames(&c.q_rad)[3].translation.vector - elbow).norm() < 1e-9;
        let colliding = matches!(c.class, IkClass::InCollision { .. });
        assert_eq!(colliding, same_elbow, "{:?}: {:?}", c.q_rad, c.class);
    }
    assert!(
        selection
            .candidates
            .iter()
            .any(|c| matches!(c.class, IkClass::Feasible { .. }))
    );
}

//! Appendix B on exact data: every solution, the truth among the physical
//! ones, the B.3 filter and the B.4 choice.

use super::*;
use crate::decomposition::{
    HomographyDecomposition, choose_by_second_plane, choose_nearest, decompose, visibility_filter,
};
use crate::homography::{MethodChoice, estimate_virtual_parallax};
use crate::plane::{second_plane_triple, select_plane_triple};
use crate::servo::{ChoiceRule, Vs25dConfig, Vs25dInput, vs25d_twist};

const TOL: f64 = 1e-9;

/// The solution is (R, t/d*, n*) of `truth` to [`TOL`].
fn is_truth(s: &HomographyDecomposition, truth: &Truth) -> bool {
    (s.rotation.matrix() - truth.rotation.matrix()).amax() < TOL
        && (s.t_over_d - truth.t_over_d()).amax() < TOL
        && (s.normal - truth.normal).amax() < TOL
}

/// Every solution reproduces `h` as scale (R + (t/d*) n*^T) with R a
/// rotation and n* a unit vector.
fn assert_all_reproduce(solutions: &[HomographyDecomposition], h: &nalgebra::Matrix3<f64>) {
    for s in solutions {
        let r = s.rotation.matrix();
        assert!((r.transpose() * r - Matrix3::identity()).amax() < TOL);
        assert!((r.determinant() - 1.0).abs() < TOL);
        assert!((s.normal.norm() - 1.0).abs() < TOL);
        let back = s.scale * s.euclidean_matrix();
        assert!(max_abs_diff(&back, h) < TOL, "{back}{h}");
    }
}

/// A random H = R + t n^T (d* = 1) with n facing the camera.
fn random_motion(rng: &mut StdRng) -> Truth {
    let axis = Vector3::new(sym(rng, 1.0), sym(rng, 1.0), sym(rng, 1.0));
    let rotation = Rotation3::new(axis.normalize() * rng.random_range(0.05..2.5));
    let t = Vector3::new(sym(rng, 0.5), sym(rng, 0.5), sym(rng, 0.5));
    let normal = Vector3::new(sym(rng, 0.5), sym(rng, 0.5), 1.0).normalize();
    Truth {
        rotation,
        t,
        normal,
        d_star: 1.0,
        h: rotation.matrix() + t * normal.transpose(),
    }
}

#[test]
fn all_eight_solutions_reproduce_h_and_the_physical_four_contain_the_truth() {
    let mut rng = rng(11);
    for trial in 0..200 {
        let truth = random_motion(&mut rng);
        // Any scale and sign of H (a projective estimate) decomposes alike.
        let scale = [1.0, -1.0, 2.5, -0.3][trial % 4];
        let solutions = decompose(&(scale * truth.h));
        assert_eq!(solutions.len(), 8, "trial {trial}");
        assert_all_reproduce(&solutions, &(scale * truth.h));
        let physical: Vec<_> = solutions
            .iter()
            .filter(|s| (s.scale - scale).abs() < TOL)
            .collect();
        assert_eq!(physical.len(), 4, "trial {trial}");
        assert!(
            physical.iter().any(|s| is_truth(s, &truth)),
            "trial {trial}"
        );
        // ... with its twin (R, -t/d*, -n*) describing the same H.
        let twin = Truth {
            t: -truth.t,
            normal: -truth.normal,
            ..truth
        };
        assert!(physical.iter().any(|s| is_truth(s, &twin)), "trial {trial}");
    }
}

#[test]
fn a_pure_rotation_gives_the_rotation_and_no_normal() {
    let mut rng = rng(12);
    for _ in 0..50 {
        let axis = Vector3::new(sym(&mut rng, 1.0), sym(&mut rng, 1.0), sym(&mut rng, 1.0));
        // Any turn about the optical axis, up to 0.6 rad off it: the plane
        // points below stay in front of both cameras.
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), sym(&mut rng, 3.1))
            * Rotation3::new(axis.normalize() * rng.random_range(0.0..0.6));
        let solutions = decompose(r.matrix());
        assert_eq!(solutions.len(), 2);
        assert_all_reproduce(&solutions, r.matrix());
        for s in &solutions {
            assert!(rotation_error_deg(&s.rotation, &r) < 1e-7);
            assert_eq!(s.t_over_d, Vector3::zeros());
            assert!(!s.normal_observable);
        }
        // The placeholder facing the camera is the one B.3 keeps.
        let visible = visibility_filter(&solutions, &[[0.1, -0.05], [0.0, 0.1], [-0.1, 0.0]]);
        assert_eq!(visible.len(), 1);
        assert_eq!(visible[0].normal, Vector3::z());
    }
    // The exact 180 deg turn about the optical axis of the servo test.
    let half_turn = Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    let solutions = decompose(half_turn.matrix());
    assert!(rotation_error_deg(&solutions[0].rotation, &half_turn) < 1e-7);
}

#[test]
fn a_normal_along_the_optical_axis_and_a_translation_along_it() {
    let mut rng = rng(13);
    for trial in 0..50 {
        // n* = e3 (a plane facing the desired camera), any t.
        let mut truth = random_motion(&mut rng);
        truth.normal = Vector3::z();
        truth.h = truth.rotation.matrix() + truth.t * truth.normal.transpose();
        let solutions = decompose(&truth.h);
        assert_all_reproduce(&solutions, &truth.h);
        assert!(
            solutions.iter().any(|s| is_truth(s, &truth)),
            "trial {trial}"
        );
    }
    // Approach along the optical axis of a face-on plane: H = diag(1, 1,
    // 1 + t_z), a double singular value (the SVD basis is arbitrary there).
    for tz in [0.4, -0.3, 1e-3] {
        let truth = Truth {
            rotation: Rotation3::identity(),
            t: Vector3::new(0.0, 0.0, tz),
            normal: Vector3::z(),
            d_star: 1.0,
            h: Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.0 + tz)),
        };
        let solutions = decompose(&truth.h);
        assert!(!solutions.is_empty() && solutions.len() <= 8);
        assert_all_reproduce(&solutions, &truth.h);
        assert!(solutions.iter().any(|s| is_truth(s, &truth)), "tz {tz}");
        let plane_points = [[0.1, 0.1], [-0.1, 0.05], [0.0, -0.1]];
        let visible = visibility_filter(&solutions, &plane_points);
        assert!(visible.iter().any(|s| is_truth(s, &truth)), "tz {tz}");
    }
}

/// A noise-free view pair of the tea box: current and desired points, the
/// chosen plane, the second plane of B.4, and the truth of the first.
struct Scene {
    cur: Vec<[f64; 2]>,
    des: Vec<[f64; 2]>,
    first: [usize; 3],
    second: [usize; 3],
    truth: Truth,
}

fn scene(rng: &mut StdRng) -> Scene {
    let points = tea_box();
    let (w_t_cs, w_t_c) = random_pair(rng, &points, 0.15, 1.5);
    let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
    let first = select_plane_triple(&cur, &des).expect("triple");
    let second = second_plane_triple(&cur, &des, first).expect("second triple");
    let truth = truth(&w_t_cs, &w_t_c, &points, first);
    Scene {
        cur,
        des,
        first,
        second,
        truth,
    }
}

#[test]
fn visibility_keeps_two_solutions_and_the_second_plane_picks_the_true_one() {
    let mut rng = rng(14);
    for trial in 0..100 {
        let Scene {
            cur,
            des,
            first,
            second,
            truth,
        } = scene(&mut rng);
        let plane_points = |p: [usize; 3]| p.map(|i| des[i]);
        let h1 = estimate_virtual_parallax(&cur, &des, first).expect("H1");
        let all = decompose(&h1.matrix);
        assert_eq!(all.len(), 8);
        let visible = visibility_filter(&all, &plane_points(first));
        // Generically two; the plane points can rule out the false one too.
        assert!((1..=2).contains(&visible.len()), "trial {trial}");
        assert!(visible.iter().any(|s| is_truth(s, &truth)), "trial {trial}");
        let h2 = estimate_virtual_parallax(&cur, &des, second).expect("H2");
        let other = visibility_filter(&decompose(&h2.matrix), &plane_points(second));
        let pick = choose_by_second_plane(&visible, &other).expect("a choice");
        assert!(
            is_truth(&visible[pick], &truth),
            "trial {trial}: second-plane rule"
        );
        // The same from the servo step: first step, the second-plane rule.
        let config = Vs25dConfig::new(1.0, truth.d_star, MethodChoice::VirtualParallax);
        let input = Vs25dInput {
            current: &cur,
            desired: &des,
            plane: Some(first),
            reference: first[0],
            previous: None,
        };
        let out = vs25d_twist(&input, &config).expect("step");
        let rule = if visible.len() == 2 {
            ChoiceRule::SecondPlane
        } else {
            ChoiceRule::Unique
        };
        assert_eq!(out.diagnostics.rule, rule);
        assert_eq!(out.diagnostics.solutions, 8);
        assert_eq!(out.diagnostics.visible, visible.len());
        assert!(is_truth(&out.decomposition, &truth), "trial {trial}: servo");
    }
}

#[test]
fn later_steps_pick_the_solution_nearest_to_the_previous_one() {
    let mut rng = rng(15);
    let points = tea_box();
    let mut nearest = 0;
    for trial in 0..100 {
        let (w_t_cs, w_t_c) = random_pair(&mut rng, &points, 0.15, 1.5);
        // The previous frame: the camera 1 cm and 1 deg away from now.
        let nudge = Isometry3::new(
            Vector3::new(
                sym(&mut rng, 0.01),
                sym(&mut rng, 0.01),
                sym(&mut rng, 0.01),
            ),
            Vector3::new(
                sym(&mut rng, 0.017),
                sym(&mut rng, 0.017),
                sym(&mut rng, 0.017),
            ),
        );
        let w_t_prev = w_t_c * nudge;
        let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
        let prev = normalized(&w_t_prev, &points);
        let plane = select_plane_triple(&prev, &des).expect("triple");
        let config = Vs25dConfig::new(1.0, 0.5, MethodChoice::VirtualParallax);
        let first_input = Vs25dInput {
            current: &prev,
            desired: &des,
            plane: Some(plane),
            reference: plane[0],
            previous: None,
        };
        let first = vs25d_twist(&first_input, &config).expect("first step");
        let input = Vs25dInput {
            current: &cur,
            previous: Some(&first.memory),
            plane: None,
            ..first_input
        };
        let out = vs25d_twist(&input, &config).expect("second step");
        let truth = truth(&w_t_cs, &w_t_c, &points, plane);
        assert_eq!(out.plane, plane, "the memory keeps the plane");
        let rule = out.diagnostics.rule;
        assert!(
            matches!(rule, ChoiceRule::Nearest | ChoiceRule::Unique),
            "{rule:?}"
        );
        nearest += usize::from(rule == ChoiceRule::Nearest);
        assert!(is_truth(&out.decomposition, &truth), "trial {trial}");
        // The library rule alone, from the previous truth.
        let h = estimate_virtual_parallax(&cur, &des, plane).expect("H");
        let visible = visibility_filter(&decompose(&h.matrix), &plane.map(|i| des[i]));
        let prev_truth = super::truth(&w_t_cs, &w_t_prev, &points, plane);
        let as_solution = HomographyDecomposition {
            rotation: prev_truth.rotation,
            t_over_d: prev_truth.t_over_d(),
            normal: prev_truth.normal,
            scale: 1.0,
            normal_observable: true,
        };
        let pick = choose_nearest(&visible, &as_solution).expect("a choice");
        assert!(
            is_truth(&visible[pick], &truth),
            "trial {trial}: nearest rule"
        );
    }
    // The rule was exercised, not only unique survivors.
    assert!(nearest > 50, "{nearest} of 100 steps chose between two");
}

//! Kinematic closed loops (thesis 3.3.3): the camera integrates v_c
//! directly (no robot), the features are exact projections. The two tasks
//! of 3.3.1: a 180 deg rotation about the optical axis (IBVS retreats,
//! Figure 3.2; 2 1/2-D must not, Figure 3.5) and an approach with
//! out-of-plane rotations (Figure 3.3).

use nalgebra::Vector6;

use super::*;
use crate::homography::{HomographyMethod, MethodChoice};
use crate::plane::{select_plane_triple, select_reference};
use crate::servo::{ServoMemory, Vs25dConfig, Vs25dInput, vs25d_twist};

const DT_S: f64 = 0.1;
const LAMBDA_PER_S: f64 = 1.0;
const CONVERGED_PX: f64 = 0.01;
/// Exact data: the planar fit only within 1e-6 (1e-3 px), where the
/// virtual parallax's rounding error (growing like 1/t^2) overtakes the
/// planar fit's model error (like t): at t = 0 and in the last steps.
const EXACT: (MethodChoice, f64) = (MethodChoice::Auto, 1e-6);
/// The process's default, 1 px, for image noise.
const ONE_PX: (MethodChoice, f64) = (MethodChoice::Auto, 1.0 / F_PX);

/// What a run did.
#[derive(Debug)]
struct Run {
    steps: usize,
    /// Largest feature error at the end, px.
    final_px: f64,
    /// Largest |z| of the camera centre in the desired camera frame (the
    /// optical axis there) during the run, m.
    max_axis_excursion_m: f64,
    /// Largest distance of the camera from the straight line start-goal, m.
    max_path_deviation_m: f64,
    /// Largest distance of the reference point's image from the straight
    /// image segment between its start and its goal, px.
    max_image_bend_px: f64,
    /// Length of that segment, px.
    image_path_px: f64,
    /// Steps that used the planar fit (no measurable parallax).
    planar_steps: usize,
    /// Largest step-to-step rise of the RMS feature error, px (what the
    /// controller runtime's stall detector watches).
    max_rms_rise_px: f64,
}

fn rms_px(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum();
    F_PX * (sum / a.len() as f64).sqrt()
}

fn max_error_px(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| F_PX * (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max)
}

/// Distance of `p` from the segment a-b.
fn segment_distance(p: Vector3<f64>, a: Vector3<f64>, b: Vector3<f64>) -> f64 {
    let ab = b - a;
    let s = if ab.norm_squared() > 0.0 {
        ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + s * ab)).norm()
}

/// Servos the camera from `w_t_c` to `w_t_cs` with `method` (and the auto
/// method's `planar_tolerance`), d* of the chosen plane from the ground
/// truth (as the process teaches it).
fn servo(
    points: &[Point3<f64>],
    w_t_cs: &Isometry3<f64>,
    mut w_t_c: Isometry3<f64>,
    (method, planar_tolerance): (MethodChoice, f64),
    dt_s: f64,
    max_steps: usize,
) -> Run {
    let des = normalized(w_t_cs, points);
    let cur = normalized(&w_t_c, points);
    let plane = select_plane_triple(&cur, &des).expect("triple");
    let reference = select_reference(&des).expect("points");
    let d_star = truth(w_t_cs, &w_t_c, points, plane).d_star;
    let mut config = Vs25dConfig::new(LAMBDA_PER_S, d_star, method);
    config.planar_tolerance = planar_tolerance;
    let start_c = (w_t_cs.inverse() * w_t_c).translation.vector;
    let (ref_start, ref_goal) = (cur[reference], des[reference]);
    let mut memory: Option<ServoMemory> = None;
    let mut run = Run {
        steps: 0,
        final_px: max_error_px(&cur, &des),
        max_axis_excursion_m: 0.0,
        max_path_deviation_m: 0.0,
        max_image_bend_px: 0.0,
        image_path_px: F_PX * (ref_start[0] - ref_goal[0]).hypot(ref_start[1] - ref_goal[1]),
        planar_steps: 0,
        max_rms_rise_px: 0.0,
    };
    let mut last_rms = rms_px(&cur, &des);
    while run.final_px >= CONVERGED_PX && run.steps < max_steps {
        let cur = normalized(&w_t_c, points);
        let input = Vs25dInput {
            current: &cur,
            desired: &des,
            plane: Some(plane),
            reference,
            previous: memory.as_ref(),
        };
        let out =
            vs25d_twist(&input, &config).unwrap_or_else(|e| panic!("step {}: {e}", run.steps));
        assert!(out.twist.iter().all(|v| v.is_finite()));
        run.planar_steps += usize::from(out.homography.method == HomographyMethod::Planar);
        memory = Some(out.memory);
        let twist: Vector6<f64> = out.twist * dt_s;
        w_t_c *= Isometry3::new(
            twist.fixed_rows::<3>(0).into_owned(),
            twist.fixed_rows::<3>(3).into_owned(),
        );
        run.steps += 1;
        let now = normalized(&w_t_c, points);
        run.final_px = max_error_px(&now, &des);
        let rms = rms_px(&now, &des);
        run.max_rms_rise_px = run.max_rms_rise_px.max(rms - last_rms);
        last_rms = rms;
        let c = (w_t_cs.inverse() * w_t_c).translation.vector;
        run.max_axis_excursion_m = run.max_axis_excursion_m.max(c.z.abs());
        let dev = segment_distance(c, start_c, Vector3::zeros());
        run.max_path_deviation_m = run.max_path_deviation_m.max(dev);
        let r = now[reference];
        let bend = segment_distance(
            Vector3::new(r[0], r[1], 0.0),
            Vector3::new(ref_start[0], ref_start[1], 0.0),
            Vector3::new(ref_goal[0], ref_goal[1], 0.0),
        );
        run.max_image_bend_px = run.max_image_bend_px.max(F_PX * bend);
    }
    // Converged onto the desired pose, not only the image.
    let residual = w_t_cs.inverse() * w_t_c;
    assert!(
        residual.translation.vector.norm() < 1e-4,
        "{run:?}: {residual}"
    );
    assert!(residual.rotation.angle() < 1e-4, "{run:?}: {residual}");
    run
}

#[test]
fn a_half_turn_about_the_optical_axis_converges_without_retreat() {
    // Thesis 3.3.1, second task: the 9-point (here 10-point) conrod 0.5 m
    // in front of the camera, face-on; the start is the goal turned by
    // 180 deg about the optical axis (t = 0: no parallax at all).
    for (name, points) in [("conrod", conrod()), ("tea box", tea_box())] {
        let target = centroid(&points);
        let w_t_cs = look_at(target + Vector3::new(0.0, 0.0, 0.5), target, 0.0);
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
        let w_t_c = w_t_cs * Isometry3::from_parts(Translation3::identity(), turn);
        let run = servo(&points, &w_t_cs, w_t_c, EXACT, DT_S, 400);
        eprintln!(
            "{name} 180 deg about the optical axis: {} steps of {DT_S} s (lambda {LAMBDA_PER_S}/s) \
             to {:.4} px; max optical-axis excursion {:.3} mm, max lateral path {:.1} mm, \
             {} planar-fit steps",
            run.steps,
            run.final_px,
            1e3 * run.max_axis_excursion_m,
            1e3 * run.max_path_deviation_m,
            run.planar_steps,
        );
        assert!(run.final_px < CONVERGED_PX, "{name}: {run:?}");
        // No camera retreat: IBVS backs off by decimetres here (Fig. 3.2).
        assert!(run.max_axis_excursion_m < 0.01, "{name}: {run:?}");
        assert!(
            run.planar_steps >= 1,
            "t = 0 at the start needs the planar fit"
        );
        if name == "conrod" {
            // The reference point near the centroid: the turn is nearly a
            // pure rotation, and the RMS error falls from the first step.
            assert!(run.max_path_deviation_m < 0.01, "{run:?}");
            assert!(run.max_rms_rise_px <= 0.0, "{run:?}");
        }
    }
}

#[test]
fn an_approach_with_out_of_plane_rotations_converges() {
    // Thesis 3.3.1, first task: from 0.8 m away and 25-35 deg off, to 0.45 m.
    for (name, points) in [("conrod", conrod()), ("tea box", tea_box())] {
        let target = centroid(&points);
        let w_t_cs = look_at(target + Vector3::new(0.02, -0.03, 0.45), target, 0.4);
        let eye = target + Vector3::new(0.35, 0.25, 0.65);
        let w_t_c = look_at(eye, target + Vector3::new(0.01, 0.01, 0.0), -0.2);
        let tilt = rotation_error_deg(&w_t_cs.rotation.into(), &w_t_c.rotation.into());
        let run = servo(&points, &w_t_cs, w_t_c, EXACT, DT_S, 400);
        // The reference point travels a straight image line (x, y decay
        // together at rate lambda) up to the Euler steps: the bend is first
        // order in the step, so it is checked on steps ten times shorter.
        let fine = servo(&points, &w_t_cs, w_t_c, EXACT, DT_S / 10.0, 4000);
        eprintln!(
            "{name} approach (rotation {tilt:.1} deg, {:.0} mm): {} steps to {:.4} px; \
             path off the straight line {:.1} mm, reference point off its {:.0} px image line \
             by {:.2} px ({:.2} px with {} s steps), {} planar-fit steps",
            1e3 * (w_t_cs.translation.vector - w_t_c.translation.vector).norm(),
            run.steps,
            run.final_px,
            1e3 * run.max_path_deviation_m,
            run.image_path_px,
            run.max_image_bend_px,
            fine.max_image_bend_px,
            DT_S / 10.0,
            run.planar_steps,
        );
        assert!(run.final_px < CONVERGED_PX, "{name}: {run:?}");
        // ... in about ln(e0 / e_end) / (lambda dt) steps: exponential.
        assert!(run.steps < 200, "{name}: {run:?}");
        assert!(
            fine.max_image_bend_px < 0.03 * fine.image_path_px,
            "{name}: {fine:?}"
        );
    }
}

#[test]
fn a_planar_target_converges_with_the_planar_method() {
    let points = planar_card();
    let target = centroid(&points);
    let w_t_cs = look_at(target + Vector3::new(0.0, 0.05, 0.5), target, 0.0);
    let w_t_c = look_at(target + Vector3::new(-0.2, 0.1, 0.7), target, 1.2);
    let run = servo(
        &points,
        &w_t_cs,
        w_t_c,
        (MethodChoice::Planar, 0.0),
        DT_S,
        400,
    );
    assert!(run.final_px < CONVERGED_PX, "{run:?}");
    assert_eq!(run.planar_steps, run.steps);
}

#[test]
fn with_the_process_tolerance_the_nearly_planar_conrod_converges_too() {
    // At 1 px the 8 mm deep conrod counts as planar most of the way: the
    // planar fit stands in for the virtual plane's H; the loop must still
    // reach the goal (the approximation vanishes with t).
    let points = conrod();
    let target = centroid(&points);
    let w_t_cs = look_at(target + Vector3::new(0.0, 0.0, 0.5), target, 0.0);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    let half_turn = w_t_cs * Isometry3::from_parts(Translation3::identity(), turn);
    let approach = look_at(target + Vector3::new(0.3, 0.2, 0.7), target, -0.2);
    for (task, start) in [("180 deg", half_turn), ("approach", approach)] {
        let run = servo(&points, &w_t_cs, start, ONE_PX, DT_S, 400);
        eprintln!(
            "conrod {task}, 1 px planar tolerance: {} steps to {:.4} px, {} planar-fit steps",
            run.steps, run.final_px, run.planar_steps,
        );
        assert!(run.final_px < CONVERGED_PX, "{task}: {run:?}");
        if task == "180 deg" {
            // The planar fit of the 8 mm deep conrod costs a little depth.
            eprintln!(
                "  max optical-axis excursion {:.3} mm",
                1e3 * run.max_axis_excursion_m
            );
            assert!(run.max_axis_excursion_m < 0.01, "{run:?}");
        }
    }
}

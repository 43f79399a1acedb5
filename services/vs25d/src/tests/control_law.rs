//! `Vs25dLaw` on hand-built runtime inputs: the arm of docs/DESIGN.md §6
//! looking at the conrod, the reference taught at the goal configuration.

use common::camera::CameraIntrinsics;
use common::geometry::pose_from_spec;
use common::msg::JointState;
use common::robot::{ArmModel, JointVector};
use common::trajectory::JointRef;
use controller::{ControlLaw, Frame, LawInput, LawOutcome};

use super::*;
use crate::control_law::{Vs25dGains, Vs25dLaw, Vs25dModel, plane_distance};
use crate::homography::MethodChoice;
use crate::servo::ChoiceRule;

/// Goal configuration of docs/DESIGN.md §6, rad.
const Q_GOAL: JointVector = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];
const DT_S: f64 = 0.1;

fn model() -> Vs25dModel {
    Vs25dModel {
        arm: ArmModel::crs_a465(),
        e_t_c: pose_from_spec([0.0, -0.085, 0.070], "Rz(90) Rx(-12.5)").expect("spec"),
        camera: CameraIntrinsics::thesis_xc_hr70(),
        object_points_m: conrod(),
    }
}

fn b_t_o() -> Isometry3<f64> {
    pose_from_spec([0.13, 0.46, 0.17], "Rz(135) Ry(10)").expect("spec")
}

fn gains(method: MethodChoice) -> Vs25dGains {
    Vs25dGains {
        lambda_per_s: 1.0,
        method,
        planar_tolerance_px: 1.0,
        min_translation_for_normal: 0.02,
        dls_kappa_max: 0.02,
        dls_eps: 0.04,
        min_features: 4,
    }
}

/// Pixels of every model point seen at configuration q.
fn pixels(m: &Vs25dModel, q: &JointVector) -> Vec<Option<[f64; 2]>> {
    let c_t_o = m.arm.camera_pose(q, &m.e_t_c).inverse() * b_t_o();
    m.object_points_m
        .iter()
        .map(|p| m.camera.project(&(c_t_o * p)))
        .collect()
}

fn frame(measured_px: Vec<Option<[f64; 2]>>, q: JointVector) -> Frame {
    Frame {
        measured_px,
        q_exposure_rad: q,
        origin_ns: 0,
        received_ns: 0,
        stamp_ns: 0,
        fresh: true,
    }
}

/// One law step at q on `measured` (pixels per model point).
fn step(
    law: &mut Vs25dLaw,
    q: JointVector,
    measured: Vec<Option<[f64; 2]>>,
    desired: &[Option<[f64; 2]>],
) -> LawOutcome {
    let joint_state = JointState {
        q_rad: q,
        ..JointState::default()
    };
    let frame = frame(measured, q);
    let input = LawInput {
        now_ns: 0,
        dt_s: DT_S,
        joint_state: &joint_state,
        reference: JointRef::at_rest(q),
        frame: &frame,
        desired_px: desired,
        pose: None,
    };
    law.step(&input).expect("no stop")
}

fn rms_px(a: &[Option<[f64; 2]>], b: &[Option<[f64; 2]>]) -> f64 {
    let (sum, n) = a
        .iter()
        .zip(b)
        .fold((0.0, 0), |(s, n), (p, q)| match (p, q) {
            (Some(p), Some(q)) => (s + (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2), n + 1),
            _ => (s, n),
        });
    (sum / n as f64).sqrt()
}

#[test]
fn the_law_moves_the_arm_so_that_the_image_error_decreases() {
    let m = model();
    let desired = pixels(&m, &Q_GOAL);
    assert!(desired.iter().all(Option::is_some));
    let mut law = Vs25dLaw::new(m.clone(), gains(MethodChoice::Auto), &desired).expect("taught");
    assert_eq!(law.name(), "vs25d");
    assert_eq!(law.min_features(), 4);
    // The taught view is the goal camera (exact pixels).
    let c_star_t_o = m.arm.camera_pose(&Q_GOAL, &m.e_t_c).inverse() * b_t_o();
    let taught = law.c_star_t_o();
    assert!((taught.translation.vector - c_star_t_o.translation.vector).norm() < 1e-6);
    let mut q: JointVector =
        std::array::from_fn(|i| Q_GOAL[i] + [0.03, -0.04, 0.05, 0.06, -0.05, 0.2][i]);
    let start = rms_px(&pixels(&m, &q), &desired);
    let mut last = start;
    for k in 0..40 {
        let measured = pixels(&m, &q);
        let LawOutcome::Move { qd_rad_s, report } = step(&mut law, q, measured.clone(), &desired)
        else {
            panic!("step {k}: no move");
        };
        assert_eq!(report.features_used, 10);
        // B.4: the first step by the second plane (or the prior normal of
        // the planar fit), every later one by the previous solution.
        let rule = law.last_diagnostics().expect("a step").rule;
        if k > 0 {
            assert!(
                matches!(rule, ChoiceRule::Nearest | ChoiceRule::Unique),
                "step {k}: {rule:?}"
            );
        }
        assert!((report.rms_px - rms_px(&measured, &desired)).abs() < 1e-9);
        if k == 0 {
            // d* of the plane chosen, as the taught view gives it.
            let d = law.d_star_m().expect("a plane");
            let (plane, _) = law.plane_and_reference().expect("a plane");
            let o_t_cs = c_star_t_o.inverse();
            let exact = truth(&o_t_cs, &o_t_cs, &m.object_points_m, plane).d_star;
            assert!((d - exact).abs() < 1e-6, "d* {d} vs {exact}");
        }
        for (qi, v) in q.iter_mut().zip(qd_rad_s) {
            *qi += v * DT_S;
        }
        let now = rms_px(&pixels(&m, &q), &desired);
        assert!(now < last, "step {k}: {last} -> {now} px");
        last = now;
    }
    // 40 steps of 0.1 s at lambda = 1/s: e^-4 ~ 2 %.
    eprintln!("Vs25dLaw on the arm: {start:.1} px -> {last:.3} px in 40 steps");
    assert!(last < 0.05 * start, "{start} -> {last}");
}

#[test]
fn degenerate_frames_wait_and_lost_features_are_skipped() {
    let m = model();
    let desired = pixels(&m, &Q_GOAL);
    let q: JointVector = std::array::from_fn(|i| Q_GOAL[i] + 0.02);
    let mut law =
        Vs25dLaw::new(m.clone(), gains(MethodChoice::VirtualParallax), &desired).expect("taught");
    assert_eq!(law.min_features(), 8, "the virtual parallax needs 8 points");
    // Seven features: too few for the virtual parallax.
    let mut measured = pixels(&m, &q);
    for p in measured.iter_mut().take(3) {
        *p = None;
    }
    let outcome = step(&mut law, q, measured, &desired);
    assert!(
        matches!(&outcome, LawOutcome::Wait { reason } if reason.contains("7 usable")),
        "{outcome:?}"
    );
    // A NaN pixel is skipped like a lost one, the step goes on.
    let mut law = Vs25dLaw::new(m.clone(), gains(MethodChoice::Auto), &desired).expect("taught");
    let mut measured = pixels(&m, &q);
    measured[5] = Some([f64::NAN, 200.0]);
    let LawOutcome::Move { qd_rad_s, report } = step(&mut law, q, measured, &desired) else {
        panic!("a move");
    };
    assert_eq!(report.features_used, 9);
    assert!(qd_rad_s.iter().all(|v| v.is_finite()));
    // A plane point lost: a new plane (and its d*), and the law goes on.
    let (plane, _) = law.plane_and_reference().expect("a plane");
    let mut measured = pixels(&m, &q);
    measured[plane[1]] = None;
    let outcome = step(&mut law, q, measured, &desired);
    assert!(matches!(outcome, LawOutcome::Move { .. }), "{outcome:?}");
    let (new_plane, _) = law.plane_and_reference().expect("a plane");
    assert!(!new_plane.contains(&plane[1]), "{new_plane:?}");
    // Every feature on one image line: no plane, a wait with the reason.
    let line: Vec<_> = (0..10)
        .map(|i| Some([100.0 + 10.0 * i as f64, 300.0]))
        .collect();
    let outcome = step(&mut law, q, line, &desired);
    assert!(matches!(outcome, LawOutcome::Wait { .. }), "{outcome:?}");
    // Nothing taught: no taught view, no law.
    let none = vec![None; 10];
    assert!(Vs25dLaw::new(m.clone(), gains(MethodChoice::Auto), &none).is_err());
    // d* is the plane's distance from the camera centre.
    let c_t_o = Isometry3::translation(0.1, 0.2, 0.5);
    let pts = planar_card();
    assert!((plane_distance(&c_t_o, &pts, [0, 1, 2]).expect("d") - 0.5).abs() < 1e-12);
    assert_eq!(plane_distance(&c_t_o, &pts, [0, 1, 99]), None);
    let line_pts = [
        Point3::origin(),
        Point3::new(0.1, 0.0, 0.0),
        Point3::new(0.2, 0.0, 0.0),
    ];
    assert_eq!(plane_distance(&c_t_o, &line_pts, [0, 1, 2]), None);
}

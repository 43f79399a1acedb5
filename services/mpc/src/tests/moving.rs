//! The prediction with a moving object (thesis 4.3): the horizon's
//! features against a forward simulation of the moving object, the drift a
//! still-object prediction makes, the gradient through the moving poses, and
//! the servo on a partly occluded object.

use common::robot::JointVector;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::scenario::{Q0, desired_px, model, qd_max, true_b_t_o};
use crate::cost::{FovBox, StepProblem, flatten, unflatten};
use crate::horizon::Horizon;
use crate::object_motion::ObjectTwist;
use crate::{MpcController, PredictionModel, StepInputs};

const DT_S: f64 = 0.1;

fn problem<'a>(
    horizon: &'a Horizon,
    m: &'a PredictionModel,
    b_t_o: &'a Isometry3<f64>,
    twist: Option<ObjectTwist>,
) -> StepProblem<'a> {
    let desired = desired_px();
    StepProblem {
        horizon,
        model: m,
        b_t_o,
        object_twist: twist,
        q_k: Q0,
        target_px: desired.iter().map(|p| Some(*p)).collect(),
        q_weight: 1.0,
        w_weight: 100.0,
        fov: FovBox {
            u_min_px: 20.0,
            u_max_px: 1004.0,
            v_min_px: 20.0,
            v_max_px: 748.0,
        },
        fov_penalty: 1e6,
    }
}

/// The model points in the base frame after `t_s`, integrated point by
/// point (Euler, small steps) from v_o + w_o x (p - origin): the observer's
/// motion model, independent of the closed form the prediction uses.
fn simulated_points(
    m: &PredictionModel,
    v: &Vector3<f64>,
    w: &Vector3<f64>,
    t_s: f64,
) -> Vec<Point3<f64>> {
    let steps = 20_000;
    let h = t_s / f64::from(steps);
    let start = true_b_t_o();
    m.object_points_m
        .iter()
        .map(|o_p| {
            let mut origin = start.translation.vector;
            let mut arm = start.rotation * o_p.coords;
            for _ in 0..steps {
                origin += v * h;
                arm = UnitQuaternion::from_scaled_axis(w * h) * arm;
            }
            Point3::from(origin + arm)
        })
        .collect()
}

fn project(m: &PredictionModel, q: &JointVector, points: &[Point3<f64>]) -> Vec<[f64; 2]> {
    let c_t_b = m.arm.camera_pose(q, &m.e_t_c).inverse();
    points
        .iter()
        .map(|p| m.camera.project(&(c_t_b * p)).expect("in front"))
        .collect()
}

#[test]
fn predicted_features_follow_the_moving_object_and_a_still_model_drifts() {
    let m = model();
    let b_t_o = true_b_t_o();
    let horizon = Horizon::new(5, 2, DT_S).expect("valid");
    // Translation only along the camera's x axis at q_k: seen from q_k a
    // still model drifts by f ku v t / z in u (z unchanged by the motion).
    let b_t_c = m.arm.camera_pose(&Q0, &m.e_t_c);
    let speed_m_s = 0.02;
    let v = b_t_c.rotation * Vector3::new(speed_m_s, 0.0, 0.0);
    let w = Vector3::new(0.05, -0.1, 0.15);
    let slide = ObjectTwist::from_base(&[v.x, v.y, v.z, 0.0, 0.0, 0.0]);
    let moving = problem(&horizon, &m, &b_t_o, slide);
    let still = problem(&horizon, &m, &b_t_o, None);
    let x: Vec<JointVector> = vec![Q0.map(|q| q + 0.01), Q0.map(|q| q + 0.02)];
    let with = moving.evaluate(&x).expect("projects");
    for (i, q) in with.positions.iter().enumerate() {
        let t = (i + 1) as f64 * DT_S;
        let truth = project(&m, q, &simulated_points(&m, &v, &Vector3::zeros(), t));
        for (j, (p, tr)) in with.features[i].iter().zip(&truth).enumerate() {
            let err = (p[0] - tr[0]).hypot(p[1] - tr[1]);
            assert!(err < 1e-6, "step {i} point {j}: {p:?} vs {tr:?}");
        }
    }
    let at_q0 = vec![Q0; 2];
    let with = moving.evaluate(&at_q0).expect("projects");
    let without = still.evaluate(&at_q0).expect("projects");
    let c = m.camera;
    for i in 0..horizon.np() {
        let t = (i + 1) as f64 * DT_S;
        for (j, o_p) in m.object_points_m.iter().enumerate() {
            let z_m = (b_t_c.inverse() * b_t_o * o_p).z;
            let drift = without.features[i][j][0] - with.features[i][j][0];
            let expected = -c.focal_m * c.ku_px_per_m * speed_m_s * t / z_m;
            assert!(
                (drift - expected).abs() < 1e-6 * expected.abs(),
                "step {i} point {j}: drift {drift:.4} px, expected {expected:.4} px"
            );
            // v does not move (the horizon's positions round at 1e-16 rad).
            assert!((without.features[i][j][1] - with.features[i][j][1]).abs() < 1e-9);
        }
    }
    // With rotation too, against the simulation; the hold start as well.
    let rotating = problem(
        &horizon,
        &m,
        &b_t_o,
        ObjectTwist::from_base(&[v.x, v.y, v.z, w.x, w.y, w.z]),
    );
    let with = rotating.evaluate(&x).expect("projects");
    let p_qk = m.features(&Q0, &b_t_o).expect("projects");
    let hold = rotating.evaluate_hold(&p_qk).expect("projects");
    for i in 0..horizon.np() {
        let t = (i + 1) as f64 * DT_S;
        let points = simulated_points(&m, &v, &w, t);
        for (pred, q) in [
            (&with.features[i], with.positions[i]),
            (&hold.features[i], Q0),
        ] {
            let truth = project(&m, &q, &points);
            for (p, tr) in pred.iter().zip(&truth) {
                assert!((p[0] - tr[0]).hypot(p[1] - tr[1]) < 1e-6, "{p:?} vs {tr:?}");
            }
        }
    }
}

#[test]
fn gradient_with_a_moving_object_matches_finite_differences() {
    let m = model();
    let b_t_o = true_b_t_o();
    for (np, nc) in [(5, 1), (4, 2)] {
        let horizon = Horizon::new(np, nc, DT_S).expect("valid");
        let twist = ObjectTwist::from_base(&[0.02, -0.01, 0.015, 0.1, -0.2, 0.15]);
        let p = problem(&horizon, &m, &b_t_o, twist);
        let x: Vec<JointVector> = (0..nc)
            .map(|k| Q0.map(|q| q + 0.01 * (k + 1) as f64))
            .collect();
        let lin = p.linearise(&x).expect("projects");
        let x0 = flatten(&x);
        let h = 1e-6;
        let mut worst = 0.0_f64;
        for k in 0..x0.len() {
            let (mut xp, mut xm) = (x0.clone(), x0.clone());
            xp[k] += h;
            xm[k] -= h;
            let cost = |x| p.evaluate(&unflatten(x)).expect("projects").cost;
            let fd = (cost(&xp) - cost(&xm)) / (2.0 * h);
            let err = (fd - lin.gradient[k]).abs() / (1.0 + fd.abs().max(lin.gradient[k].abs()));
            worst = worst.max(err);
        }
        assert!(worst < 1e-5, "np {np} nc {nc}: gradient mismatch {worst}");
        // The linearisation's features are the evaluation's.
        let e = p.evaluate(&x).expect("projects");
        for (lf, ef) in lin.features.iter().zip(&e.features) {
            assert_eq!(&lf.uv_px, ef);
        }
    }
}

/// Three of the ten features hidden for the whole run: the law servos on
/// the other seven and the hidden ones reach their goal too.
#[test]
fn a_partly_occluded_object_is_servoed_on_the_visible_features() {
    let m = model();
    let desired = desired_px();
    let config = super::scenario::config_6_5(DT_S);
    let mut ctrl = MpcController::new(&config, model(), qd_max(0.5)).expect("valid");
    let mut q = Q0;
    let hidden = [0, 4, 8];
    let mut below = 0;
    for _ in 0..600 {
        let measured: Vec<Option<[f64; 2]>> = m
            .features(&q, &true_b_t_o())
            .expect("in view")
            .into_iter()
            .enumerate()
            .map(|(j, p)| (!hidden.contains(&j)).then_some(p))
            .collect();
        let out = ctrl
            .step(&StepInputs {
                q_rad: q,
                measured_px: &measured,
                desired_px: &desired,
                b_t_o: &true_b_t_o(),
                extra_bounds: None,
                deadline_passed: None,
                object_twist: None,
                velocity_scale: 1.0,
            })
            .expect("step");
        q = out.q_target_rad;
        // Stop near the goal like the run's convergence rule: an exact
        // plant at the exact goal leaves the QP nothing to improve (Clarabel
        // then reports insufficient progress).
        below = if out.rms_px < 0.2 { below + 1 } else { 0 };
        if below >= 5 {
            break;
        }
    }
    let all = m.features(&q, &true_b_t_o()).expect("in view");
    let rms_all =
        crate::rms_px(&all.into_iter().map(Some).collect::<Vec<_>>(), &desired).expect("some");
    println!("7 of 10 features visible: all 10 end {rms_all:.3} px from the goal");
    assert!(rms_all < 0.5, "all features {rms_all:.2} px from the goal");
}

/// A reduced velocity scale bounds every planned step by the scaled limits.
#[test]
fn the_velocity_scale_bounds_the_plan() {
    let m = model();
    let desired = desired_px();
    let mut ctrl = MpcController::new(&super::scenario::config_6_5(DT_S), model(), qd_max(0.5))
        .expect("valid");
    let measured: Vec<_> = m
        .features(&Q0, &true_b_t_o())
        .expect("in view")
        .into_iter()
        .map(Some)
        .collect();
    let mut inputs = StepInputs {
        q_rad: Q0,
        measured_px: &measured,
        desired_px: &desired,
        b_t_o: &true_b_t_o(),
        extra_bounds: None,
        deadline_passed: None,
        object_twist: None,
        velocity_scale: 0.25,
    };
    let out = ctrl.step(&inputs).expect("step");
    let limit = qd_max(0.5).map(|v| v * 0.25 * DT_S);
    let mut prev = Q0;
    for q in &out.predicted_q_rad {
        for r in 0..6 {
            assert!(
                (q[r] - prev[r]).abs() <= limit[r] * (1.0 + 1e-6) + 1e-9,
                "joint {r}"
            );
        }
        prev = *q;
    }
    assert!(
        out.active.velocity_limit,
        "the far start saturates the scaled limit"
    );
    inputs.velocity_scale = 0.0;
    assert!(ctrl.step(&inputs).is_err(), "a zero scale is refused");
}

/// A slowly sliding object, the model pose refreshed each step: with the
/// twist in the prediction the servo lags the object less than without.
#[test]
fn the_twist_in_the_prediction_reduces_the_tracking_lag() {
    let m = model();
    let desired = desired_px();
    let v = Vector3::new(0.004, -0.003, 0.0);
    let twist = ObjectTwist::from_base(&[v.x, v.y, v.z, 0.0, 0.0, 0.0]);
    let lag = |use_twist: bool| {
        let config = super::scenario::config_6_5(DT_S);
        let mut ctrl = MpcController::new(&config, model(), qd_max(0.5)).expect("valid");
        let mut q = Q0;
        let mut tail = Vec::new();
        for k in 0..200 {
            let b_t_o = twist
                .expect("moving")
                .advance(&true_b_t_o(), k as f64 * DT_S);
            let measured: Vec<_> = m
                .features(&q, &b_t_o)
                .expect("in view")
                .into_iter()
                .map(Some)
                .collect();
            let out = ctrl
                .step(&StepInputs {
                    q_rad: q,
                    measured_px: &measured,
                    desired_px: &desired,
                    b_t_o: &b_t_o,
                    extra_bounds: None,
                    deadline_passed: None,
                    object_twist: twist.filter(|_| use_twist),
                    velocity_scale: 1.0,
                })
                .expect("step");
            q = out.q_target_rad;
            if k >= 150 {
                tail.push(out.rms_px);
            }
        }
        tail.iter().sum::<f64>() / tail.len() as f64
    };
    let (with, without) = (lag(true), lag(false));
    println!(
        "tracking a 5 mm/s slide: mean RMS {with:.3} px with the twist, {without:.3} px without"
    );
    assert!(with < 0.5 * without, "{with} px vs {without} px");
}

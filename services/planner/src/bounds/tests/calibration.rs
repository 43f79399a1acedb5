//! The calibration bias: propagated to first order correctly, bounded over
//! its tolerance set, and what makes the EKF-only box miss the true goals.

use super::*;
use crate::bounds::calibration::exact_deviation;
use common::camera::CameraIntrinsics;
use common::geometry::zyx_rate_matrix;
use common::pnp::{PnpSettings, pose_measurement, refine};
use nalgebra::{DMatrix, DVector, Point3, Vector6};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

const PIXEL_SIGMA_PX: f64 = 2.0;

fn tolerances() -> CalibrationTolerances {
    CalibrationTolerances {
        focal_rel: 0.02,
        principal_point_px: 5.0,
        e_t_c_translation_m: 0.003,
        e_t_c_rotation_rad: 0.5f64.to_radians(),
        object_point_m: 0.001,
    }
}

fn points(list: &[[f64; 3]]) -> Vec<Point3<f64>> {
    list.iter().map(|p| Point3::from(*p)).collect()
}

/// The conrod seen from the start pose by the true camera.
struct Observation {
    model: CalibrationModel,
    /// The truth: object pose, eTc, intrinsics, points.
    b_t_o: Isometry3<f64>,
    e_t_c: Isometry3<f64>,
    /// Model eTc, and the estimate through the model calibration.
    e_t_c_model: Isometry3<f64>,
    c_t_o_estimate: Isometry3<f64>,
    b_t_o_estimate: Isometry3<f64>,
    /// An EKF-like covariance of the estimate: pixel noise only, as an EKF
    /// fusing `frames` images reports it.
    covariance: Matrix6<f64>,
}

/// `true_points`: the scenario's measured-by-hand truth, or the model itself.
fn observe(frames: f64, tolerances: CalibrationTolerances, true_points: bool) -> Observation {
    let scenario = conrod();
    let arm = arm_of(&scenario);
    let q_obs = scenario.robot.q_start_rad;
    let e_t_c_model = pose(&scenario.model.e_t_c);
    // A couple of mm off the hand measurement.
    let e_t_c = e_t_c_model * Isometry3::translation(0.002, -0.0015, 0.0015);
    let b_t_o = pose(&scenario.truth.object_pose);
    let truth_camera: CameraIntrinsics = scenario.truth.camera;
    let model_camera: CameraIntrinsics = scenario.model.camera;
    assert!(
        (truth_camera.focal_m / model_camera.focal_m - 1.0).abs() > 0.014,
        "focal off by 1.4 %"
    );
    let c_t_o = arm.camera_pose(&q_obs, &e_t_c).inverse() * b_t_o;
    let model_points = points(&scenario.model.object_points_m);
    let truth_points = if true_points {
        points(&scenario.truth.object_points_m)
    } else {
        model_points.clone()
    };
    let features: Vec<Option<[f64; 2]>> = truth_points
        .iter()
        .map(|p| {
            truth_camera
                .project(&(c_t_o * p))
                .filter(|uv| truth_camera.visible(*uv, 0.0))
        })
        .collect();
    assert!(
        features.iter().all(Option::is_some),
        "every feature in view"
    );
    let settings = PnpSettings {
        max_iterations: 200,
        step_tolerance: 1e-13,
    };
    let estimate = refine(&c_t_o, &model_points, &features, &model_camera, &settings)
        .expect("pose from points")
        .c_t_o;
    // Information of the pose in (dp, dtheta), then in the EKF's (xyz, zyx).
    let mut information = Matrix6::zeros();
    for p in &model_points {
        let (_, j) = pose_measurement(&estimate, p, &model_camera).expect("in front");
        information += j.transpose() * j / (PIXEL_SIGMA_PX * PIXEL_SIGMA_PX);
    }
    let covariance_dtheta = (information * frames).try_inverse().expect("observable");
    let e_inv = zyx_rate_matrix(zyx_from_rotation(estimate.rotation))
        .try_inverse()
        .expect("off gimbal lock");
    let mut to_state = Matrix6::identity();
    to_state.fixed_view_mut::<3, 3>(3, 3).copy_from(&e_inv);
    let covariance = to_state * covariance_dtheta * to_state.transpose();
    Observation {
        model: CalibrationModel {
            intrinsics: model_camera,
            object_points_m: model_points,
            o_t_c_desired: pose(&scenario.teach.camera_in_object),
            tolerances,
        },
        b_t_o,
        e_t_c,
        e_t_c_model,
        c_t_o_estimate: estimate,
        b_t_o_estimate: arm.camera_pose(&q_obs, &e_t_c_model) * estimate,
        covariance: (covariance + covariance.transpose()) * 0.5,
    }
}

#[test]
fn calibration_sensitivity_matches_central_differences() {
    let obs = observe(1.0, tolerances(), true);
    let delta = calibration_delta(&obs.c_t_o_estimate, &obs.model).expect("observable");
    let a = &delta.sensitivity;
    assert_eq!(a.ncols(), 9 + 3 * obs.model.object_points_m.len());
    for k in 0..a.ncols() {
        // Steps small against each parameter's scale (1, px, m, rad, m).
        let h = if (1..3).contains(&k) { 1e-4 } else { 1e-6 };
        let mut c = DVector::zeros(a.ncols());
        c[k] = h;
        let plus = exact_deviation(&obs.c_t_o_estimate, &obs.model, &c).expect("solves");
        let minus = exact_deviation(&obs.c_t_o_estimate, &obs.model, &(-c)).expect("solves");
        let fd = (plus.to_vector() - minus.to_vector()) / (2.0 * h);
        let column: Vector6<f64> = a.column(k).into_owned().fixed_rows::<6>(0).into_owned();
        let error = (column - fd).amax();
        assert!(
            error < 1e-4 * column.amax().max(1e-3),
            "parameter {k}: {column} vs {fd}"
        );
    }
}

#[test]
fn calibration_bound_holds_over_the_tolerance_set() {
    // Exact deviations for errors drawn inside the tolerance balls, many on
    // their surfaces, must stay inside the bound.
    let obs = observe(1.0, tolerances(), true);
    let delta = calibration_delta(&obs.c_t_o_estimate, &obs.model).expect("observable");
    let bound = delta.bound.to_vector();
    let t = tolerances();
    let mut rng = StdRng::seed_from_u64(14);
    let ball = |dim: usize, radius: f64, rng: &mut StdRng| {
        let v = DVector::from_fn(dim, |_, _| StandardNormal.sample(rng));
        let scale: f64 = if rng.random_bool(0.5) {
            1.0
        } else {
            rng.random_range(0.0..1.0)
        };
        v.normalize() * radius * scale
    };
    let n = obs.model.object_points_m.len();
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let mut c = DVector::zeros(9 + 3 * n);
        c[0] = t.focal_rel * rng.random_range(-1.0..=1.0);
        c.rows_mut(1, 2)
            .copy_from(&ball(2, t.principal_point_px, &mut rng));
        c.rows_mut(3, 3)
            .copy_from(&ball(3, t.e_t_c_translation_m, &mut rng));
        c.rows_mut(6, 3)
            .copy_from(&ball(3, t.e_t_c_rotation_rad, &mut rng));
        for i in 0..n {
            c.rows_mut(9 + 3 * i, 3)
                .copy_from(&ball(3, t.object_point_m, &mut rng));
        }
        let d = exact_deviation(&obs.c_t_o_estimate, &obs.model, &c)
            .expect("solves")
            .to_vector();
        for i in 0..6 {
            assert!(
                d[i].abs() <= bound[i],
                "parameter {i}: {} > {}",
                d[i],
                bound[i]
            );
            worst = worst.max(d[i].abs() / bound[i]);
        }
    }
    eprintln!(
        "calibration bound: linear {:?}, evaluated {:?}, bound {:?}; largest sampled share {worst:.3}",
        delta.linear, delta.evaluated, delta.bound
    );
}

#[test]
fn calibration_aware_delta_contains_the_true_goals_and_ekf_only_does_not() {
    // The camera's focal length 1.4 % and its principal point 4 px off (the
    // scenario's truth), eTc 2.9 mm off; the model points exact, within a
    // 0.1 mm tolerance. (With the scenario's 0.7 mm point errors the
    // worst-case tilt of the small, nearly planar conrod seen from 0.41 m
    // reaches 15 deg, and the box leaves the workspace.) The EKF fused 300
    // frames (10 s) of the static object: its covariance reflects pixel
    // noise only, and is small, as the audit found.
    let tolerances = CalibrationTolerances {
        object_point_m: 1e-4,
        ..tolerances()
    };
    let obs = observe(300.0, tolerances, false);
    let scenario = conrod();
    let arm = arm_of(&scenario);
    let o_t_c = obs.model.o_t_c_desired;
    let flange = goal_flange_pose(&obs.b_t_o_estimate, &o_t_c, &obs.e_t_c_model);
    let q_goal = nearest_solution(&arm, &flange, &scenario.robot.q_start_rad);
    let goal = ClosedLoopGoal::new(arm, obs.b_t_o_estimate, o_t_c, obs.e_t_c_model, q_goal)
        .expect("a valid nominal goal");
    let ekf = EkfPose {
        c_t_o: obs.c_t_o_estimate,
        covariance: obs.covariance,
        k_sigma: 3.0,
    };
    let ekf_delta = UncertaintySource::Ekf(ekf).pose_delta().expect("valid");
    let combined = UncertaintySource::EkfWithCalibration {
        ekf,
        calibration: obs.model.clone(),
    }
    .pose_delta()
    .expect("valid");
    let options = NonlinearOptions::default();
    let ekf_bounds = goal
        .nonlinear_bounds(&ekf_delta, &options)
        .expect("defined");
    let combined_bounds = goal.nonlinear_bounds(&combined, &options).expect("defined");

    // The true goals: the true camera at oTc* on the true object, which
    // differs from the estimate by the calibration bias plus EKF noise
    // (drawn from its covariance, within its 3 sigma box).
    let noise = ekf.deviation_covariance().expect("valid");
    let cholesky = DMatrix::from_fn(6, 6, |i, j| {
        noise[(i, j)] + if i == j { 1e-18 } else { 0.0 }
    })
    .cholesky()
    .expect("positive definite")
    .l();
    let mut rng = StdRng::seed_from_u64(25);
    let (mut samples, mut out_ekf, mut out_combined) = (0, 0, 0);
    while samples < 200 {
        let z = DVector::from_fn(6, |_, _| StandardNormal.sample(&mut rng));
        let n =
            PoseDeviation::from_vector(&Vector6::from_iterator((&cholesky * z).iter().copied()));
        if !ekf_delta.contains(&n) {
            continue;
        }
        samples += 1;
        let truth = obs.b_t_o * n.to_isometry();
        let q = goal
            .goal_for_flange(&goal_flange_pose(&truth, &o_t_c, &obs.e_t_c))
            .expect("reachable");
        out_ekf += usize::from(!ekf_bounds.contains(&q));
        out_combined += usize::from(!combined_bounds.contains(&q));
    }
    let bias = PoseDeviation::from_isometry(&(obs.b_t_o_estimate.inverse() * obs.b_t_o));
    eprintln!(
        "calibration: object-pose bias {bias:?}; EKF-only delta {ekf_delta:?}; combined {combined:?}; \
         of {samples} true goals {out_ekf} outside the EKF-only bounds, {out_combined} outside the combined"
    );
    assert_eq!(out_combined, 0);
    assert!(out_ekf > samples / 2, "{out_ekf} of {samples}");
}

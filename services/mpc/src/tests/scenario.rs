//! The thesis 6.5 setting: true and estimated conrod pose, Table 6.4 points,
//! Table 6.1 intrinsics, model eTc, and a kinematic plant q_{k+1} = q(1|k).

use common::camera::CameraIntrinsics;
use common::config::MpcConfig;
use common::geometry::{rx, rz, txyz};
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Point3};

use crate::{MpcController, PredictionModel, StepInputs};

pub const Q0: JointVector = [2.533, 1.066, -2.572, -0.656, -1.624, -1.609];
pub const QD: JointVector = [2.485, 0.794, -2.922, -1.223, -1.113, -2.125];
/// Table 6.3, rad/s.
#[allow(clippy::approx_constant, reason = "the table's 3.14 rad/s")]
pub const QD_MAX_TABLE_RAD_S: JointVector = [3.14, 3.14, 3.14, 2.99, 3.02, 2.99];

fn deg(d: f64) -> f64 {
    d.to_radians()
}

pub fn true_b_t_o() -> Isometry3<f64> {
    txyz(-0.28, 0.51, 0.14) * rz(deg(145.0)) * rx(deg(-55.0))
}

pub fn estimated_b_t_o() -> Isometry3<f64> {
    txyz(-0.30, 0.50, 0.15) * rz(deg(135.0)) * rx(deg(-45.0))
}

pub fn model() -> PredictionModel {
    let pts = common::thesis::CONROD_POINTS_M;
    PredictionModel {
        arm: ArmModel::crs_a465(),
        camera: CameraIntrinsics::thesis_xc_hr70(),
        e_t_c: txyz(0.0, -0.085, 0.070) * rz(deg(90.0)) * rx(deg(-12.5)),
        object_points_m: pts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
    }
}

/// 6.5 tuning: Np = 5, Nc = 1, Q = I, W = 2500 I, with the given dt.
pub fn config_6_5(dt_s: f64) -> MpcConfig {
    MpcConfig {
        horizon_np: 5,
        horizon_nc: 1,
        dt_s,
        w_weight: 2500.0,
        ..MpcConfig::default()
    }
}

pub fn qd_max(scale: f64) -> JointVector {
    QD_MAX_TABLE_RAD_S.map(|v| v * scale)
}

/// Reference features: the model points at QD seen with the TRUE pose.
pub fn desired_px() -> Vec<[f64; 2]> {
    model()
        .features(&QD, &true_b_t_o())
        .expect("goal view projects")
}

/// Result of a closed-loop run.
#[derive(Debug)]
pub struct Run {
    pub steps: usize,
    pub rms_px: Vec<f64>,
    pub q_final: JointVector,
    /// Steps whose plan left the FOV margin (elastic slack in use).
    pub slack_steps: usize,
}

/// Closed loop on the kinematic plant: measured features are rendered with
/// the true pose; the controller's model uses `b_t_o_model`. Every plan is
/// checked against joint and velocity limits. Stops after `hold` steps below
/// `stop_rms_px` or after `max_steps`.
pub fn run(
    config: &MpcConfig,
    scale: f64,
    q_start: JointVector,
    b_t_o_model: &Isometry3<f64>,
    max_steps: usize,
    stop_rms_px: f64,
) -> Run {
    let scene = Scene {
        true_b_t_o: true_b_t_o(),
        desired_px: desired_px(),
    };
    run_scene(
        &scene,
        config,
        scale,
        q_start,
        b_t_o_model,
        max_steps,
        stop_rms_px,
    )
}

/// The true object pose and the reference features of a closed-loop test.
pub struct Scene {
    pub true_b_t_o: Isometry3<f64>,
    pub desired_px: Vec<[f64; 2]>,
}

/// [`run`] on another scene (e.g. the conrod experiment of 6.9).
pub fn run_scene(
    scene: &Scene,
    config: &MpcConfig,
    scale: f64,
    q_start: JointVector,
    b_t_o_model: &Isometry3<f64>,
    max_steps: usize,
    stop_rms_px: f64,
) -> Run {
    let truth = model();
    let desired = scene.desired_px.clone();
    let qd_max = qd_max(scale);
    let mut ctrl = MpcController::new(config, model(), qd_max).expect("valid controller");
    let limits = *truth.arm.limits();
    let dt = config.dt_s;
    let mut q = q_start;
    let mut rms = Vec::new();
    let mut below = 0;
    let mut slack_steps = 0;
    for _ in 0..max_steps {
        let measured: Vec<Option<[f64; 2]>> = truth
            .features(&q, &scene.true_b_t_o)
            .expect("plant sees the object")
            .into_iter()
            .map(Some)
            .collect();
        let out = ctrl
            .step(&StepInputs {
                q_rad: q,
                measured_px: &measured,
                desired_px: &desired,
                b_t_o: b_t_o_model,
                extra_bounds: None,
                object_twist: None,
                velocity_scale: 1.0,
                deadline_passed: None,
            })
            .expect("step succeeds");
        rms.push(out.rms_px);
        slack_steps += usize::from(out.active.fov_slack);
        let mut prev = q;
        for qi in &out.predicted_q_rad {
            // Up to the QP's feasibility tolerance (1e-8 relative).
            let inside = (0..6).all(|r| {
                qi[r] >= limits.q_min_rad[r] - 1e-9 && qi[r] <= limits.q_max_rad[r] + 1e-9
            });
            assert!(inside, "plan outside joint limits: {qi:?}");
            for r in 0..6 {
                let dq = (qi[r] - prev[r]).abs();
                assert!(
                    dq <= qd_max[r] * dt * (1.0 + 1e-6) + 1e-9,
                    "joint {r} step {dq} > {}",
                    qd_max[r] * dt
                );
            }
            prev = *qi;
        }
        q = out.q_target_rad;
        below = if out.rms_px < stop_rms_px {
            below + 1
        } else {
            0
        };
        if below >= 5 {
            break;
        }
    }
    Run {
        steps: rms.len(),
        rms_px: rms,
        q_final: q,
        slack_steps,
    }
}

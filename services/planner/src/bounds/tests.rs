//! Tests of the closed-loop bounds on the conrod scene of config/conrod.toml.

mod calibration;
mod dcc;
mod monte_carlo;

use super::*;
use common::campaign::Perturbation;
use common::config::Scenario;
use common::geometry::{rotation_from_zyx, theta_r_from_rotation, zyx_from_rotation};
use common::robot::{ArmModel, JointLimits, JointVector};
use nalgebra::{Isometry3, Matrix6, Translation3};
use std::path::Path;

pub(super) fn conrod() -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
    Scenario::load(&file).expect("config/conrod.toml loads")
}

pub(super) fn pose(spec: &common::config::PoseSpec) -> Isometry3<f64> {
    spec.to_isometry().expect("scenario poses parse")
}

pub(super) fn arm_of(scenario: &Scenario) -> ArmModel {
    let limits = JointLimits {
        q_min_rad: scenario.robot.q_min_rad,
        q_max_rad: scenario.robot.q_max_rad,
    };
    ArmModel::new(*ArmModel::crs_a465().dh(), limits).expect("A465 with the scenario's limits")
}

/// The in-limit IK solution of `b_t_e` nearest `q_near`: the branch the
/// closed loop from the start reaches.
pub(super) fn nearest_solution(
    arm: &ArmModel,
    b_t_e: &Isometry3<f64>,
    q_near: &JointVector,
) -> JointVector {
    let distance = |q: &JointVector| (0..6).map(|j| (q[j] - q_near[j]).abs()).fold(0.0, f64::max);
    arm.inverse_kinematics(b_t_e)
        .into_iter()
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
        .expect("the goal is reachable")
}

/// The campaign's situation: the true object pose as the estimate it is
/// perturbed about, the teach pose, the true eTc (the camera that closes
/// the loop), and the goal on the branch nearest the start.
pub(super) fn campaign_goal() -> ClosedLoopGoal {
    let scenario = conrod();
    let arm = arm_of(&scenario);
    let (b_t_o, o_t_c, e_t_c) = (
        pose(&scenario.truth.object_pose),
        pose(&scenario.teach.camera_in_object),
        pose(&scenario.truth.e_t_c),
    );
    let q_goal = nearest_solution(
        &arm,
        &goal_flange_pose(&b_t_o, &o_t_c, &e_t_c),
        &scenario.robot.q_start_rad,
    );
    ClosedLoopGoal::new(arm, b_t_o, o_t_c, e_t_c, q_goal).expect("a valid nominal goal")
}

/// The planner's view before any observation: the model's (ball-park)
/// object pose, the teach pose and the hand-measured eTc. Unlike the
/// campaign's goal, every goal of the full 6.7.4 box is reachable from it.
pub(super) fn planner_goal() -> ClosedLoopGoal {
    let scenario = conrod();
    let arm = arm_of(&scenario);
    let (b_t_o, o_t_c, e_t_c) = (
        pose(&scenario.model.object_pose),
        pose(&scenario.teach.camera_in_object),
        pose(&scenario.model.e_t_c),
    );
    let q_goal = nearest_solution(
        &arm,
        &goal_flange_pose(&b_t_o, &o_t_c, &e_t_c),
        &scenario.robot.q_start_rad,
    );
    ClosedLoopGoal::new(arm, b_t_o, o_t_c, e_t_c, q_goal).expect("a valid nominal goal")
}

#[test]
fn nominal_goal_is_the_documented_teach_configuration() {
    // docs/DESIGN.md: the teach pose is reached at about this q on the truth.
    let goal = campaign_goal();
    let documented = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];
    let q = goal.q_goal_rad();
    for j in 0..6 {
        assert!((q[j] - documented[j]).abs() < 2e-3, "joint {j}: {q:?}");
    }
    let at_zero = goal.goal_at(&PoseDeviation::ZERO).expect("defined");
    assert!(
        (0..6).all(|j| (at_zero[j] - q[j]).abs() < 1e-12),
        "{at_zero:?}"
    );
}

#[test]
fn deviation_matches_the_campaign_perturbation() {
    // The campaign applies T' = T Txyz(d) Rz Ry Rx through the scenario
    // notation; the bounds must describe the same poses.
    let scenario = conrod();
    let truth = &scenario.truth.object_pose;
    for seed in 0..20 {
        let p = Perturbation::sample("thesis-6.7.4", seed).expect("known perturbation");
        let applied = pose(&p.apply(truth).expect("applies"));
        let ours = pose(truth) * PoseDeviation::from_perturbation(&p).to_isometry();
        assert!((applied.translation.vector - ours.translation.vector).norm() < 1e-12);
        assert!(theta_r_from_rotation(applied.rotation.inverse() * ours.rotation).norm() < 1e-12);
    }
    let d = PoseDeviation {
        xyz_m: [0.01, -0.02, 0.03],
        zyx_rad: [0.3, -0.2, 0.1],
    };
    let round = PoseDeviation::from_isometry(&d.to_isometry());
    assert!((round.to_vector() - d.to_vector()).amax() < 1e-12);
}

#[test]
fn goal_jacobian_matches_central_differences() {
    let goal = campaign_goal();
    let h = 1e-6;
    let delta = PoseDelta::thesis_6_7_4().to_vector();
    // At the nominal (the eq. 6.51 Jacobian) and at deviations inside the box.
    for fraction in [
        [0.0; 6],
        [0.5, -0.3, 0.8, -0.6, 0.4, 0.9],
        [-1.0, 1.0, -1.0, 1.0, -1.0, 1.0],
    ] {
        let d =
            PoseDeviation::from_vector(&delta.component_mul(&nalgebra::Vector6::from(fraction)));
        let (q, g) = goal.goal_jacobian_at(&d).expect("defined in the box");
        let mut fd = Matrix6::zeros();
        for k in 0..6 {
            let mut plus = d.to_vector();
            let mut minus = d.to_vector();
            plus[k] += h;
            minus[k] -= h;
            let qp = goal
                .goal_at(&PoseDeviation::from_vector(&plus))
                .expect("defined");
            let qm = goal
                .goal_at(&PoseDeviation::from_vector(&minus))
                .expect("defined");
            let difference = nalgebra::Vector6::from(qp) - nalgebra::Vector6::from(qm);
            fd.set_column(k, &(difference / (2.0 * h)));
        }
        let error = (g - fd).amax();
        assert!(
            error < 1e-6 * g.amax().max(1.0),
            "{fraction:?}: {error}\n{g}\n{fd}"
        );
        assert!(q.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn ekf_deviation_jacobian_matches_central_differences() {
    // EKF states (xyz, zyx of cTo) -> deviation parameters of cTo^-1 cTo'.
    let c_t_o = Isometry3::from_parts(
        Translation3::new(0.02, -0.03, 0.4),
        rotation_from_zyx([2.5, 0.4, -2.8]),
    );
    let ekf = EkfPose {
        c_t_o,
        covariance: Matrix6::identity(),
        k_sigma: 3.0,
    };
    let g = ekf.deviation_jacobian();
    let state = |x: &nalgebra::Vector6<f64>| {
        Isometry3::from_parts(
            Translation3::new(x[0], x[1], x[2]),
            rotation_from_zyx([x[3], x[4], x[5]]),
        )
    };
    let t = c_t_o.translation.vector;
    let a = zyx_from_rotation(c_t_o.rotation);
    let x0 = nalgebra::Vector6::new(t.x, t.y, t.z, a[0], a[1], a[2]);
    let h = 1e-6;
    for k in 0..6 {
        let (mut plus, mut minus) = (x0, x0);
        plus[k] += h;
        minus[k] -= h;
        let dp = PoseDeviation::from_isometry(&(c_t_o.inverse() * state(&plus))).to_vector();
        let dm = PoseDeviation::from_isometry(&(c_t_o.inverse() * state(&minus))).to_vector();
        let column = (dp - dm) / (2.0 * h);
        assert!(
            (g.column(k) - column).amax() < 1e-8,
            "state {k}: {column} vs {}",
            g.column(k)
        );
    }
    // k sigma of the marginals: a diagonal covariance in the object frame.
    let p = ekf.deviation_covariance().expect("valid");
    let delta = ekf.pose_delta().expect("valid").to_vector();
    for i in 0..6 {
        assert!(
            (delta[i] - 3.0 * p[(i, i)].sqrt()).abs() < 1e-12,
            "parameter {i}"
        );
    }
}

#[test]
fn bad_input_is_an_error() {
    let invalid =
        |r: Result<PoseDelta, BoundsError>| matches!(r, Err(BoundsError::InvalidInput { .. }));
    assert!(invalid(PoseDelta::new([f64::NAN, 0.0, 0.0], [0.0; 3])));
    assert!(invalid(PoseDelta::new([0.0; 3], [0.0, -0.1, 0.0])));
    assert!(invalid(PoseDelta::new([0.0; 3], [0.0, 0.0, f64::INFINITY])));
    assert!(invalid(PoseDelta::thesis_6_7_4().scaled(-1.0)));
    assert!(PoseDelta::new([0.0; 3], [0.0; 3]).is_ok());

    let scenario = conrod();
    let goal = campaign_goal();
    let (b_t_o, o_t_c, e_t_c) = (
        pose(&scenario.truth.object_pose),
        pose(&scenario.teach.camera_in_object),
        pose(&scenario.truth.e_t_c),
    );
    let arm = arm_of(&scenario);
    let mut q = goal.q_goal_rad();
    q[2] = f64::NAN;
    assert!(matches!(
        ClosedLoopGoal::new(arm.clone(), b_t_o, o_t_c, e_t_c, q),
        Err(BoundsError::InvalidInput { .. })
    ));
    let nan_pose = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        ClosedLoopGoal::new(arm.clone(), nan_pose, o_t_c, e_t_c, goal.q_goal_rad()),
        Err(BoundsError::InvalidInput { .. })
    ));
    // A configuration that is not an IK solution of the goal.
    let mut off = goal.q_goal_rad();
    off[0] += 0.01;
    assert!(matches!(
        ClosedLoopGoal::new(arm, b_t_o, o_t_c, e_t_c, off),
        Err(BoundsError::GoalMismatch { .. })
    ));
    let options = NonlinearOptions {
        margin_rad: -1e-3,
        ..NonlinearOptions::default()
    };
    assert!(matches!(
        goal.nonlinear_bounds(&PoseDelta::thesis_6_7_4(), &options),
        Err(BoundsError::InvalidInput { .. })
    ));
    let mut covariance = Matrix6::identity() * 1e-6;
    covariance[(2, 2)] = -1e-6;
    let ekf = EkfPose {
        c_t_o: Isometry3::translation(0.0, 0.0, 0.4),
        covariance,
        k_sigma: 3.0,
    };
    assert!(matches!(
        UncertaintySource::Ekf(ekf).pose_delta(),
        Err(BoundsError::InvalidInput { .. })
    ));
    let ekf = EkfPose {
        k_sigma: f64::NAN,
        covariance: Matrix6::identity(),
        ..ekf
    };
    assert!(matches!(
        UncertaintySource::Ekf(ekf).pose_delta(),
        Err(BoundsError::InvalidInput { .. })
    ));
}

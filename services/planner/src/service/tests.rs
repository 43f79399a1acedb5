//! The planning service's answers on the conrod scene's model side: a plan
//! whose every piece holds, and one status and reason line for each kind of
//! request that cannot be planned.

use std::path::Path;

use common::config::{CollisionConfig, Scenario};
use common::msg::{PlanRequest, Pose, plan_status, plan_uncertainty, read_text};
use dcc::CollisionModel;

use super::{PlannerModel, answer};
use crate::ik_selection::Roi;
use crate::model_side::ModelSide;
use crate::prm::{JointMetric, PrmOptions, Roadmap, SweepBound};

fn load(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config")
        .join(name);
    Scenario::load(&path).unwrap_or_else(|e| panic!("config/{name}: {e}"))
}

fn scenario() -> Scenario {
    load("conrod.toml")
}

fn planner(collision: CollisionModel) -> PlannerModel {
    planner_with(collision, 150)
}

fn planner_with(collision: CollisionModel, vertex_samples: usize) -> PlannerModel {
    let s = scenario();
    let options = PrmOptions {
        vertex_samples,
        neighbours: 8,
        connect_neighbours: 8,
        metric: JointMetric::SweepWeightedM { max_edge_m: 1.5 },
        bisection_depth: 5,
        bound: SweepBound::PerPartSegment,
        region: None,
    };
    let roadmap = Roadmap::build(&collision, &options, 11).expect("roadmap");
    let side = ModelSide::from_scenario(&s).expect("model side");
    let roi = Roi::from_image(&s.model.camera, s.model.mpc.fov_margin_px).expect("ROI");
    PlannerModel::new(
        side,
        collision,
        roadmap,
        roi,
        1.0,
        crate::bounds::CalibrationTolerances::HAND_MEASURED,
    )
}

fn conrod_model() -> CollisionModel {
    CollisionModel::new(&scenario().model.collision).expect("geometry")
}

/// The conrod task: from the start, to the taught view of the model pose,
/// robust to `delta` (xyz m, zyx rad).
fn request(delta: [f64; 6]) -> PlanRequest {
    let s = scenario();
    PlanRequest {
        q_start_rad: s.robot.q_start_rad,
        b_t_o: Pose::from_isometry(&s.model.object_pose.to_isometry().expect("bTo")),
        o_t_c_desired: Pose::from_isometry(&s.teach.camera_in_object.to_isometry().expect("oTc")),
        uncertainty: plan_uncertainty::CONFIGURED,
        delta,
        ..PlanRequest::default()
    }
}

const SMALL: [f64; 6] = [0.0005, 0.0005, 0.0005, 0.002, 0.002, 0.002];

#[test]
fn the_conrod_task_is_planned_with_a_certified_path_and_goal_box() {
    let p = planner(conrod_model());
    let r = answer(&p, &request(SMALL));
    let why = read_text(&r.reason);
    assert_eq!(r.status, plan_status::PLANNED, "{why}");
    let n = r.waypoints as usize;
    assert!(n >= 2, "{why}");
    let path = &r.path_rad[..n];
    assert_eq!(path[0], request(SMALL).q_start_rad);
    assert_eq!(path[n - 1], r.q_goal_rad);
    for w in path.windows(2) {
        assert!(p.roadmap.segment_certified(&w[0], &w[1]), "{w:?}");
    }
    // Goal inside the bounds inside the certified box (eq. 6.60).
    for j in 0..6 {
        let (lo, hi) = (r.bounds_min_rad[j], r.bounds_max_rad[j]);
        assert!(lo <= r.q_goal_rad[j] && r.q_goal_rad[j] <= hi, "joint {j}");
        assert!(
            r.box_min_rad[j] <= lo && hi <= r.box_max_rad[j],
            "joint {j}"
        );
    }
    // The goal reaches the taught view.
    let s = scenario();
    let b_t_c = p.side.arm.camera_pose(&r.q_goal_rad, &p.side.e_t_c);
    let want = s.model.object_pose.to_isometry().expect("bTo")
        * s.teach.camera_in_object.to_isometry().expect("oTc");
    assert!((b_t_c.translation.vector - want.translation.vector).norm() < 1e-6);
}

#[test]
fn malformed_requests_are_refused_with_what_is_wrong() {
    let p = planner(conrod_model());
    let mut nan = request(SMALL);
    nan.q_start_rad[2] = f64::NAN;
    let r = answer(&p, &nan);
    assert_eq!(r.status, plan_status::BAD_REQUEST);
    assert!(
        read_text(&r.reason).contains("q_start_rad"),
        "{}",
        read_text(&r.reason)
    );
    assert_eq!(r.waypoints, 0);
    let mut code = request(SMALL);
    code.uncertainty = 9;
    let r = answer(&p, &code);
    assert_eq!(r.status, plan_status::BAD_REQUEST);
    assert!(read_text(&r.reason).contains("uncertainty = 9"));
    let mut negative = request(SMALL);
    negative.delta[0] = -0.01;
    assert_eq!(answer(&p, &negative).status, plan_status::BAD_REQUEST);
    let mut pose = request(SMALL);
    pose.b_t_o.zyx_rad[1] = f64::INFINITY;
    assert_eq!(answer(&p, &pose).status, plan_status::BAD_REQUEST);
}

#[test]
fn an_object_out_of_reach_is_unreachable() {
    let p = planner(conrod_model());
    let mut far = request(SMALL);
    far.b_t_o.xyz_m = [2.5, 0.0, 0.2];
    let r = answer(&p, &far);
    assert_eq!(
        r.status,
        plan_status::UNREACHABLE,
        "{}",
        read_text(&r.reason)
    );
}

#[test]
fn a_block_where_the_camera_must_be_is_a_virtual_collision_at_the_goal() {
    let s = scenario();
    let goal_camera = s.model.object_pose.to_isometry().expect("bTo")
        * s.teach.camera_in_object.to_isometry().expect("oTc");
    let mut cfg: CollisionConfig = s.model.collision.clone();
    let mut block = CollisionConfig::default().obstacles[0].clone();
    block.name = "block".into();
    block.size_m = [0.12, 0.12, 0.12];
    let c = goal_camera.translation.vector;
    block.pose.xyz_m = [c.x, c.y, c.z];
    block.pose.rot_deg = String::new();
    block.excluded_parts.clear();
    cfg.obstacles.push(block);
    let p = planner(CollisionModel::new(&cfg).expect("geometry"));
    let r = answer(&p, &request(SMALL));
    assert_eq!(
        r.status,
        plan_status::GOAL_IN_COLLISION,
        "{}",
        read_text(&r.reason)
    );
    assert!(read_text(&r.reason).contains("virtual collision"));
}

#[test]
fn the_thesis_spread_around_this_goal_is_too_uncertain_to_plan_blind() {
    // 3 sigma of 6.7.4 sweeps the arm through more than the goal's clearance.
    let p = planner(conrod_model());
    let spread = [
        0.025,
        0.025,
        0.05,
        20f64.to_radians(),
        20f64.to_radians(),
        10f64.to_radians(),
    ];
    let r = answer(&p, &request(spread));
    assert_eq!(
        r.status,
        plan_status::POSE_TOO_UNCERTAIN,
        "{}",
        read_text(&r.reason)
    );
    assert!(read_text(&r.reason).starts_with("pose too uncertain"));
}

/// config/blocked.toml: the bar refuses the direct segment to the taught
/// view, and the roadmap goes around it, every segment certified.
#[test]
fn the_blocked_route_is_planned_around_the_bar() {
    let blocked = CollisionModel::new(&load("blocked.toml").model.collision).expect("geometry");
    let p = planner_with(blocked, 600);
    let r = answer(&p, &request(SMALL));
    let why = read_text(&r.reason);
    assert_eq!(r.status, plan_status::PLANNED, "{why}");
    let n = r.waypoints as usize;
    assert!(
        !p.roadmap
            .segment_certified(&r.path_rad[0], &r.path_rad[n - 1]),
        "the bar does not block the direct segment"
    );
    assert!(n >= 3, "{why}");
    for w in r.path_rad[..n].windows(2) {
        assert!(p.roadmap.segment_certified(&w[0], &w[1]), "{w:?}");
    }
}

/// Where the MPC stops in front of the bar of config/blocked.toml (a
/// recorded run's plan start), and the observer's estimate there.
const BLOCKED_STOP: [f64; 6] = [1.68495, 1.24094, -2.69311, -0.06164, -1.67312, 0.40753];
const BLOCKED_ESTIMATE: Pose = Pose {
    xyz_m: [0.13488, 0.46990, 0.17505],
    zyx_rad: [2.37651, 0.16504, -0.02697],
};

/// From the stop near the bar, a path that keeps the object in the ROI:
/// the roadmap alone has none (its vertices ignore the object), the view
/// samples of the query supply it. Every segment passes the DCC and the DVC.
#[test]
fn from_the_stop_at_the_bar_a_path_in_view_goes_around_it() {
    let blocked = load("blocked.toml");
    let collision = CollisionModel::new(&blocked.model.collision).expect("geometry");
    let p = planner_with(collision, 600);
    let mut r = request(SMALL);
    r.q_start_rad = BLOCKED_STOP;
    r.b_t_o = BLOCKED_ESTIMATE;
    r.keep_visible = 1;
    r.uncertainty = plan_uncertainty::EKF_WITH_CALIBRATION;
    let mut covariance = [0.0; 36];
    for (i, sigma) in [3e-4, 3e-4, 1e-3, 4e-3, 1e-2, 1e-2].iter().enumerate() {
        covariance[7 * i] = sigma * sigma;
    }
    r.covariance = covariance;
    let answer_ = answer(&p, &r);
    let why = read_text(&answer_.reason);
    // The calibration tolerances leave no certifiable goal box on this
    // small, nearly planar object; the path itself is still answered.
    assert!(
        answer_.status == plan_status::PLANNED || answer_.status == plan_status::POSE_TOO_UNCERTAIN,
        "{why}"
    );
    let n = answer_.waypoints as usize;
    assert!(n >= 3, "{why}");
    assert_eq!(answer_.path_rad[0], BLOCKED_STOP);
    let dvc = p
        .side
        .visibility_check(&BLOCKED_ESTIMATE.to_isometry(), &p.roi, super::DVC_NEAR_M)
        .expect("DVC");
    assert!(
        !p.roadmap
            .segment_certified_deep(&BLOCKED_STOP, &answer_.q_goal_rad)
    );
    for w in answer_.path_rad[..n].windows(2) {
        assert!(p.roadmap.segment_certified_deep(&w[0], &w[1]), "{w:?}");
        let visible = dvc.certify_segment(&w[0], &w[1]).expect("DVC answers");
        assert!(visible.is_certified(), "{w:?}");
    }
    let without_samples = p.roadmap.query(
        &BLOCKED_STOP,
        &answer_.q_goal_rad,
        &crate::prm::VisibilityRequirement::KeepInView(&dvc),
    );
    assert!(
        without_samples.is_err(),
        "the roadmap alone keeps it in view"
    );
}

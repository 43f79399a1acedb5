//! The answer to one `{ns}/planning/plan` request (docs/DESIGN.md §4
//! (messages)): the goal configuration chosen among the IK solutions of the
//! desired view (5.4), a roadmap path to it whose every segment the DCC
//! certifies, and the visibility check (DVC) on it when asked (5.5); then
//! the closed-loop bounds of the goal under the request's pose uncertainty
//! and the collision-free goal box the servoing continues in (6.7.2-6.7.5,
//! eqs. 6.51-6.61). Pure: the roadmap is built once by the caller.

use common::msg::Joints;
use common::msg::{
    MAX_PATH_WAYPOINTS, PlanRequest, PlanResponse, plan_status, plan_uncertainty, write_text,
};
use dcc::CollisionModel;
use dcc::DynamicCollisionCheck;
use nalgebra::{Isometry3, Matrix6, Point3, Vector3};

use crate::bounds::{
    CalibrationModel, CalibrationTolerances, Certification, ClosedLoopGoal, EkfPose,
    NonlinearOptions, PoseDelta, UncertaintySource, certify_closed_loop,
};
use crate::dvc::DvcCheck;
use crate::ik_selection::{
    IkClass, IkSelection, NoSolution, Roi, Scene, SelectionOptions, select_most_visible,
};
use crate::model_side::ModelSide;
use crate::prm::{QueryError, Roadmap, VisibilityRequirement};
use crate::view_samples::{ViewSampling, view_configurations};
use crate::virtual_ibvs::joint_distance_rad;

/// Points nearer the camera than this are not "in view" for the DVC, m.
const DVC_NEAR_M: f64 = 0.02;

/// What the planner believes of the world (the scenario's model side).
pub struct PlannerModel {
    /// Arm, camera, eTc and object points (the request brings the poses).
    pub side: ModelSide,
    pub collision: CollisionModel,
    pub roadmap: Roadmap,
    /// The image region the object must stay in (5.10-5.11).
    pub roi: Roi,
    /// The goal box may grow to this factor of the bounds (eq. 6.60).
    pub max_box_growth: f64,
    /// How far the model's calibration may be off, for
    /// `plan_uncertainty::EKF_WITH_CALIBRATION` requests.
    pub calibration: CalibrationTolerances,
}

impl PlannerModel {
    /// The planner on the scenario's model side.
    pub fn new(
        side: ModelSide,
        collision: CollisionModel,
        roadmap: Roadmap,
        roi: Roi,
        max_box_growth: f64,
        calibration: CalibrationTolerances,
    ) -> Self {
        PlannerModel {
            side,
            collision,
            roadmap,
            roi,
            max_box_growth,
            calibration,
        }
    }
}

/// Answers `request` (never panics: a malformed one is `BAD_REQUEST`).
/// A `POSE_TOO_UNCERTAIN` answer keeps its certified path and bounds (only
/// the goal box is missing): a controller may follow it and servo under its
/// per-step collision check.
pub fn answer(model: &PlannerModel, request: &PlanRequest) -> PlanResponse {
    let mut response = PlanResponse {
        request_seq: request.header.seq,
        ..PlanResponse::default()
    };
    match plan(model, request, &mut response) {
        Ok(why) => {
            response.status = plan_status::PLANNED;
            write_text(&mut response.reason, &why);
        }
        Err((status, why)) => {
            response.status = status;
            if status != plan_status::POSE_TOO_UNCERTAIN {
                response.waypoints = 0;
            }
            write_text(&mut response.reason, &why);
        }
    }
    response
}

type Refusal = (u32, String);

fn bad(why: impl Into<String>) -> Refusal {
    (plan_status::BAD_REQUEST, why.into())
}

fn plan(
    model: &PlannerModel,
    request: &PlanRequest,
    response: &mut PlanResponse,
) -> Result<String, Refusal> {
    validate(request)?;
    let b_t_o = request.b_t_o.to_isometry();
    let o_t_c_desired = request.o_t_c_desired.to_isometry();
    let q_start = request.q_start_rad;
    let keep_visible = request.keep_visible != 0;
    let selection = choose_goal(model, &b_t_o, &o_t_c_desired, &q_start)?;
    let goal = pick(&selection, &q_start, keep_visible)?;
    let q_goal = selection.candidates[goal].q_rad;
    response.q_goal_rad = q_goal;

    let dvc;
    let path = if keep_visible {
        dvc = model
            .side
            .visibility_check(&b_t_o, &model.roi, DVC_NEAR_M)
            .map_err(|e| bad(format!("visibility check: {e}")))?;
        let visibility = VisibilityRequirement::KeepInView(&dvc);
        // The roadmap alone first (cheap); its vertices rarely see the
        // object, so on no path the query is repeated with view samples.
        match model.roadmap.query(&q_start, &q_goal, &visibility) {
            Err(QueryError::NoPath { .. }) => {
                let extra = seeing_configurations(
                    model,
                    &dvc,
                    &b_t_o,
                    &q_start,
                    &q_goal,
                    request.header.seq,
                );
                model
                    .roadmap
                    .query_with(&q_start, &q_goal, &visibility, &extra)
            }
            other => other,
        }
    } else {
        model
            .roadmap
            .query(&q_start, &q_goal, &VisibilityRequirement::Ignore)
    }
    .map_err(|e| refuse_query(&e))?;
    if path.waypoints_rad.len() > MAX_PATH_WAYPOINTS {
        return Err((
            plan_status::NO_PATH,
            format!(
                "the path has {} waypoints, at most {MAX_PATH_WAYPOINTS} fit a response",
                path.waypoints_rad.len()
            ),
        ));
    }
    for (slot, q) in response.path_rad.iter_mut().zip(&path.waypoints_rad) {
        *slot = *q;
    }
    response.waypoints = path.waypoints_rad.len() as u32;

    let delta = uncertainty(model, request)?;
    let closed_loop = ClosedLoopGoal::new(
        model.side.arm.clone(),
        b_t_o,
        o_t_c_desired,
        model.side.e_t_c,
        q_goal,
    )
    .map_err(|e| bad(format!("closed-loop goal: {e}")))?;
    let (certification, bounds) = certify_closed_loop(
        &closed_loop,
        &delta,
        &model.collision,
        &NonlinearOptions::default(),
        model.max_box_growth,
    )
    .map_err(|e| bad(format!("closed-loop bounds: {e}")))?;
    if let Some(b) = &bounds {
        response.bounds_min_rad = b.lower_rad;
        response.bounds_max_rad = b.upper_rad;
    }
    match certification {
        Certification::Certified(dcc_box) => {
            response.box_min_rad = dcc_box.certified.lower_rad;
            response.box_max_rad = dcc_box.certified.upper_rad;
        }
        Certification::PoseTooUncertain { reason } => {
            return Err((
                plan_status::POSE_TOO_UNCERTAIN,
                format!("pose too uncertain: {reason}"),
            ));
        }
    }
    Ok(format!(
        "IK solution {} of {}, {} waypoints{}",
        selection.candidates[goal].solution_index + 1,
        selection.geometric_solutions,
        response.waypoints,
        if keep_visible { ", kept in view" } else { "" }
    ))
}

/// Configurations that see the object around the start-goal camera line,
/// free and in view (`view_samples`): the visible vertices of this query.
fn seeing_configurations(
    model: &PlannerModel,
    dvc: &DvcCheck,
    b_t_o: &Isometry3<f64>,
    q_start: &Joints,
    q_goal: &Joints,
    seed: u64,
) -> Vec<Joints> {
    let points = model.side.points_in_base_m(b_t_o);
    let centroid =
        points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / points.len().max(1) as f64;
    let sampling = ViewSampling {
        seed,
        ..ViewSampling::default()
    };
    let arm = &model.side.arm;
    view_configurations(
        arm,
        &model.side.e_t_c,
        &Point3::from(centroid),
        q_start,
        q_goal,
        &sampling,
        |q| {
            arm.limits().contains(q)
                && model.collision.usable_distance_m(q) > 0.0
                && dvc
                    .margin(q)
                    .is_ok_and(|m| m.margin_m > dvc.config().tolerance_m)
        },
    )
}

fn validate(request: &PlanRequest) -> Result<(), Refusal> {
    let finite = |what: &str, values: &[f64]| {
        values
            .iter()
            .all(|v| v.is_finite())
            .then_some(())
            .ok_or_else(|| bad(format!("{what} is not finite")))
    };
    finite("q_start_rad", &request.q_start_rad)?;
    finite(
        "b_t_o",
        &[request.b_t_o.xyz_m, request.b_t_o.zyx_rad].concat(),
    )?;
    finite(
        "o_t_c_desired",
        &[request.o_t_c_desired.xyz_m, request.o_t_c_desired.zyx_rad].concat(),
    )?;
    if request.keep_visible > 1 {
        return Err(bad(format!(
            "keep_visible = {}, expected 0 or 1",
            request.keep_visible
        )));
    }
    match request.uncertainty {
        plan_uncertainty::CONFIGURED => finite("delta", &request.delta),
        plan_uncertainty::EKF | plan_uncertainty::EKF_WITH_CALIBRATION => {
            finite("covariance", &request.covariance)?;
            finite("k_sigma", &[request.k_sigma])
        }
        other => Err(bad(format!(
            "uncertainty = {other}, expected {} (configured), {} (EKF) or {} (EKF with calibration)",
            plan_uncertainty::CONFIGURED,
            plan_uncertainty::EKF,
            plan_uncertainty::EKF_WITH_CALIBRATION
        ))),
    }
}

fn choose_goal(
    model: &PlannerModel,
    b_t_o: &Isometry3<f64>,
    o_t_c_desired: &Isometry3<f64>,
    q_start: &[f64; 6],
) -> Result<IkSelection, Refusal> {
    let scene = Scene {
        arm: &model.side.arm,
        camera: &model.side.camera,
        e_t_c: &model.side.e_t_c,
        b_t_o,
        o_points_m: &model.side.object_points_m,
    };
    let options = SelectionOptions {
        trace_infeasible: false,
        ..SelectionOptions::default()
    };
    select_most_visible(
        &scene,
        &model.collision,
        q_start,
        &o_t_c_desired.inverse(),
        &model.roi,
        &options,
    )
    .map_err(|e| bad(format!("IK selection: {e}")))
}

/// The most robustly visible feasible solution (eq. 5.9) when one keeps the
/// object in view; otherwise, unless visibility is required, the feasible
/// one nearest the start in joint space.
fn pick(selection: &IkSelection, q_start: &[f64; 6], keep_visible: bool) -> Result<usize, Refusal> {
    match selection.choice {
        Ok(k) => Ok(k),
        Err(NoSolution::Unreachable) => Err((
            plan_status::UNREACHABLE,
            NoSolution::Unreachable.to_string(),
        )),
        Err(NoSolution::AllOutOfLimits) => Err((
            plan_status::UNREACHABLE,
            NoSolution::AllOutOfLimits.to_string(),
        )),
        Err(NoSolution::AllInCollision) => Err((
            plan_status::GOAL_IN_COLLISION,
            "virtual collision at the goal: every in-limit IK solution is in collision".into(),
        )),
        Err(why @ NoSolution::NoneContinuouslyVisible) if keep_visible => {
            Err((plan_status::NO_PATH, why.to_string()))
        }
        Err(NoSolution::NoneContinuouslyVisible) => selection
            .candidates
            .iter()
            .enumerate()
            .filter(|(_, c)| matches!(c.class, IkClass::Feasible { .. }))
            .map(|(k, c)| (k, joint_distance_rad(&c.q_rad, q_start)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
            .ok_or((plan_status::UNREACHABLE, "no feasible IK solution".into())),
    }
}

fn refuse_query(e: &QueryError) -> Refusal {
    let status = match e {
        QueryError::NonFinite { .. } => plan_status::BAD_REQUEST,
        QueryError::OutOfLimits { .. } => plan_status::UNREACHABLE,
        QueryError::InCollision { .. } => plan_status::GOAL_IN_COLLISION,
        _ => plan_status::NO_PATH,
    };
    (status, format!("roadmap: {e}"))
}

fn uncertainty(model: &PlannerModel, request: &PlanRequest) -> Result<PoseDelta, Refusal> {
    let ekf = || EkfPose {
        c_t_o: model
            .side
            .arm
            .camera_pose(&request.q_start_rad, &model.side.e_t_c)
            .inverse()
            * request.b_t_o.to_isometry(),
        covariance: Matrix6::from_row_slice(&request.covariance),
        k_sigma: request.k_sigma,
    };
    let source = match request.uncertainty {
        plan_uncertainty::EKF => UncertaintySource::Ekf(ekf()),
        plan_uncertainty::EKF_WITH_CALIBRATION => UncertaintySource::EkfWithCalibration {
            ekf: ekf(),
            calibration: CalibrationModel {
                intrinsics: model.side.camera,
                object_points_m: model.side.object_points_m.clone(),
                o_t_c_desired: request.o_t_c_desired.to_isometry(),
                tolerances: model.calibration,
            },
        },
        _ => {
            let [x, y, z, a, b, c] = request.delta;
            UncertaintySource::Configured(
                PoseDelta::new([x, y, z], [a, b, c]).map_err(|e| bad(format!("delta: {e}")))?,
            )
        }
    };
    source
        .pose_delta()
        .map_err(|e| bad(format!("uncertainty: {e}")))
}

#[cfg(test)]
mod tests;

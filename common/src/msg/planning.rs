//! `{ns}/planning/plan`: request-response between a controller (or a
//! sequencer) and the planner (thesis ch. 5, 6.7; docs/DESIGN.md §4 (messages)).

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

use super::{Header, Joints, Pose, TEXT_BYTES};

/// Most waypoints a [`PlanResponse`] carries (start and goal included).
pub const MAX_PATH_WAYPOINTS: usize = 32;

/// Codes of [`PlanRequest::uncertainty`]: where the pose uncertainty box
/// the goal must be robust to comes from.
pub mod plan_uncertainty {
    /// `delta` as given (a box on the object frame's xyz, m, and z-y-x
    /// angles, rad).
    pub const CONFIGURED: u32 = 0;
    /// `k_sigma` standard deviations of `covariance` (the EKF's cTo block).
    pub const EKF: u32 = 1;
    /// The EKF's box plus the planner's calibration tolerances propagated
    /// to the pose (the EKF alone is overconfident by the calibration bias).
    pub const EKF_WITH_CALIBRATION: u32 = 2;
}

/// Codes of [`PlanResponse::status`].
pub mod plan_status {
    /// `path_rad` leads to `q_goal_rad`; every segment is certified.
    pub const PLANNED: u32 = 0;
    /// No IK solution of the goal within the joint limits.
    pub const UNREACHABLE: u32 = 1;
    /// Every in-limit IK solution of the goal is in collision.
    pub const GOAL_IN_COLLISION: u32 = 2;
    /// No certified path within the planner's budget.
    pub const NO_PATH: u32 = 3;
    /// The closed-loop bounds leave the joint limits or no collision-free
    /// box contains them (eq. 6.60).
    pub const POSE_TOO_UNCERTAIN: u32 = 4;
    /// The request was malformed (non-finite values, bad codes).
    pub const BAD_REQUEST: u32 = 5;

    /// Short name of a status, for logs.
    pub fn name(status: u32) -> &'static str {
        match status {
            PLANNED => "planned",
            UNREACHABLE => "unreachable",
            GOAL_IN_COLLISION => "goal in collision",
            NO_PATH => "no path",
            POSE_TOO_UNCERTAIN => "pose too uncertain",
            BAD_REQUEST => "bad request",
            _ => "unknown",
        }
    }
}

/// Request on `{ns}/planning/plan`.
#[derive(Debug, Clone, Copy, ZeroCopySend, PlacementDefault, Serialize, Deserialize)]
#[type_name("cavs::PlanRequest")]
#[repr(C)]
pub struct PlanRequest {
    pub header: Header,
    /// Where the arm is, rad.
    pub q_start_rad: Joints,
    /// The object pose estimate in the base frame, bTo.
    pub b_t_o: Pose,
    /// The desired camera pose in the object frame, oTc (the taught view).
    pub o_t_c_desired: Pose,
    /// One of [`plan_uncertainty`].
    pub uncertainty: u32,
    /// 1: every segment must also keep the object in the ROI (DVC).
    pub keep_visible: u32,
    /// `CONFIGURED`: half widths of the box (xyz m, zyx rad).
    pub delta: [f64; 6],
    /// `EKF*`: 6 x 6 covariance of cTo (xyz, zyx; row-major) and the sigmas.
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
    pub k_sigma: f64,
}

impl Default for PlanRequest {
    fn default() -> Self {
        PlanRequest {
            header: Header::default(),
            q_start_rad: [0.0; 6],
            b_t_o: Pose::default(),
            o_t_c_desired: Pose::default(),
            uncertainty: plan_uncertainty::CONFIGURED,
            keep_visible: 0,
            delta: [0.0; 6],
            covariance: [0.0; 36],
            k_sigma: 3.0,
        }
    }
}

/// Response on `{ns}/planning/plan`.
#[derive(Debug, Clone, Copy, ZeroCopySend, PlacementDefault, Serialize, Deserialize)]
#[type_name("cavs::PlanResponse")]
#[repr(C)]
pub struct PlanResponse {
    pub header: Header,
    /// `header.seq` of the request answered.
    pub request_seq: u64,
    /// One of [`plan_status`].
    pub status: u32,
    /// Used entries of `path_rad`.
    pub waypoints: u32,
    /// The chosen goal configuration (thesis 5.4), rad.
    pub q_goal_rad: Joints,
    /// q_start, ..., q_goal: linear joint segments, each certified.
    #[serde(with = "BigArray")]
    pub path_rad: [Joints; MAX_PATH_WAYPOINTS],
    /// Nonlinear bounds of the closed-loop goal (eqs. 6.52-6.59), rad.
    pub bounds_min_rad: Joints,
    pub bounds_max_rad: Joints,
    /// The certified collision-free goal box (eq. 6.60), rad: the joint
    /// bounds of the servoing after the planned motion (eq. 6.61).
    pub box_min_rad: Joints,
    pub box_max_rad: Joints,
    /// Why, in one line (also on success: what was planned).
    #[serde(with = "BigArray")]
    pub reason: [u8; TEXT_BYTES],
}

impl Default for PlanResponse {
    fn default() -> Self {
        PlanResponse {
            header: Header::default(),
            request_seq: 0,
            status: plan_status::BAD_REQUEST,
            waypoints: 0,
            q_goal_rad: [f64::NAN; 6],
            path_rad: [[f64::NAN; 6]; MAX_PATH_WAYPOINTS],
            bounds_min_rad: [f64::NAN; 6],
            bounds_max_rad: [f64::NAN; 6],
            box_min_rad: [f64::NAN; 6],
            box_max_rad: [f64::NAN; 6],
            reason: [0; TEXT_BYTES],
        }
    }
}

/// `{ns}/planning/path`: a plan the controller starts to follow, published
/// once per plan so that the record (and the report) holds what was executed.
/// Segment i runs from `path_rad[i]` to `path_rad[i + 1]` as one rest-to-rest
/// joint segment of `segment_duration_s[i]`; `header.stamp_ns` is when the
/// first one was commanded.
#[derive(Debug, Clone, Copy, ZeroCopySend, PlacementDefault, Serialize, Deserialize)]
#[type_name("cavs::PlannedPath")]
#[repr(C)]
pub struct PlannedPath {
    pub header: Header,
    /// 1 for the run's first plan, then 2, ...
    pub plan: u32,
    /// [`plan_status`] of the answer followed (`PLANNED`, or
    /// `POSE_TOO_UNCERTAIN`: a path without a certified goal box).
    pub status: u32,
    /// Used entries of `path_rad`.
    pub waypoints: u32,
    /// 1 when `box_*` is the certified goal box the servoing continues in.
    pub box_certified: u32,
    pub q_goal_rad: Joints,
    #[serde(with = "BigArray")]
    pub path_rad: [Joints; MAX_PATH_WAYPOINTS],
    /// Duration of each segment, s (`waypoints - 1` used).
    #[serde(with = "BigArray")]
    pub segment_duration_s: [f64; MAX_PATH_WAYPOINTS],
    pub bounds_min_rad: Joints,
    pub bounds_max_rad: Joints,
    pub box_min_rad: Joints,
    pub box_max_rad: Joints,
}

impl Default for PlannedPath {
    fn default() -> Self {
        PlannedPath {
            header: Header::default(),
            plan: 0,
            status: plan_status::BAD_REQUEST,
            waypoints: 0,
            box_certified: 0,
            q_goal_rad: [f64::NAN; 6],
            path_rad: [[f64::NAN; 6]; MAX_PATH_WAYPOINTS],
            segment_duration_s: [f64::NAN; MAX_PATH_WAYPOINTS],
            bounds_min_rad: [f64::NAN; 6],
            bounds_max_rad: [f64::NAN; 6],
            box_min_rad: [f64::NAN; 6],
            box_max_rad: [f64::NAN; 6],
        }
    }
}

impl PlannedPath {
    /// The used waypoints.
    pub fn waypoints_rad(&self) -> &[Joints] {
        let n = (self.waypoints as usize).min(MAX_PATH_WAYPOINTS);
        &self.path_rad[..n]
    }
}

//! Plan-then-servo without the bus (thesis 6.7.5): what the controller asks
//! the planner, how it turns the planned waypoints into joint-server
//! segments, and the joint box it servos in afterwards.
//!
//! The request carries the observer's estimate of the object (the rough
//! pose can be 45 deg off, docs/DESIGN.md §12) and the taught view oTc*,
//! recovered from the reference features by PnP on the model, as the
//! controller side knows nothing else of the desired pose.

use common::msg::{Joints, PlanRequest, Pose, PoseEstimate, plan_uncertainty};
use common::pnp::taught_view;
use common::trajectory::{CommandLimits, SegmentCommand, rest_to_rest_command};
use nalgebra::Isometry3;

use crate::{JointBox, PredictionModel};

/// The desired camera pose in the object frame, oTc*, from the reference
/// features `desired_px` (one per model point) by PnP on the model
/// (`common::pnp::taught_view`). `guesses` are candidate cTo*.
pub fn desired_view(
    model: &PredictionModel,
    desired_px: &[[f64; 2]],
    guesses: &[Isometry3<f64>],
) -> Result<Isometry3<f64>, String> {
    let features: Vec<Option<[f64; 2]>> = desired_px.iter().copied().map(Some).collect();
    taught_view(&model.object_points_m, &model.camera, &features, guesses)
}

/// What the planner is asked from `q_start_rad` (at rest).
#[derive(Debug, Clone, Copy)]
pub struct PlanAsk {
    pub o_t_c_desired: Isometry3<f64>,
    /// Keep the object in the ROI along the path (DVC, 5.5.3).
    pub keep_visible: bool,
    /// Sigmas of the EKF covariance in the pose box.
    pub k_sigma: f64,
    /// Add the planner's calibration tolerances to the EKF box
    /// (`EKF_WITH_CALIBRATION`; without: `EKF`, overconfident by the
    /// calibration bias, docs/DESIGN.md §9).
    pub with_calibration: bool,
}

impl PlanAsk {
    /// The request from the observer's `estimate`, robust to its covariance
    /// plus the planner's calibration tolerances (the EKF alone is
    /// overconfident by the calibration bias).
    pub fn request(&self, q_start_rad: &Joints, estimate: &PoseEstimate) -> PlanRequest {
        let mut covariance = [0.0; 36];
        for r in 0..6 {
            covariance[6 * r..6 * r + 6].copy_from_slice(&estimate.covariance[12 * r..12 * r + 6]);
        }
        PlanRequest {
            q_start_rad: *q_start_rad,
            b_t_o: estimate.b_t_o,
            o_t_c_desired: Pose::from_isometry(&self.o_t_c_desired),
            uncertainty: if self.with_calibration {
                plan_uncertainty::EKF_WITH_CALIBRATION
            } else {
                plan_uncertainty::EKF
            },
            keep_visible: u32::from(self.keep_visible),
            covariance,
            k_sigma: self.k_sigma,
            ..PlanRequest::default()
        }
    }
}

/// One rest-to-rest segment of a path and where it ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSegment {
    pub command: SegmentCommand,
    /// Index of the planner's waypoint this piece leads towards.
    pub waypoint: usize,
}

/// The waypoints as rest-to-rest joint segments within `limits`, each at
/// most `max_segment_s` long (a longer one is cut into equal pieces along
/// the same straight joint line, so the certified segment is kept).
pub fn path_segments(
    waypoints_rad: &[Joints],
    limits: &CommandLimits,
    min_segment_s: f64,
    max_segment_s: f64,
) -> Result<Vec<PathSegment>, String> {
    if !(min_segment_s > 0.0 && max_segment_s >= min_segment_s) {
        return Err(format!(
            "segment durations {min_segment_s}..{max_segment_s} s: expected 0 < min <= max"
        ));
    }
    let mut out = Vec::new();
    for (i, w) in waypoints_rad.windows(2).enumerate() {
        let (from, to) = (&w[0], &w[1]);
        let whole = rest_to_rest_command(from, to, min_segment_s, limits)
            .ok_or_else(|| format!("waypoint {}: not a segment within the limits", i + 1))?;
        let pieces = (whole.duration_s / max_segment_s).ceil().max(1.0) as usize;
        let mut start = *from;
        for p in 1..=pieces {
            let s = p as f64 / pieces as f64;
            let end: Joints = if p == pieces {
                *to
            } else {
                core::array::from_fn(|j| from[j] + s * (to[j] - from[j]))
            };
            let command = rest_to_rest_command(&start, &end, min_segment_s, limits)
                .ok_or_else(|| format!("waypoint {}: piece {p} not within the limits", i + 1))?;
            out.push(PathSegment {
                command,
                waypoint: i + 1,
            });
            start = end;
        }
    }
    Ok(out)
}

/// The box both `a` and `b` allow, `None` if they do not overlap.
pub fn intersect(a: &JointBox, b: &JointBox) -> Option<JointBox> {
    let q_min_rad: Joints = core::array::from_fn(|j| a.q_min_rad[j].max(b.q_min_rad[j]));
    let q_max_rad: Joints = core::array::from_fn(|j| a.q_max_rad[j].min(b.q_max_rad[j]));
    (0..6)
        .all(|j| q_min_rad[j] <= q_max_rad[j])
        .then_some(JointBox {
            q_min_rad,
            q_max_rad,
        })
}

/// True if `q_rad` lies in `b`.
pub fn contains(b: &JointBox, q_rad: &Joints) -> bool {
    (0..6).all(|j| b.q_min_rad[j] <= q_rad[j] && q_rad[j] <= b.q_max_rad[j])
}

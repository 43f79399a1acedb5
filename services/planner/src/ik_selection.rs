//! Choosing among the closed-form inverse-kinematic solutions of the desired
//! camera pose by robust visibility (thesis 5.3-5.4.1, eqs. 5.1-5.11).
//!
//! The desired flange pose (eq. 5.6) has up to eight geometric IK solutions
//! (eqs. 5.4-5.5). Each is classified at the goal against the joint limits and
//! the collision model, and the linear joint interpolation from the start to
//! it is traced in the image (eqs. 5.7-5.8). The visibility margin is the
//! smallest distance of any object point to the ROI border along the way
//! (the inner min of eq. 5.9), negative when the ROI constraints 5.10-5.11 are
//! violated. The selection is the feasible, continuously visible solution with
//! the largest margin (the argmax of eq. 5.9).
//!
//! Only the goal configuration is collision-checked here: the motion towards
//! it still needs the dynamic collision check (thesis 5.5.2).

mod sampling;
mod types;

#[cfg(test)]
mod tests;

pub use sampling::trace_visibility;
pub use types::{
    IkCandidate, IkClass, IkSelection, IkSelectionError, NoSolution, Roi, Scene, SelectionOptions,
    Visibility,
};

use common::robot::{ArmModel, JointVector};
use dcc::CollisionModel;
use nalgebra::{Isometry3, Point3, Vector3};
use std::f64::consts::TAU;

/// Joint values this close outside a limit still count as inside (and are
/// snapped onto it): the IK's rounding must not turn a solution on a limit
/// into a violation.
const LIMIT_SNAP_RAD: f64 = 1e-12;

/// (bTe)_desired = bTo (cTo)_desired^-1 (eTc)^-1: eq. 5.6 with the object pose
/// bTo of eq. 5.1 (the estimate, already in the base frame).
pub fn desired_flange_pose(
    b_t_o: &Isometry3<f64>,
    c_t_o_desired: &Isometry3<f64>,
    e_t_c: &Isometry3<f64>,
) -> Isometry3<f64> {
    b_t_o * c_t_o_desired.inverse() * e_t_c.inverse()
}

/// bTo = f_robot(q) eTc cTo: eqs. 5.1 and 5.3, the object pose seen at q.
pub fn object_pose_from_view(
    arm: &ArmModel,
    q_rad: &JointVector,
    e_t_c: &Isometry3<f64>,
    c_t_o: &Isometry3<f64>,
) -> Isometry3<f64> {
    arm.camera_pose(q_rad, e_t_c) * c_t_o
}

/// The 8 corners of an oriented bounding box (thesis Fig. 5.3) with centre
/// frame `o_t_box` in the object frame and half edge lengths `half_extents_m`.
pub fn box_corners_m(o_t_box: &Isometry3<f64>, half_extents_m: &Vector3<f64>) -> [Point3<f64>; 8] {
    std::array::from_fn(|i| {
        let sign = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
        o_t_box
            * Point3::new(
                sign(1) * half_extents_m.x,
                sign(2) * half_extents_m.y,
                sign(4) * half_extents_m.z,
            )
    })
}

/// Classifies every IK solution of the desired camera pose and traces its
/// interpolated image paths, then picks the most robustly visible one
/// (eq. 5.9).
///
/// Candidates are the geometric solutions of eq. 5.5 in their order, each
/// replaced by its 2 pi-shifts that lie within the joint limits (a wrapped
/// q3 in (2.72, pi] is reachable as q3 - 2 pi, and the interpolation goes
/// the other way round). A solution with no in-limit shift of some joint
/// stays as one `OutOfLimits` candidate. Ties in the margin go to the
/// earlier candidate, so the result is deterministic.
pub fn select_most_visible(
    scene: &Scene<'_>,
    collision: &CollisionModel,
    q_start_rad: &JointVector,
    c_t_o_desired: &Isometry3<f64>,
    roi: &Roi,
    options: &SelectionOptions,
) -> Result<IkSelection, IkSelectionError> {
    scene.validate()?;
    roi.validate()?;
    options.validate()?;
    types::check_joints("q_start_rad", q_start_rad)?;
    types::check_pose("c_t_o_desired", c_t_o_desired)?;
    if collision.arm() != scene.arm {
        return Err(IkSelectionError::ArmMismatch);
    }
    let b_t_e_desired = desired_flange_pose(scene.b_t_o, c_t_o_desired, scene.e_t_c);
    let geometric = scene.arm.inverse_kinematics_unfiltered(&b_t_e_desired);
    let mut candidates = Vec::new();
    for (solution_index, q) in geometric.iter().enumerate() {
        for (q_rad, class) in classify(scene.arm, collision, q) {
            let trace = matches!(class, IkClass::Feasible { .. }) || options.trace_infeasible;
            let visibility = if trace {
                Some(sampling::trace_unchecked(
                    scene,
                    q_start_rad,
                    &q_rad,
                    roi,
                    options,
                ))
            } else {
                None
            };
            candidates.push(IkCandidate {
                solution_index,
                q_rad,
                class,
                visibility,
            });
        }
    }
    let choice = choose(&candidates);
    Ok(IkSelection {
        b_t_e_desired,
        geometric_solutions: geometric.len(),
        candidates,
        choice,
    })
}

/// The selection rule of eq. 5.9 on classified candidates: the index of the
/// feasible, continuously visible candidate with the largest margin (the
/// first of equal ones), or why there is none.
pub fn choose(candidates: &[IkCandidate]) -> Result<usize, NoSolution> {
    if candidates.is_empty() {
        return Err(NoSolution::Unreachable);
    }
    let in_limits = |c: &IkCandidate| !matches!(c.class, IkClass::OutOfLimits { .. });
    if !candidates.iter().any(in_limits) {
        return Err(NoSolution::AllOutOfLimits);
    }
    let feasible = |c: &IkCandidate| matches!(c.class, IkClass::Feasible { .. });
    if !candidates.iter().any(feasible) {
        return Err(NoSolution::AllInCollision);
    }
    let mut best: Option<(usize, f64)> = None;
    for (index, candidate) in candidates.iter().enumerate() {
        let Some(visibility) = candidate.visibility.as_ref() else {
            continue;
        };
        if !feasible(candidate) || !visibility.continuous {
            continue;
        }
        if best.is_none_or(|(_, margin_px)| visibility.margin_px > margin_px) {
            best = Some((index, visibility.margin_px));
        }
    }
    best.map(|(index, _)| index)
        .ok_or(NoSolution::NoneContinuouslyVisible)
}

/// The in-limit 2 pi-shifts of geometric solution `q`, classified; or `q`
/// itself as `OutOfLimits` at the first joint without an in-limit shift.
fn classify(
    arm: &ArmModel,
    collision: &CollisionModel,
    q: &JointVector,
) -> Vec<(JointVector, IkClass)> {
    let limits = arm.limits();
    let mut shifted: Vec<JointVector> = vec![*q];
    for joint in 0..6 {
        let values = joint_equivalents(q[joint], limits.q_min_rad[joint], limits.q_max_rad[joint]);
        if values.is_empty() {
            let class = IkClass::OutOfLimits {
                joint,
                value_rad: q[joint],
            };
            return vec![(*q, class)];
        }
        shifted = shifted
            .iter()
            .flat_map(|base| {
                values.iter().map(move |&value| {
                    let mut next = *base;
                    next[joint] = value;
                    next
                })
            })
            .collect();
    }
    shifted
        .into_iter()
        .map(|q_rad| {
            let distance_m = collision.distance(&q_rad);
            let class = if distance_m <= collision.safety_margin_m() {
                IkClass::InCollision { distance_m }
            } else {
                IkClass::Feasible { distance_m }
            };
            (q_rad, class)
        })
        .collect()
}

/// angle + 2 pi k for every integer k that lands in [min, max]. The arm's
/// limits span at most 4 pi (validated by `ArmModel`), so at most three.
fn joint_equivalents(angle_rad: f64, min_rad: f64, max_rad: f64) -> Vec<f64> {
    let k_min = ((min_rad - LIMIT_SNAP_RAD - angle_rad) / TAU).ceil();
    let k_max = ((max_rad + LIMIT_SNAP_RAD - angle_rad) / TAU).floor();
    let mut values = Vec::new();
    let mut k = k_min;
    // The count bound guards against limits that bypassed validation.
    while k <= k_max && values.len() < 3 {
        values.push((angle_rad + k * TAU).clamp(min_rad, max_rad));
        k += 1.0;
    }
    values
}

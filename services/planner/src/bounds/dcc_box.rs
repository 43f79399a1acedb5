//! Eq. 6.60: a collision-free joint box around the planned goal q_hat that
//! contains the closed-loop bounds, for the MPC's joint bounds of eq. 6.61.
//!
//! Every q in a box B that contains q_hat is within the weighted L1
//! distance sum_j r_j |q_j - q_hat_j| <= sum_j r_j max(q_hat_j - lo_j,
//! hi_j - q_hat_j) =: sweep of q_hat, and no robot point moves farther than
//! that between q_hat and q (the r_j bound of eqs. 6.40-6.42, any path). So
//! with d'(q) = d(q) - margin - tolerance (the DCC's usable distance),
//! sweep < d'(q_hat) gives d'(q) > 0 on all of B: eq. 6.43 with the unknown
//! closed-loop end's distance set to 0 (eq. 6.60), as in dcc's centred box.
//!
//! When that fails, the box is tried with the roadmap's per-part travel
//! bound taken from the goal end alone (`prm::sweep::part_reach_bound_m`):
//! each robot part against its own clearance and its own distance to each
//! joint axis at q_hat, instead of the robot-wide r_j against the robot's
//! smallest clearance. It never refuses a box the r_j test certifies.

use common::robot::{JointLimits, JointVector};
use dcc::{CollisionModel, DynamicCollisionCheck, JointBox};

use crate::prm::SweepBound;
use crate::prm::sweep::SegmentCertifier;

use super::{
    BoundsError, ClosedLoopGoal, GoalFailure, NonlinearBounds, NonlinearOptions, PoseDelta,
    PoseDeviation, check_finite,
};

/// A grown box stays this far (relative) inside the bound, as dcc does.
const SHARE_BELOW_BOUND: f64 = 0.999;

/// A certified box.
#[derive(Debug, Clone, PartialEq)]
pub struct DccBox {
    /// [q_DCC_min, q_DCC_max] of eq. 6.61: contains `bounds`, inside the
    /// joint limits, and every q in it keeps the DCC's margin.
    pub certified: JointBox,
    /// The closed-loop bounds it was asked to contain.
    pub bounds: JointBox,
    /// sum_j r_j max(q_hat_j - lo_j, hi_j - q_hat_j) of `certified`, m.
    pub sweep_m: f64,
    /// d'(q_hat), m.
    pub usable_distance_m: f64,
    /// `certified` is `bounds` scaled about q_hat by this (>= 1), then
    /// clipped to the joint limits.
    pub growth: f64,
    /// Certified by the per-part bound (the r_j sweep alone did not suffice).
    pub per_part: bool,
}

/// Why no certified box contains the bounds: the pose estimate is too
/// uncertain for planning then servoing (6.7.5); observe more.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TooUncertain {
    #[error("the closed-loop goal is undefined at deviation {deviation}: {cause}")]
    GoalUndefined {
        deviation: PoseDeviation,
        cause: GoalFailure,
    },
    #[error(
        "joint {joint} (0-based) may end in [{lower_rad}, {upper_rad}] rad, outside its limits [{min_rad}, {max_rad}]"
    )]
    LeavesJointLimits {
        joint: usize,
        lower_rad: f64,
        upper_rad: f64,
        min_rad: f64,
        max_rad: f64,
    },
    #[error("the planned goal itself keeps no usable clearance ({usable_distance_m} m)")]
    GoalInCollision { usable_distance_m: f64 },
    #[error(
        "the bounds sweep up to {sweep_m} m of robot motion, the goal's usable clearance is {usable_distance_m} m"
    )]
    SweepExceedsClearance {
        sweep_m: f64,
        usable_distance_m: f64,
    },
}

/// The verdict of eq. 6.60.
#[derive(Debug, Clone, PartialEq)]
pub enum Certification {
    Certified(DccBox),
    PoseTooUncertain { reason: TooUncertain },
}

impl Certification {
    pub fn certified(&self) -> Option<&DccBox> {
        match self {
            Certification::Certified(b) => Some(b),
            Certification::PoseTooUncertain { .. } => None,
        }
    }
}

fn sweep_m(radii_m: &JointVector, q_goal: &JointVector, joint_box: &JointBox) -> f64 {
    (0..6)
        .map(|j| {
            let reach =
                (q_goal[j] - joint_box.lower_rad[j]).max(joint_box.upper_rad[j] - q_goal[j]);
            radii_m[j] * reach
        })
        .sum()
}

/// Eq. 6.60 for given bounds (nonlinear or linear) around `q_goal_rad`.
/// `max_growth` >= 1 lets the certified box grow about q_goal (up to the
/// clearance and the limits) to leave the MPC room for its transient; 1
/// returns exactly the bounds.
pub fn certify_bounds(
    bounds: &JointBox,
    q_goal_rad: &JointVector,
    limits: &JointLimits,
    model: &CollisionModel,
    max_growth: f64,
) -> Result<Certification, BoundsError> {
    check_finite("max_growth", max_growth)?;
    if max_growth < 1.0 {
        return Err(BoundsError::InvalidInput {
            what: "max_growth".into(),
            value: max_growth,
            expected: "a finite number >= 1",
        });
    }
    let columns = bounds
        .lower_rad
        .iter()
        .zip(&bounds.upper_rad)
        .zip(q_goal_rad);
    for (j, ((&lower, &upper), &q)) in columns.enumerate() {
        check_finite(&format!("bounds lower_rad[{j}]"), lower)?;
        check_finite(&format!("bounds upper_rad[{j}]"), upper)?;
        check_finite(&format!("q_goal_rad[{j}]"), q)?;
        if lower > q || q > upper {
            return Err(BoundsError::InvalidInput {
                what: format!("q_goal_rad[{j}] (outside its bounds)"),
                value: q,
                expected: "a goal inside the bounds box",
            });
        }
    }
    limits.validate().map_err(|e| BoundsError::InvalidInput {
        what: format!("joint limits ({e})"),
        value: f64::NAN,
        expected: "finite, ordered limits",
    })?;
    let too_uncertain = |reason| Ok(Certification::PoseTooUncertain { reason });
    for j in 0..6 {
        let (min_rad, max_rad) = (limits.q_min_rad[j], limits.q_max_rad[j]);
        let (lower_rad, upper_rad) = (bounds.lower_rad[j], bounds.upper_rad[j]);
        if lower_rad < min_rad || upper_rad > max_rad {
            return too_uncertain(TooUncertain::LeavesJointLimits {
                joint: j,
                lower_rad,
                upper_rad,
                min_rad,
                max_rad,
            });
        }
    }
    let usable_distance_m = model.usable_distance_m(q_goal_rad);
    if usable_distance_m.is_nan() || usable_distance_m <= 0.0 {
        return too_uncertain(TooUncertain::GoalInCollision { usable_distance_m });
    }
    let radii = model.radius_bounds();
    let bounds_sweep = sweep_m(&radii, q_goal_rad, bounds);
    if bounds_sweep.is_nan() || bounds_sweep >= usable_distance_m {
        let per_part = SegmentCertifier::new(model.clone(), SweepBound::PerPartSegment, 0);
        let centre = per_part.sample(q_goal_rad);
        let passes = |growth: f64| {
            let grown = grow(q_goal_rad, bounds, limits, growth);
            per_part.box_passes(&centre, &reach_rad(q_goal_rad, &grown))
        };
        if !passes(1.0) {
            return too_uncertain(TooUncertain::SweepExceedsClearance {
                sweep_m: bounds_sweep,
                usable_distance_m,
            });
        }
        // Passing is monotone in the growth (the reach only grows): bisect.
        let (mut ok, mut bad) = (1.0, max_growth);
        if passes(max_growth) {
            ok = max_growth;
        } else {
            for _ in 0..GROWTH_BISECTIONS {
                let mid = 0.5 * (ok + bad);
                if passes(mid) { ok = mid } else { bad = mid }
            }
        }
        let certified = grow(q_goal_rad, bounds, limits, ok);
        return Ok(Certification::Certified(DccBox {
            certified,
            bounds: *bounds,
            sweep_m: sweep_m(&radii, q_goal_rad, &certified),
            usable_distance_m,
            growth: ok,
            per_part: true,
        }));
    }
    let growth = if bounds_sweep > 0.0 {
        (SHARE_BELOW_BOUND * usable_distance_m / bounds_sweep).clamp(1.0, max_growth)
    } else {
        max_growth
    };
    let certified = grow(q_goal_rad, bounds, limits, growth);
    Ok(Certification::Certified(DccBox {
        certified,
        bounds: *bounds,
        sweep_m: sweep_m(&radii, q_goal_rad, &certified),
        usable_distance_m,
        growth,
        per_part: false,
    }))
}

/// Bisections of the per-part box growth.
const GROWTH_BISECTIONS: usize = 20;

/// `bounds` scaled about q by `growth`, clipped to the limits (which the
/// bounds lie inside, checked before, so each clamp range is ordered).
fn grow(q: &JointVector, bounds: &JointBox, limits: &JointLimits, growth: f64) -> JointBox {
    let (lo, hi) = (&bounds.lower_rad, &bounds.upper_rad);
    JointBox {
        lower_rad: std::array::from_fn(|j| {
            (q[j] - growth * (q[j] - lo[j])).clamp(limits.q_min_rad[j], lo[j])
        }),
        upper_rad: std::array::from_fn(|j| {
            (q[j] + growth * (hi[j] - q[j])).clamp(hi[j], limits.q_max_rad[j])
        }),
    }
}

/// Per joint, how far the box reaches from q.
fn reach_rad(q: &JointVector, b: &JointBox) -> JointVector {
    std::array::from_fn(|j| (q[j] - b.lower_rad[j]).max(b.upper_rad[j] - q[j]))
}

/// The whole of 6.7.3-6.7.5: nonlinear bounds for `delta`, then eq. 6.60
/// with the goal arm's joint limits. A closed-loop goal undefined somewhere
/// in the box is a "too uncertain" verdict, not an error.
pub fn certify_closed_loop(
    goal: &ClosedLoopGoal,
    delta: &PoseDelta,
    model: &CollisionModel,
    options: &NonlinearOptions,
    max_growth: f64,
) -> Result<(Certification, Option<NonlinearBounds>), BoundsError> {
    let bounds = match goal.nonlinear_bounds(delta, options) {
        Ok(bounds) => bounds,
        Err(BoundsError::GoalUndefined { deviation, cause }) => {
            let reason = TooUncertain::GoalUndefined { deviation, cause };
            return Ok((Certification::PoseTooUncertain { reason }, None));
        }
        Err(e) => return Err(e),
    };
    let verdict = certify_bounds(
        &bounds.joint_box(),
        &goal.q_goal_rad(),
        goal.arm().limits(),
        model,
        max_growth,
    )?;
    Ok((verdict, Some(bounds)))
}

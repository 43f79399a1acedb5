//! Vertex selection from a virtual IBVS run with a joint-space metric
//! (thesis 5.6.3-5.6.4, eqs. 5.14-5.16; Figs. 5.6-5.7).

use common::msg::{JOINTS, Joints};

use super::IbvsTrajectory;

/// ||qb - qa||_2, rad: the norm of eqs. 5.15 and 5.16.
pub fn joint_distance_rad(a: &Joints, b: &Joints) -> f64 {
    (0..JOINTS)
        .map(|j| (b[j] - a[j]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Which end eq. 5.15 measures from. Eq. 5.15 as printed measures from
/// q_IBVS(0); the prose of 5.6.3 ("the first point along the IBVS trajectory
/// where the joint-space error is half of that between the start and end
/// configuration", searching backward from the end) measures the error to
/// the end. Both pick the largest such zeta (eq. 5.14) and bias the vertex
/// towards the end of a convoluted path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HalfDistanceFrom {
    /// ||q(zeta) - q(1)|| = ||q(1) - q(0)|| / 2.
    #[default]
    End,
    /// ||q(zeta) - q(0)|| = ||q(1) - q(0)|| / 2, eq. 5.15 literally.
    Start,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SelectionRule {
    /// Eqs. 5.14-5.15 on a converged run.
    HalfDistance,
    /// Eq. 5.16 on a partial run.
    ClosestToGoal,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexChoice {
    /// Index into the trajectory's `q_rad`.
    pub index: usize,
    pub q_rad: Joints,
    pub rule: SelectionRule,
}

/// The vertex of eqs. 5.14-5.15 when the run converged, else of eq. 5.16
/// (closest to `q_desired`). `None` when the rule picks an end of the run
/// (nothing to insert) or the partial run never came closer to the goal.
///
/// Backward search: from the end, the first sample whose distance (to the
/// end or the start, see [`HalfDistanceFrom`]) crosses half the start-end
/// distance; the crossing is exact to within one integration step.
pub fn select_vertex(
    trajectory: &IbvsTrajectory,
    q_desired: &Joints,
    from: HalfDistanceFrom,
) -> Option<VertexChoice> {
    let q = &trajectory.q_rad;
    let (first, last) = (q.first()?, q.last()?);
    let n = q.len();
    let (index, rule) = if trajectory.converged() {
        let half = 0.5 * joint_distance_rad(first, last);
        let index = (0..n).rev().find(|&k| match from {
            HalfDistanceFrom::End => joint_distance_rad(&q[k], last) >= half,
            HalfDistanceFrom::Start => joint_distance_rad(&q[k], first) <= half,
        })?;
        (index, SelectionRule::HalfDistance)
    } else {
        let to_goal = |k: usize| joint_distance_rad(&q[k], q_desired);
        let index = (1..n).min_by(|&a, &b| to_goal(a).total_cmp(&to_goal(b)))?;
        let progress = to_goal(index) < to_goal(0);
        if !progress {
            return None;
        }
        (index, SelectionRule::ClosestToGoal)
    };
    if index == 0 || (rule == SelectionRule::HalfDistance && index + 1 == n) {
        return None;
    }
    Some(VertexChoice {
        index,
        q_rad: q[index],
        rule,
    })
}

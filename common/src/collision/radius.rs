//! Per-joint radius bounds r_j of the dynamic collision check (thesis 6.6.1,
//! eq. 6.40; docs/DESIGN.md §8 (collision)).
//!
//! r_j bounds the distance from joint axis j (the z axis of DH frame j-1) to
//! any point of the parts fixed in frames j..6, over ALL values of joints
//! j+1..6 (joint limits are not used, so the bound holds for any path). Moving
//! joint j by dq_j then moves no robot point by more than r_j |dq_j|.

use crate::msg::Joints;
use crate::robot::ArmModel;
use nalgebra::{Point3, Vector3};

use super::model::RobotPart;

/// Joint axis j as a line (point, unit direction) in DH frame j: fixed there,
/// because joint j rotates frame j about that very line.
fn axis_in_own_frame(arm: &ArmModel, j: usize) -> (Point3<f64>, Vector3<f64>) {
    let inv = arm.dh()[j].transform(0.0).inverse();
    (inv * Point3::origin(), inv * Vector3::z())
}

fn distance_to_line_m(p: &Point3<f64>, line: &(Point3<f64>, Vector3<f64>)) -> f64 {
    let v = p - line.0;
    (v - line.1 * v.dot(&line.1)).norm()
}

/// Upper bound of the distance from joint axis `j` (0-based) to `part`, fixed
/// in frame k >= j+1 (1-based frames). Exact when the part rides on frame j+1
/// itself (max over its hull vertices plus the sweep radius: distance to a line
/// is convex). Otherwise the triangle inequality along the chain:
/// |a_j| (origin of frame j+1 off the axis) + sum of link offsets
/// sqrt(a_m^2 + d_m^2) up to frame k + the part's reach from frame k's origin.
fn part_bound_m(arm: &ArmModel, j: usize, part: &RobotPart) -> f64 {
    let own_frame = j + 1;
    if part.frame == own_frame {
        let line = axis_in_own_frame(arm, j);
        let far = part
            .hull_points_m
            .iter()
            .map(|p| distance_to_line_m(p, &line))
            .fold(0.0, f64::max);
        return far + part.sweep_radius_m;
    }
    let dh = arm.dh();
    let chain_m: f64 = (own_frame..part.frame)
        .map(|m| dh[m].a_m.hypot(dh[m].d_m))
        .sum();
    let reach_m = part
        .hull_points_m
        .iter()
        .map(|p| p.coords.norm())
        .fold(0.0, f64::max);
    dh[j].a_m.abs() + chain_m + reach_m + part.sweep_radius_m
}

/// r_j, m, for joints 1..6 (index 0..5): the largest bound over the parts
/// downstream of joint j (fixed in frames j..6); 0 when there are none.
pub(crate) fn radius_bounds_m(arm: &ArmModel, parts: &[RobotPart]) -> Joints {
    let mut r = [0.0; 6];
    for (j, rj) in r.iter_mut().enumerate() {
        *rj = parts
            .iter()
            .filter(|p| p.frame > j)
            .map(|p| part_bound_m(arm, j, p))
            .fold(0.0, f64::max);
    }
    r
}

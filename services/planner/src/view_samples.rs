//! Configurations that see the object, for one query (beyond the thesis,
//! which relies on virtual IBVS (5.6) for visible vertices): a roadmap of
//! the static workspace is sampled with no regard to the object, so almost
//! none of its vertices see it, and a plan that must keep the object in
//! view around an obstacle finds no path. These samples fill that gap.
//!
//! Camera positions are drawn around the straight line from the start's
//! camera to the goal's (farther from it in the middle, where a detour
//! must go), each looking at the object's centroid, with the roll blended
//! between the two ends; every closed-form IK solution of each such camera
//! pose that `accept` takes (joint limits, clearance, visibility) is kept.

use common::msg::Joints;
use common::robot::ArmModel;
use nalgebra::{Isometry3, Point3, Rotation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// How the camera poses are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewSampling {
    /// Camera poses drawn (each gives up to 8 configurations).
    pub poses: usize,
    /// Largest offset from the start-goal line, as a share of its length,
    /// reached halfway (a sine profile: none at the ends).
    pub spread: f64,
    /// Offset added everywhere, m (so a short line still spreads).
    pub min_spread_m: f64,
    pub seed: u64,
}

impl Default for ViewSampling {
    fn default() -> Self {
        ViewSampling {
            poses: 150,
            spread: 0.6,
            min_spread_m: 0.05,
            seed: 1,
        }
    }
}

/// The camera pose at `position_m` looking at `target_m` whose x axis is as
/// close as possible to `x_hint` (`None` if it looks along the hint).
fn looking_at(
    position_m: &Point3<f64>,
    target_m: &Point3<f64>,
    x_hint: &Vector3<f64>,
) -> Option<Isometry3<f64>> {
    let z = (target_m - position_m).try_normalize(1e-9)?;
    let x = (x_hint - z * z.dot(x_hint)).try_normalize(1e-6)?;
    let y = z.cross(&x);
    let rotation = Rotation3::from_basis_unchecked(&[x, y, z]);
    Some(Isometry3::from_parts(
        position_m.coords.into(),
        UnitQuaternion::from_rotation_matrix(&rotation),
    ))
}

/// Configurations whose camera looks at `target_m` from around the segment
/// between the cameras of `start` and `goal` (base frame), each taken by
/// `accept`. Reproducible for a given `sampling.seed`.
pub fn view_configurations(
    arm: &ArmModel,
    e_t_c: &Isometry3<f64>,
    target_m: &Point3<f64>,
    start: &Joints,
    goal: &Joints,
    sampling: &ViewSampling,
    mut accept: impl FnMut(&Joints) -> bool,
) -> Vec<Joints> {
    let c_start = arm.camera_pose(start, e_t_c);
    let c_goal = arm.camera_pose(goal, e_t_c);
    let (p0, p1) = (
        Point3::from(c_start.translation.vector),
        Point3::from(c_goal.translation.vector),
    );
    let length_m = (p1 - p0).norm();
    let e_t_c_inv = e_t_c.inverse();
    let mut rng = StdRng::seed_from_u64(sampling.seed);
    let mut out = Vec::new();
    for _ in 0..sampling.poses {
        let t: f64 = rng.random_range(0.0..=1.0);
        let radius_m =
            sampling.min_spread_m + sampling.spread * length_m * (std::f64::consts::PI * t).sin();
        let offset = loop {
            let v = Vector3::new(
                rng.random_range(-1.0..=1.0),
                rng.random_range(-1.0..=1.0),
                rng.random_range(-1.0..=1.0),
            );
            if v.norm_squared() <= 1.0 {
                break v * radius_m;
            }
        };
        let position = p0 + (p1 - p0) * t + offset;
        let roll = c_start.rotation.slerp(&c_goal.rotation, t);
        let Some(camera) = looking_at(&position, target_m, &(roll * Vector3::x())) else {
            continue;
        };
        for q in arm.inverse_kinematics(&(camera * e_t_c_inv)) {
            if accept(&q) {
                out.push(q);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_sample_looks_at_the_target_from_near_the_line() {
        let arm = ArmModel::crs_a465();
        let e_t_c = Isometry3::translation(0.0, -0.08, 0.07);
        let start = [1.6, 1.3, -2.6, 0.0, -1.7, 0.5];
        let goal = [1.2, 1.0, -2.2, 0.3, -1.2, 0.3];
        let target = Point3::new(0.1, 0.45, 0.15);
        let sampling = ViewSampling {
            poses: 60,
            ..ViewSampling::default()
        };
        let in_limits = |q: &Joints| arm.limits().contains(q);
        let qs = view_configurations(&arm, &e_t_c, &target, &start, &goal, &sampling, in_limits);
        assert!(!qs.is_empty());
        let p0 = arm.camera_pose(&start, &e_t_c).translation.vector;
        let p1 = arm.camera_pose(&goal, &e_t_c).translation.vector;
        let reach = (p1 - p0).norm() * (sampling.spread + 1.0) + sampling.min_spread_m;
        for q in &qs {
            assert!(arm.limits().contains(q));
            let c = arm.camera_pose(q, &e_t_c);
            let axis = c.rotation * Vector3::z();
            let to_target = (target.coords - c.translation.vector).normalize();
            assert!(
                axis.dot(&to_target) > 1.0 - 1e-9,
                "the optical axis misses the target"
            );
            assert!((c.translation.vector - p0).norm() <= reach + 1e-9);
        }
        let again = view_configurations(&arm, &e_t_c, &target, &start, &goal, &sampling, in_limits);
        assert_eq!(qs, again, "the same seed gives the same samples");
    }
}

//! The observer state as the `{ns}/vision/pose` payload (docs/DESIGN.md §4 (messages)).

use common::msg::{Pose, PoseEstimate};
use nalgebra::Isometry3;

use crate::state::{STATE_DIM, StateMatrix, StateVector, angles, c_t_o, translation};

/// Fills everything of `out` but its header: cTo from the state (its own
/// angles, matching the covariance), the object twist, the row-major
/// covariance, bTo = bTc cTo, `features_used` and `valid`.
pub fn fill(
    out: &mut PoseEstimate,
    x: &StateVector,
    p: &StateMatrix,
    b_t_c: &Isometry3<f64>,
    features_used: usize,
    valid: bool,
) {
    let t = translation(x);
    out.c_t_o = Pose {
        xyz_m: [t.x, t.y, t.z],
        zyx_rad: angles(x),
    };
    for (i, slot) in out.object_twist_base.iter_mut().enumerate() {
        *slot = x[6 + i];
    }
    for i in 0..STATE_DIM {
        for j in 0..STATE_DIM {
            out.covariance[i * STATE_DIM + j] = p[(i, j)];
        }
    }
    out.b_t_o = Pose::from_isometry(&(b_t_c * c_t_o(x)));
    out.features_used = u32::try_from(features_used).unwrap_or(u32::MAX);
    out.valid = u32::from(valid);
}

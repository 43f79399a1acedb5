//! Levenberg-Marquardt minimisation of the reprojection error over cTo
//! (docs/DESIGN.md §10 (vision): Gauss-Newton on the reprojection error, here damped so that
//! it also converges from far-off starts).
//!
//! Cost: sum over tracked points of |(u, v)_j - G_j(cTo)|^2, px^2, with G the
//! projection of eqs. 4.35-4.36. Steps perturb p += dp, R = exp([dtheta]x) R
//! (camera frame); the normal equations (J^T J + lambda diag(J^T J)) delta =
//! -J^T r use the analytic Jacobian of [`pose_measurement`].
//! With noisy features and a near-frontal, nearly planar model the cost has
//! a flat valley (depth against tilt) in which Gauss-Newton converges only
//! linearly; the iteration cap then leaves the pose within about 0.1 mm and
//! 0.1 deg of the minimum, far inside the noise, and the EKF refines it.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};

use super::jacobian::pose_measurement;
use crate::camera::CameraIntrinsics;

/// Stopping rules of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PnpSettings {
    /// Cap on LM iterations (accepted or rejected steps).
    pub max_iterations: usize,
    /// Stop when |dp| + |dtheta| (m + rad) of an accepted step is below this.
    pub step_tolerance: f64,
}

/// A refined pose and how well it explains the features.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PnpSolution {
    pub c_t_o: Isometry3<f64>,
    /// RMS reprojection error over the tracked coordinates, px.
    pub rms_px: f64,
    pub iterations: usize,
}

const LAMBDA_START: f64 = 1e-3;
const LAMBDA_MAX: f64 = 1e12;

/// Sum of squared reprojection errors, px^2; `None` if a tracked point is
/// not in front of the camera.
pub fn reprojection_cost(
    c_t_o: &Isometry3<f64>,
    points: &[Point3<f64>],
    features: &[Option<[f64; 2]>],
    intrinsics: &CameraIntrinsics,
) -> Option<f64> {
    let mut cost = 0.0;
    for (o_p, feature) in points.iter().zip(features) {
        if let Some(uv) = feature {
            let predicted = intrinsics.project(&(c_t_o * o_p))?;
            cost += (uv[0] - predicted[0]).powi(2) + (uv[1] - predicted[1]).powi(2);
        }
    }
    Some(cost)
}

/// Normal equations J^T J and J^T r at `c_t_o`.
fn normal_equations(
    c_t_o: &Isometry3<f64>,
    points: &[Point3<f64>],
    features: &[Option<[f64; 2]>],
    intrinsics: &CameraIntrinsics,
) -> Option<(Matrix6<f64>, Vector6<f64>)> {
    let mut jtj = Matrix6::zeros();
    let mut jtr = Vector6::zeros();
    for (o_p, feature) in points.iter().zip(features) {
        if let Some(uv) = feature {
            let (predicted, j) = pose_measurement(c_t_o, o_p, intrinsics)?;
            let r = nalgebra::Vector2::new(predicted[0] - uv[0], predicted[1] - uv[1]);
            jtj += j.transpose() * j;
            jtr += j.transpose() * r;
        }
    }
    Some((jtj, jtr))
}

fn apply(c_t_o: &Isometry3<f64>, delta: &Vector6<f64>) -> Isometry3<f64> {
    let dp = Vector3::new(delta[0], delta[1], delta[2]);
    let dtheta = Vector3::new(delta[3], delta[4], delta[5]);
    Isometry3::from_parts(
        Translation3::from(c_t_o.translation.vector + dp),
        UnitQuaternion::from_scaled_axis(dtheta) * c_t_o.rotation,
    )
}

/// LM from `guess`; `None` if the guess puts a tracked point behind the
/// camera or fewer than 3 points are tracked.
pub fn refine(
    guess: &Isometry3<f64>,
    points: &[Point3<f64>],
    features: &[Option<[f64; 2]>],
    intrinsics: &CameraIntrinsics,
    settings: &PnpSettings,
) -> Option<PnpSolution> {
    let tracked = features.iter().filter(|f| f.is_some()).count();
    if tracked < 3 || points.len() != features.len() {
        return None;
    }
    let mut pose = *guess;
    let mut cost = reprojection_cost(&pose, points, features, intrinsics)?;
    let mut lambda = LAMBDA_START;
    let mut iterations = 0;
    let mut normal = normal_equations(&pose, points, features, intrinsics)?;
    while iterations < settings.max_iterations && lambda < LAMBDA_MAX {
        iterations += 1;
        let (jtj, jtr) = normal;
        let mut damped = jtj;
        for i in 0..6 {
            damped[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
        }
        let Some(delta) = damped.cholesky().map(|c| -c.solve(&jtr)) else {
            lambda *= 10.0;
            continue;
        };
        let candidate = apply(&pose, &delta);
        match reprojection_cost(&candidate, points, features, intrinsics) {
            Some(new_cost) if new_cost <= cost => {
                pose = candidate;
                cost = new_cost;
                lambda = (lambda / 10.0).max(1e-12);
                // A tiny step only means convergence near Gauss-Newton; a
                // heavily damped step is tiny anywhere.
                let step = delta.fixed_rows::<3>(0).norm() + delta.fixed_rows::<3>(3).norm();
                if step < settings.step_tolerance && lambda <= LAMBDA_START {
                    break;
                }
                normal = normal_equations(&pose, points, features, intrinsics)?;
            }
            _ => lambda *= 10.0,
        }
    }
    Some(PnpSolution {
        c_t_o: pose,
        rms_px: (cost / (2 * tracked) as f64).sqrt(),
        iterations,
    })
}

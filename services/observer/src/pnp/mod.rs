//! Pose from the current features alone (PnP), for the observer's
//! initialisation and re-initialisation (DESIGN §8: the rough pose can be
//! 45 deg off, so never rely on the prior alone).
//!
//! Starts, each refined by Levenberg-Marquardt on the reprojection error:
//! the plane-homography pose (`planar`), and every given guess (the prior,
//! the current estimate) turned about the line of sight through its
//! centroid by 0, 90, 180 and 270 deg. The best result's planar mirror is
//! refined too. The lowest reprojection error wins.

mod planar;
mod refine;

pub use planar::{ModelPlane, homography_start, mirror_pose};
pub use refine::{PnpSettings, PnpSolution, refine, reprojection_cost};

use std::f64::consts::FRAC_PI_2;

use common::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion};

/// Turns about the line of sight tried for every guess, rad.
const SIGHT_TURNS_RAD: [f64; 4] = [0.0, FRAC_PI_2, 2.0 * FRAC_PI_2, 3.0 * FRAC_PI_2];

/// The object model as PnP sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct PnpModel {
    pub points: Vec<Point3<f64>>,
    /// Best-fit plane (`None` for a degenerate point set).
    pub plane: Option<ModelPlane>,
}

impl PnpModel {
    pub fn new(points: Vec<Point3<f64>>) -> PnpModel {
        let plane = ModelPlane::fit(&points);
        PnpModel { points, plane }
    }

    fn centroid(&self) -> Point3<f64> {
        let n = self.points.len().max(1) as f64;
        Point3::from(self.points.iter().fold(nalgebra::Vector3::zeros(), |s, p| s + p.coords) / n)
    }
}

/// `guess` turned by `angle_rad` about the camera-frame line of sight
/// through the model centroid (the centroid stays where it is).
pub fn turn_about_sight(
    guess: &Isometry3<f64>,
    centroid: &Point3<f64>,
    angle_rad: f64,
) -> Isometry3<f64> {
    let centre = guess * centroid;
    let Some(axis) = Unit::try_new(centre.coords, 1e-12) else {
        return *guess;
    };
    let turn = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&axis, angle_rad),
    );
    turn * guess
}

/// Best PnP pose over all starts; `None` if no start converged to a pose
/// with every tracked point in front of the camera.
pub fn solve(
    model: &PnpModel,
    features: &[Option<[f64; 2]>],
    intrinsics: &CameraIntrinsics,
    guesses: &[Isometry3<f64>],
    settings: &PnpSettings,
) -> Option<PnpSolution> {
    let centroid = model.centroid();
    let mut starts = Vec::with_capacity(1 + guesses.len() * SIGHT_TURNS_RAD.len());
    if let Some(plane) = &model.plane
        && let Some(start) = homography_start(plane, &model.points, features, intrinsics)
    {
        starts.push(start);
    }
    for guess in guesses {
        for angle in SIGHT_TURNS_RAD {
            starts.push(turn_about_sight(guess, &centroid, angle));
        }
    }
    let run = |start: &Isometry3<f64>| refine(start, &model.points, features, intrinsics, settings);
    let mut best = starts.iter().fold(None, |best, start| better(best, run(start)));
    if let (Some(plane), Some(b)) = (&model.plane, best)
        && let Some(mirror) = mirror_pose(plane, &b.c_t_o)
    {
        best = better(best, run(&mirror));
    }
    best
}

/// The lower-error solution of two.
fn better(a: Option<PnpSolution>, b: Option<PnpSolution>) -> Option<PnpSolution> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if b.rms_px < a.rms_px { b } else { a }),
        (a, b) => a.or(b),
    }
}

#[cfg(test)]
mod tests;

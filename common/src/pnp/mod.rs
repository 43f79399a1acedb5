//! Pose from the current features alone (PnP): the observer's
//! initialisation and re-initialisation (docs/DESIGN.md §12 (errata): the rough pose can be
//! 45 deg off, so never rely on the prior alone), and the tracker's check of
//! a candidate correspondence by its full-perspective reprojection error.
//!
//! Starts, each refined by Levenberg-Marquardt on the reprojection error:
//! the plane-homography pose (`planar`), and every given guess (the prior,
//! the current estimate) turned about the line of sight through its
//! centroid by 0, 90, 180 and 270 deg. The best result's planar mirror is
//! refined too. The lowest reprojection error wins, except that among
//! statistically tied minima (the planar two-fold ambiguity under noise) the
//! one whose plane normal is closest to the first guess's is taken.

mod jacobian;
mod planar;
mod refine;
mod taught;

pub use jacobian::{pose_measurement, projection_derivative};
pub use planar::{ModelPlane, homography_start, mirror_pose};
pub use refine::{PnpSettings, PnpSolution, refine, reprojection_cost};
pub use taught::{MAX_TAUGHT_VIEW_RMS_PX, taught_view};

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::camera::CameraIntrinsics;

/// Minima whose squared reprojection error is within this factor of the
/// best count as tied: for the conrod with 2 px noise the two planar
/// solutions differ by about 10 %, and noise can make the wrong one lower.
const AMBIGUITY_COST_RATIO: f64 = 1.3;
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
        Point3::from(
            self.points
                .iter()
                .fold(nalgebra::Vector3::zeros(), |s, p| s + p.coords)
                / n,
        )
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
    let mut solutions: Vec<PnpSolution> = starts.iter().filter_map(run).collect();
    let best = lowest(&solutions)?;
    if let Some(plane) = &model.plane
        && let Some(mirror) = mirror_pose(plane, &best.c_t_o)
    {
        solutions.extend(run(&mirror));
    }
    let best = lowest(&solutions)?;
    let (Some(plane), Some(reference)) = (&model.plane, guesses.first()) else {
        return Some(best);
    };
    // Planar ambiguity: among the statistically tied minima, the one whose
    // plane normal is closest to the reference guess's.
    let normal = |pose: &Isometry3<f64>| pose.rotation * plane.o_t_plane.rotation * Vector3::z();
    let reference_normal = normal(reference);
    let tied = best.rms_px * best.rms_px * AMBIGUITY_COST_RATIO;
    let chosen = solutions
        .into_iter()
        .filter(|s| s.rms_px * s.rms_px <= tied)
        .min_by(|a, b| {
            let angle = |s: &PnpSolution| normal(&s.c_t_o).angle(&reference_normal);
            angle(a).total_cmp(&angle(b))
        })?;
    // The chosen start may have stopped at the iteration cap: polish it.
    lowest(&[chosen, run(&chosen.c_t_o).unwrap_or(chosen)])
}

/// The solution with the lowest reprojection error.
fn lowest(solutions: &[PnpSolution]) -> Option<PnpSolution> {
    solutions
        .iter()
        .copied()
        .min_by(|a, b| a.rms_px.total_cmp(&b.rms_px))
}

#[cfg(test)]
mod tests;

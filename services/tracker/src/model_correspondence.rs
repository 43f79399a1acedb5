//! Which blob is which model point (thesis Table 6.4 order), from the 3-D
//! model and its rough pose: the teach step's and the first frame's match.
//!
//! Hypotheses turn the rough pose about the object's z axis over the whole
//! circle ([`crate::pose_hypotheses`]); each is refined by assigning and
//! fitting the full-perspective pose in turn (`pose_fit`), so the
//! rough pose's centimetre, tilt and perspective errors are absorbed by
//! PnP instead of a 2-D similarity. The cheapest candidate whose pose stays
//! within [`MAX_TILT_ERROR_RAD`] of the rough tilt is accepted only when:
//! enough points are matched, their RMS reprojection residual is small
//! against the pattern's image size, and both its second-best assignment
//! under the fitted pose and the cheapest candidate assigning some point
//! another blob cost clearly more (a symmetric pattern fails here).

use common::config::TrackerConfig;
use common::msg::MAX_FEATURES;
use common::pnp::{ModelPlane, mirror_pose};
use nalgebra::{Isometry3, Vector3};

use crate::assignment::{Assignment, assign, rival, second_best};
use crate::error::CorrespondenceError;
use crate::pose_fit::{Candidate, Problem, shown};
use crate::pose_hypotheses::start_poses;
use crate::rough_view::{RoughView, centroid};
use crate::similarity::spread;

/// How far the fitted object z axis may lie from the rough one, rad: the
/// object must be the same way up as the rough pose says (its tilt is
/// trusted to +-30 deg). Beyond lies the other reading of a (nearly) planar
/// pattern that is mirror-symmetric, like the conrod about its x axis: the
/// object upside down, with the mirrored assignment.
pub const MAX_TILT_ERROR_RAD: f64 = std::f64::consts::FRAC_PI_2;
/// Fewest matched points for the perspective fit to verify anything (2 n -
/// 6 residual degrees of freedom: 4 points fit almost any 4 blobs); fewer
/// only when the model has fewer.
pub const MIN_VERIFIED_MATCHES: usize = 6;
/// Floor of the best candidate's cost per matched point in the ambiguity
/// ratio, px^2: detections are not better than a pixel-level fit of the
/// model, so a perfect synthetic fit must not make any alternative look
/// infinitely worse.
const RESIDUAL_FLOOR_PX2: f64 = 1.0;

/// The accepted correspondence.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCorrespondence {
    /// Per model point: the index of its detection, or `None`.
    pub matches: Vec<Option<usize>>,
    /// The pose fitted to the matched detections.
    pub c_t_o: Isometry3<f64>,
    /// Every model point projected at `c_t_o` (`None`: behind the camera).
    pub fitted_px: Vec<Option<[f64; 2]>>,
    /// RMS distance of the matched detections from their fitted projections, px.
    pub rms_residual_px: f64,
    /// Cost of the cheapest alternative over the best's matched cost (see
    /// [`crate::Correspondence::ambiguity_ratio`]); infinite if none exists.
    pub ambiguity_ratio: f64,
    /// Start poses tried, and how many settled within the tilt range.
    pub hypotheses: usize,
    pub candidates: usize,
}

/// Matches `detections` (image positions, px) to the model points of `rough`.
pub fn correspond_to_model(
    detections: &[[f64; 2]],
    rough: &RoughView,
    config: &TrackerConfig,
) -> Result<ModelCorrespondence, CorrespondenceError> {
    let points = &rough.object_points_m;
    if points.len() > MAX_FEATURES {
        let (count, max) = (points.len(), MAX_FEATURES);
        return Err(CorrespondenceError::TooManyModelPoints { count, max });
    }
    let needed = config
        .min_features
        .max(MIN_VERIFIED_MATCHES.min(points.len()))
        .max(1);
    let predicted = rough.predictions().iter().flatten().count();
    if predicted < needed {
        return Err(CorrespondenceError::TooFewPredictions { predicted, needed });
    }
    if detections.len() < needed {
        let detected = detections.len();
        return Err(CorrespondenceError::TooFewDetections { detected, needed });
    }
    let problem = Problem {
        camera: &rough.camera,
        points,
        detections,
        config,
    };
    let plane = ModelPlane::fit(points);
    let starts = start_poses(
        &rough.c_t_o,
        points,
        &centroid(points),
        &rough.camera,
        detections,
        config,
    );
    let candidates: Vec<Candidate> = starts
        .iter()
        .filter_map(|s| problem.settle(*s))
        .filter_map(|c| upright(&problem, plane.as_ref(), &rough.c_t_o, c))
        .collect();
    let best = candidates
        .iter()
        .filter(|c| c.assignment.matched() >= needed)
        .min_by(|a, b| cost(a).total_cmp(&cost(b)))
        .ok_or_else(|| {
            let most = candidates.iter().max_by_key(|c| c.assignment.matched());
            CorrespondenceError::TooFewMatches {
                matched: most.map_or(0, |c| c.assignment.matched()),
                needed,
                gate_px: most.map_or(config.correspondence_gate_px, |c| c.gate_px.round()),
            }
        })?;
    let a = &best.assignment;
    let rms_px = (a.matched_px2 / a.matched() as f64).sqrt();
    let fitted = problem.projected(&best.c_t_o);
    let spread_px = spread(&shown(&fitted));
    CorrespondenceError::check_residual(rms_px, spread_px, config.max_residual_fraction)?;
    let ratio = unambiguous(&problem, &fitted, best, &candidates)?;
    Ok(ModelCorrespondence {
        matches: a.columns.clone(),
        c_t_o: best.c_t_o,
        fitted_px: fitted
            .iter()
            .map(|p| Some(*p).filter(|p| p[0].is_finite()))
            .collect(),
        rms_residual_px: rms_px,
        ambiguity_ratio: ratio,
        hypotheses: starts.len(),
        candidates: candidates.len(),
    })
}

fn cost(c: &Candidate) -> f64 {
    c.assignment.cost_px2()
}

/// Angle between the object z axes of two poses cTo, rad.
fn tilt_rad(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.rotation * Vector3::z()).angle(&(b.rotation * Vector3::z()))
}

/// Turn about the object z axis taking pose `from` to pose `to`, deg.
fn turn_deg(from: &Isometry3<f64>, to: &Isometry3<f64>) -> f64 {
    let x = (from.rotation.inverse() * to.rotation) * Vector3::x();
    x.y.atan2(x.x).to_degrees()
}

/// `c` when its pose is within the tilt range of the rough pose; else its
/// planar mirror (the same assignment, the other minimum of a nearly planar
/// pattern) if that is; else `None`.
fn upright(
    problem: &Problem<'_>,
    plane: Option<&ModelPlane>,
    rough: &Isometry3<f64>,
    c: Candidate,
) -> Option<Candidate> {
    if tilt_rad(rough, &c.c_t_o) <= MAX_TILT_ERROR_RAD {
        return Some(c);
    }
    let mirrored = mirror_pose(plane?, &c.c_t_o)?;
    let refitted = problem.fit_pose(&mirrored, &c.assignment)?;
    (tilt_rad(rough, &refitted) <= MAX_TILT_ERROR_RAD)
        .then(|| problem.candidate_at(refitted))
        .flatten()
}

/// The ambiguity ratio of `best` (at least the configured one), or why not.
fn unambiguous(
    problem: &Problem<'_>,
    fitted: &[[f64; 2]],
    best: &Candidate,
    candidates: &[Candidate],
) -> Result<f64, CorrespondenceError> {
    let a = &best.assignment;
    let required = problem.config.ambiguity_ratio;
    let floor = RESIDUAL_FLOOR_PX2 * a.matched() as f64;
    // The unmatched charge of the best is common ground, not evidence.
    let ratio = |alt: &Assignment| (alt.cost_px2() - a.unmatched_px2) / a.matched_px2.max(floor);
    let mut worst = f64::INFINITY;
    if let Some(alt) = second_best(fitted, problem.detections, best.gate_px, a) {
        let r = ratio(&alt);
        if r < required {
            return Err(CorrespondenceError::Ambiguous {
                what: "second-best assignment under the fitted object pose",
                best_px2: a.cost_px2(),
                second_px2: alt.cost_px2(),
                ratio: r,
                required,
            });
        }
        worst = r;
    }
    // Each rival under the best's gate, so that the costs compare.
    let closest_rival = candidates
        .iter()
        .filter(|c| rival(a, &c.assignment))
        .filter_map(|c| {
            let at = assign(
                &problem.projected(&c.c_t_o),
                problem.detections,
                best.gate_px,
                &[],
            )?;
            Some((c, at))
        })
        .filter(|(_, at)| rival(a, at))
        .min_by(|x, y| x.1.cost_px2().total_cmp(&y.1.cost_px2()));
    if let Some((c, alt)) = closest_rival {
        let r = ratio(&alt);
        if r < required {
            return Err(CorrespondenceError::AmbiguousPose {
                turn_deg: turn_deg(&best.c_t_o, &c.c_t_o),
                best_px2: a.cost_px2(),
                second_px2: alt.cost_px2(),
                ratio: r,
                required,
            });
        }
        worst = worst.min(r);
    }
    Ok(worst)
}

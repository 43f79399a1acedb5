//! Which blob is which model point (thesis Table 6.4 order), from the
//! model's rough prediction of the pattern.
//!
//! The rough object pose is centimetres and tens of degrees off, so the
//! projected pattern differs from the image by a translation, a rotation
//! about the optical axis and a scale. Each hypothesis of the rotation (a
//! grid over the search range) is refined ICP-like: assign (Kuhn-Munkres on
//! squared distances, the mean offset removed first), fit a similarity to
//! the matched pairs, re-assign, with a gate shrinking from the pattern's
//! size to the configured one. The cheapest result is accepted only if it
//! is clearly cheaper than the second-best assignment under the same fit
//! and than the best assignment of any other hypothesis.

use common::config::TrackerConfig;
use common::msg::MAX_FEATURES;

use crate::assignment::{Assignment, assign, rival, second_best};
use crate::error::CorrespondenceError;
use crate::similarity::{Similarity, mean, spread};

/// Spacing of the rotation hypotheses, rad: ICP converges from within half
/// of it for the elongated conrod pattern.
const HYPOTHESIS_STEP_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;
const MAX_ICP_ITERATIONS: usize = 30;
/// Floor of the best assignment's cost per matched point in the ambiguity
/// ratio, px^2: detections are not better than a pixel-level fit of the
/// model, so a perfect synthetic fit must not make any alternative look
/// infinitely worse.
const RESIDUAL_FLOOR_PX2: f64 = 1.0;

/// The accepted correspondence.
#[derive(Debug, Clone, PartialEq)]
pub struct Correspondence {
    /// Per model point: the index of its detection, or `None`.
    pub matches: Vec<Option<usize>>,
    /// Maps the model's predictions onto the image.
    pub transform: Similarity,
    /// RMS distance of the matched detections from the fitted predictions, px.
    pub rms_residual_px: f64,
    /// Cost of the cheapest alternative (second-best assignment, or best of
    /// another pose hypothesis) over the best's matched cost (floored at
    /// 1 px^2 per match; the best's unmatched charge is left out of both):
    /// at least [`TrackerConfig::ambiguity_ratio`], infinite if none exists.
    pub ambiguity_ratio: f64,
}

#[derive(Debug, Clone)]
struct Hypothesis {
    assignment: Assignment,
    transform: Similarity,
    /// The final gate of this hypothesis, px.
    gate_px: f64,
}

/// The configured gate, raised in proportion to the pattern's image size
/// (`scale` times the predictions' spread): residuals of the rough model
/// grow with it.
fn final_gate_px(config: &TrackerConfig, scale: f64, points: &[[f64; 2]]) -> f64 {
    let relative = 2.0 * config.max_residual_fraction * scale * spread(points);
    config.correspondence_gate_px.max(relative)
}

/// Matches `detections` (image positions, px) to the model points whose
/// `predictions` (index = model point) are given.
pub fn correspond(
    detections: &[[f64; 2]],
    predictions: &[Option<[f64; 2]>],
    config: &TrackerConfig,
) -> Result<Correspondence, CorrespondenceError> {
    if predictions.len() > MAX_FEATURES {
        let (count, max) = (predictions.len(), MAX_FEATURES);
        return Err(CorrespondenceError::TooManyModelPoints { count, max });
    }
    let needed = config.min_features;
    let (model, points): (Vec<usize>, Vec<[f64; 2]>) = predictions
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            p.filter(|p| p[0].is_finite() && p[1].is_finite())
                .map(|p| (i, p))
        })
        .unzip();
    if points.len() < needed {
        let predicted = points.len();
        return Err(CorrespondenceError::TooFewPredictions { predicted, needed });
    }
    if detections.len() < needed {
        let detected = detections.len();
        return Err(CorrespondenceError::TooFewDetections { detected, needed });
    }
    let hypotheses: Vec<Hypothesis> = rotations(config.max_rotation_deg.to_radians())
        .filter_map(|r| {
            refine(
                &points,
                detections,
                initial(&points, detections, r, config),
                config,
            )
        })
        .collect();
    let best = hypotheses
        .iter()
        .min_by(|a, b| a.assignment.cost_px2().total_cmp(&b.assignment.cost_px2()))
        .filter(|h| h.assignment.matched() >= needed)
        .ok_or_else(|| {
            let matched = hypotheses
                .iter()
                .map(|h| h.assignment.matched())
                .max()
                .unwrap_or(0);
            CorrespondenceError::TooFewMatches {
                matched,
                needed,
                gate_px: config.correspondence_gate_px,
            }
        })?;
    let a = &best.assignment;
    let rms_px = (a.matched_px2 / a.matched() as f64).sqrt();
    let spread_px = best.transform.scale * spread(&points);
    CorrespondenceError::check_residual(rms_px, spread_px, config.max_residual_fraction)?;
    let gate = best.gate_px;
    let fitted: Vec<[f64; 2]> = points.iter().map(|&p| best.transform.apply(p)).collect();
    let alternatives = [
        (
            "second-best assignment",
            second_best(&fitted, detections, gate, a),
        ),
        (
            "best assignment of another pattern pose",
            hypotheses
                .iter()
                .filter(|h| rival(a, &h.assignment))
                .map(|h| h.assignment.clone())
                .min_by(|x, y| x.cost_px2().total_cmp(&y.cost_px2())),
        ),
    ];
    let floor = RESIDUAL_FLOOR_PX2 * a.matched() as f64;
    let mut ratio = f64::INFINITY;
    for (what, alternative) in alternatives {
        let Some(alt) = alternative else { continue };
        // The unmatched charge of the best is common ground, not evidence.
        let r = (alt.cost_px2() - a.unmatched_px2) / a.matched_px2.max(floor);
        if r < config.ambiguity_ratio {
            return Err(CorrespondenceError::Ambiguous {
                what,
                best_px2: a.cost_px2(),
                second_px2: alt.cost_px2(),
                ratio: r,
                required: config.ambiguity_ratio,
            });
        }
        ratio = ratio.min(r);
    }
    let mut matches = vec![None; predictions.len()];
    for (row, col) in a.columns.iter().enumerate() {
        matches[model[row]] = *col;
    }
    Ok(Correspondence {
        matches,
        transform: best.transform,
        rms_residual_px: rms_px,
        ambiguity_ratio: ratio,
    })
}

/// Rotation hypotheses over [-max, max] (the whole circle once for 180 deg).
fn rotations(max_rad: f64) -> impl Iterator<Item = f64> {
    let full = max_rad >= std::f64::consts::PI - 1e-9;
    let steps = ((2.0 * max_rad / HYPOTHESIS_STEP_RAD).ceil() as usize).max(1);
    let step = 2.0 * max_rad / steps as f64;
    let count = if full { steps } else { steps + 1 };
    (0..count).map(move |k| -max_rad + k as f64 * step)
}

/// Hypothesis start: rotation `r`, the scale of the spreads when both sets
/// are about the same size (else 1), the mean offset removed.
fn initial(
    points: &[[f64; 2]],
    detections: &[[f64; 2]],
    r: f64,
    config: &TrackerConfig,
) -> Similarity {
    let comparable = 2 * detections.len() >= points.len() && detections.len() <= 2 * points.len();
    let ratio = spread(detections) / spread(points);
    let max = config.max_scale_ratio;
    let scale = if comparable && ratio.is_finite() {
        // max-then-min, not clamp: an unvalidated config must not panic.
        ratio.max(1.0 / max).min(max)
    } else {
        1.0
    };
    Similarity::aligning_means(scale, r, points, &[mean(detections)])
}

/// ICP from `start`; `None` when the fit leaves the rotation or scale
/// search range (another hypothesis covers that pose, or none should).
fn refine(
    points: &[[f64; 2]],
    detections: &[[f64; 2]],
    start: Similarity,
    config: &TrackerConfig,
) -> Option<Hypothesis> {
    let mut final_gate = final_gate_px(config, start.scale, points);
    let mut gate = (start.scale * spread(points)).max(final_gate);
    let mut transform = start;
    let mut previous: Option<Vec<Option<usize>>> = None;
    for _ in 0..MAX_ICP_ITERATIONS {
        let fitted: Vec<[f64; 2]> = points.iter().map(|&p| transform.apply(p)).collect();
        let a = assign(&fitted, detections, gate, &[])?;
        let (from, to): (Vec<[f64; 2]>, Vec<[f64; 2]>) = a
            .columns
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.map(|j| (points[i], detections[j])))
            .unzip();
        if from.len() < 2 {
            break;
        }
        transform = Similarity::fit(&from, &to)?;
        final_gate = final_gate_px(config, transform.scale, points);
        let settled = gate <= final_gate && previous.as_ref() == Some(&a.columns);
        if settled {
            break;
        }
        previous = Some(a.columns);
        gate = (0.5 * gate).max(final_gate);
    }
    let in_range = transform.rotation_rad.abs()
        <= config.max_rotation_deg.to_radians() + 0.5 * HYPOTHESIS_STEP_RAD
        && transform.scale <= config.max_scale_ratio
        && transform.scale >= 1.0 / config.max_scale_ratio;
    let fitted: Vec<[f64; 2]> = points.iter().map(|&p| transform.apply(p)).collect();
    let assignment = assign(&fitted, detections, final_gate, &[])?;
    in_range.then_some(Hypothesis {
        assignment,
        transform,
        gate_px: final_gate,
    })
}

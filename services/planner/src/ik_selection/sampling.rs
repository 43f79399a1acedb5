//! Dense sampling of the interpolated image paths (eqs. 5.7-5.8) and their
//! margin (eq. 5.9).

use super::types::{IkSelectionError, Roi, Scene, SelectionOptions, Visibility, check_joints};
use common::robot::JointVector;
use nalgebra::Point3;

/// Per object point: (u, v) px, `None` behind the camera.
type Projections = Vec<Option<[f64; 2]>>;

/// Traces q(zeta) = q_start + zeta (q_goal - q_start), zeta in [0, 1], in
/// the image (eqs. 5.7-5.8) and returns the paths with their margin of
/// eq. 5.9 (see [`SelectionOptions`] for the sampling).
pub fn trace_visibility(
    scene: &Scene<'_>,
    q_start_rad: &JointVector,
    q_goal_rad: &JointVector,
    roi: &Roi,
    options: &SelectionOptions,
) -> Result<Visibility, IkSelectionError> {
    scene.validate()?;
    roi.validate()?;
    options.validate()?;
    check_joints("q_start_rad", q_start_rad)?;
    check_joints("q_goal_rad", q_goal_rad)?;
    Ok(trace_unchecked(
        scene,
        q_start_rad,
        q_goal_rad,
        roi,
        options,
    ))
}

/// [`trace_visibility`] on validated input.
pub(super) fn trace_unchecked(
    scene: &Scene<'_>,
    q_start_rad: &JointVector,
    q_goal_rad: &JointVector,
    roi: &Roi,
    options: &SelectionOptions,
) -> Visibility {
    let b_points: Vec<Point3<f64>> = scene.o_points_m.iter().map(|p| scene.b_t_o * p).collect();
    let project = |zeta: f64| -> Projections {
        // Both ends exactly: the last sample is the IK solution itself, and
        // a path with q_goal = q_start does not move by rounding.
        let q: JointVector = if zeta == 1.0 {
            *q_goal_rad
        } else {
            std::array::from_fn(|j| q_start_rad[j] + zeta * (q_goal_rad[j] - q_start_rad[j]))
        };
        let c_t_b = scene.arm.camera_pose(&q, scene.e_t_c).inverse();
        b_points
            .iter()
            .map(|p| scene.camera.project(&(c_t_b * p)))
            .collect()
    };
    let last = (options.initial_samples - 1) as f64;
    let mut samples: Vec<(f64, Projections)> = (0..options.initial_samples)
        .map(|i| {
            let zeta = i as f64 / last;
            (zeta, project(zeta))
        })
        .collect();
    let mut truncated = false;
    // Breadth-first halving: when the budget runs out, the resolution is
    // uneven by at most one level instead of fine at the start only.
    loop {
        let mut refined = Vec::with_capacity(2 * samples.len());
        let mut inserted = 0;
        let budget = options.max_samples.saturating_sub(samples.len());
        let mut iter = samples.into_iter().peekable();
        while let Some(current) = iter.next() {
            let midpoint = iter
                .peek()
                .filter(|next| needs_split(&current, next, roi, options))
                .map(|next| 0.5 * (current.0 + next.0));
            refined.push(current);
            if let Some(zeta) = midpoint {
                if inserted < budget {
                    refined.push((zeta, project(zeta)));
                    inserted += 1;
                } else {
                    truncated = true;
                }
            }
        }
        samples = refined;
        if inserted == 0 {
            break;
        }
    }
    summarize(samples, roi, truncated)
}

/// The step of one point between two samples if the refinement cares about
/// it: a chord of length `step` whose nearer end is more than `step` outside
/// the ROI cannot reach it, so finer samples there change no margin >= 0.
fn step_near_roi_px(a: [f64; 2], b: [f64; 2], roi: &Roi) -> Option<f64> {
    let step = (a[0] - b[0]).hypot(a[1] - b[1]);
    let outside = |uv: [f64; 2]| (-roi.border_distance_px(uv)).max(0.0);
    (outside(a).min(outside(b)) <= step).then_some(step)
}

fn needs_split(
    a: &(f64, Projections),
    b: &(f64, Projections),
    roi: &Roi,
    options: &SelectionOptions,
) -> bool {
    if 0.5 * (b.0 - a.0) < options.min_zeta_step {
        return false;
    }
    a.1.iter().zip(&b.1).any(|pair| match pair {
        (Some(pa), Some(pb)) => {
            step_near_roi_px(*pa, *pb, roi).is_some_and(|step| step > options.max_step_px)
        }
        // Locates where a point passes behind the camera.
        (Some(_), None) | (None, Some(_)) => true,
        (None, None) => false,
    })
}

fn summarize(samples: Vec<(f64, Projections)>, roi: &Roi, truncated: bool) -> Visibility {
    let points = samples.first().map_or(0, |(_, s)| s.len());
    let mut margin_px = f64::INFINITY;
    let mut worst = (0.0, 0);
    let mut first_hidden: Option<(f64, usize)> = None;
    let mut hidden_samples = 0;
    for (zeta, projections) in &samples {
        for (point, uv) in projections.iter().enumerate() {
            match uv {
                Some(uv) => {
                    let distance_px = roi.border_distance_px(*uv);
                    if distance_px < margin_px {
                        margin_px = distance_px;
                        worst = (*zeta, point);
                    }
                }
                None => {
                    hidden_samples += 1;
                    first_hidden.get_or_insert((*zeta, point));
                }
            }
        }
    }
    if let Some(hidden) = first_hidden {
        margin_px = f64::NEG_INFINITY;
        worst = hidden;
    }
    let largest_step_px = samples
        .windows(2)
        .flat_map(|pair| {
            pair[0].1.iter().zip(&pair[1].1).filter_map(|uv| match uv {
                (Some(a), Some(b)) => step_near_roi_px(*a, *b, roi),
                _ => None,
            })
        })
        .fold(0.0, f64::max);
    let image_paths_px = (0..points)
        .map(|point| samples.iter().map(|(_, s)| s[point]).collect())
        .collect();
    Visibility {
        margin_px,
        continuous: margin_px >= 0.0,
        worst_zeta: worst.0,
        worst_point: worst.1,
        hidden_samples,
        zeta: samples.into_iter().map(|(zeta, _)| zeta).collect(),
        image_paths_px,
        largest_step_px,
        truncated,
    }
}

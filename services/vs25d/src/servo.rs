//! One step of 2 1/2-D visual servoing: correspondences in, camera twist out
//! (thesis 3.2: estimation, decomposition, error, law).

use nalgebra::{Vector3, Vector6};

use crate::decomposition::{
    HomographyDecomposition, choose_by_prior_normal, choose_by_second_plane, choose_nearest,
    decompose, visibility_filter,
};
use crate::error::Vs25dError;
use crate::homography::{
    Homography, HomographyMethod, MethodChoice, estimate_auto, estimate_planar,
    estimate_virtual_parallax,
};
use crate::law::{
    DepthRatios, ReferencePoint, camera_twist, error_25d, interaction_matrix,
    parallax_depth_ratios, parallax_observability, plane_depth_ratios, theta_r,
};
use crate::plane::{check_correspondences, second_plane_triple, select_plane_triple};

/// Tuning and the off-line knowledge of the law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vs25dConfig {
    /// lambda of eq. 3.12, 1/s.
    pub lambda_per_s: f64,
    /// d*, distance of pi from the desired camera, m: "approximated
    /// off-line when the desired training image is acquired" (3.2.3).
    pub d_star_m: f64,
    pub method: MethodChoice,
    /// [`MethodChoice::Auto`]: RMS transfer error (normalized units) up to
    /// which the points count as related by one homography (planar target
    /// or no translation): about the image noise over the focal length.
    pub planar_tolerance: f64,
    /// Normal assumed when none can be observed nor remembered (pure
    /// rotation at the first step), and the first choice of a planar target
    /// (no second plane): n* in F*, facing the camera (n*^T m* > 0).
    pub prior_normal: Vector3<f64>,
    /// |t/d*| below which the decomposition's n* is not trusted (it is
    /// undetermined at t = 0 and dominated by noise near it): the remembered
    /// normal is used instead. Dimensionless.
    pub min_translation_for_normal: f64,
    /// [`parallax_observability`] below which an off-plane reference
    /// point's parallax is not measured (remembered or taken as 0).
    pub min_parallax: f64,
}

impl Vs25dConfig {
    /// Defaults: prior normal e3, both thresholds 1e-2 (about the normal's
    /// and the parallax's noise floor for 0.5 px at f = 1000 px, thesis
    /// 3.4.3-like scenes), planar tolerance 1e-3 (1 px at f = 1000 px).
    pub fn new(lambda_per_s: f64, d_star_m: f64, method: MethodChoice) -> Self {
        Self {
            lambda_per_s,
            d_star_m,
            method,
            planar_tolerance: 1e-3,
            prior_normal: Vector3::z(),
            min_translation_for_normal: 1e-2,
            min_parallax: 1e-2,
        }
    }

    /// Every parameter in its range (checked by each step, too).
    pub fn validate(&self) -> Result<(), Vs25dError> {
        let invalid = |name, value, expected| {
            Err(Vs25dError::InvalidParameter {
                name,
                value,
                expected,
            })
        };
        if !(self.lambda_per_s.is_finite() && self.lambda_per_s >= 0.0) {
            return invalid("lambda_per_s", self.lambda_per_s, "finite and >= 0");
        }
        if !(self.d_star_m.is_finite() && self.d_star_m > 0.0) {
            return invalid("d_star_m", self.d_star_m, "finite and > 0 m");
        }
        for (name, value) in [
            (
                "min_translation_for_normal",
                self.min_translation_for_normal,
            ),
            ("min_parallax", self.min_parallax),
            ("planar_tolerance", self.planar_tolerance),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return invalid(name, value, "finite and >= 0");
            }
        }
        let n = self.prior_normal.norm();
        if !(n.is_finite() && n > 0.0) {
            return invalid("|prior_normal|", n, "a finite non-zero vector");
        }
        Ok(())
    }
}

/// What one step hands to the next (B.4: "the solution nearest to the
/// previous one"). Keep the plane triple fixed while it is in use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoMemory {
    pub plane: [usize; 3],
    /// The chosen solution; `normal_observable` says whether its normal is
    /// an estimate (then B.4's nearest rule uses it) or a placeholder.
    pub decomposition: HomographyDecomposition,
    pub reference: usize,
    /// beta of an off-plane reference point, once measured.
    pub reference_parallax: Option<f64>,
}

/// One step's correspondences, all in normalized image coordinates.
#[derive(Debug, Clone, Copy)]
pub struct Vs25dInput<'a> {
    pub current: &'a [[f64; 2]],
    pub desired: &'a [[f64; 2]],
    /// The three points of pi; `None`: the previous step's, or chosen by
    /// [`select_plane_triple`] at the first step.
    pub plane: Option<[usize; 3]>,
    /// Index of the reference point P_j (eq. 3.4); on pi (one of `plane`, or
    /// any point of a planar target) eqs. 3.17/3.18 hold exactly.
    pub reference: usize,
    pub previous: Option<&'a ServoMemory>,
}

/// How the servo solution was picked among the visible ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChoiceRule {
    /// Only one solution passed B.3.
    Unique,
    /// Nearest to the previous step's (B.4).
    Nearest,
    /// Common to a second virtual plane's homography (B.4, first step).
    SecondPlane,
    /// Normal closest to `Vs25dConfig::prior_normal`.
    PriorNormal,
}

/// Where the reference point's depth ratios came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceDepth {
    /// On pi: eqs. 3.17 / 3.18.
    OnPlane,
    /// Off pi, parallax measured now ([`parallax_depth_ratios`]).
    ParallaxMeasured,
    /// Off pi, parallax remembered from an earlier step.
    ParallaxRemembered,
    /// Off pi, parallax never measured: taken as 0 (Z/Z* stays exact when
    /// t = 0; rho_1 is that of the ray's intersection with pi).
    PlaneApproximation,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnostics {
    /// Solutions of B.2 and survivors of B.3.
    pub solutions: usize,
    pub visible: usize,
    /// RMS transfer error of the planar fit of all points (normalized
    /// units) when [`MethodChoice::Auto`] computed it, else NaN.
    pub planar_rms: f64,
    pub rule: ChoiceRule,
    /// The normal came from the previous step (t/d* too small to observe it).
    pub normal_from_memory: bool,
    pub depth: DepthRatios,
    pub reference_depth: ReferenceDepth,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vs25dOutput {
    /// v_c = [v (m/s); omega (rad/s)], camera in current-camera coordinates.
    pub twist: Vector6<f64>,
    /// e of eq. 3.4: [x - x*, y - y*, log(Z/Z*), theta r (rad) of c*Rc].
    pub error: Vector6<f64>,
    /// The chosen solution (its normal possibly from memory or the prior).
    pub decomposition: HomographyDecomposition,
    pub homography: Homography,
    pub plane: [usize; 3],
    pub diagnostics: Diagnostics,
    /// Pass as `previous` to the next step.
    pub memory: ServoMemory,
}

/// The points B.3 checks: the plane triple, or every point of a planar target.
fn plane_points(
    method: HomographyMethod,
    desired: &[[f64; 2]],
    plane: [usize; 3],
) -> Vec<[f64; 2]> {
    match method {
        HomographyMethod::Planar => desired.to_vec(),
        HomographyMethod::VirtualParallax => plane.iter().map(|&i| desired[i]).collect(),
    }
}

/// H of `plane` by the configured estimator, and the planar fit's RMS
/// (NaN when not computed).
fn estimate_step(
    config: &Vs25dConfig,
    input: &Vs25dInput,
    plane: [usize; 3],
) -> Result<(Homography, f64), Vs25dError> {
    let (current, desired) = (input.current, input.desired);
    match config.method {
        MethodChoice::Planar => Ok((estimate_planar(current, desired)?, f64::NAN)),
        MethodChoice::VirtualParallax => Ok((
            estimate_virtual_parallax(current, desired, plane)?,
            f64::NAN,
        )),
        MethodChoice::Auto => estimate_auto(current, desired, plane, config.planar_tolerance),
    }
}

/// Every decomposition of `homography` (the count) and the B.3 survivors.
fn visible_solutions(
    homography: &Homography,
    desired: &[[f64; 2]],
    plane: [usize; 3],
) -> (usize, Vec<HomographyDecomposition>) {
    let all = decompose(&homography.matrix);
    let visible = visibility_filter(&all, &plane_points(homography.method, desired, plane));
    (all.len(), visible)
}

/// B.4 at the first step: the visible solutions of the virtual parallax
/// homography of a second plane sharing at most one point with `plane`.
fn second_plane_solutions(
    input: &Vs25dInput,
    plane: [usize; 3],
) -> Option<Vec<HomographyDecomposition>> {
    let second = second_plane_triple(input.current, input.desired, plane)?;
    let h = estimate_virtual_parallax(input.current, input.desired, second).ok()?;
    Some(visible_solutions(&h, input.desired, second).1)
}

/// One step: H of pi (appendix A), its decompositions filtered by B.3 and
/// chosen by B.4, the error of eq. 3.4 and v_c = -lambda L^-1 e (eq. 3.13)
/// with Z = rho_1 d*.
pub fn vs25d_twist(input: &Vs25dInput, config: &Vs25dConfig) -> Result<Vs25dOutput, Vs25dError> {
    config.validate()?;
    check_correspondences(input.current, input.desired)?;
    let len = input.current.len();
    if input.reference >= len {
        return Err(Vs25dError::IndexOutOfRange {
            index: input.reference,
            len,
        });
    }
    let plane = match (input.plane, input.previous) {
        (Some(p), _) => p,
        (None, Some(prev)) => prev.plane,
        (None, None) => select_plane_triple(input.current, input.desired)?,
    };
    // A memory of another plane (or reference point) is not comparable.
    let previous = input.previous.filter(|p| p.plane == plane);
    let (homography, planar_rms) = estimate_step(config, input, plane)?;
    let method = homography.method;
    let (solutions, visible) = visible_solutions(&homography, input.desired, plane);
    if visible.is_empty() {
        return Err(Vs25dError::NoVisibleSolution);
    }
    let remembered = previous.filter(|p| p.decomposition.normal_observable);
    let by_prior = |v: &[HomographyDecomposition]| {
        choose_by_prior_normal(v, &config.prior_normal).map(|i| (i, ChoiceRule::PriorNormal))
    };
    let choice = if visible.len() == 1 {
        Some((0, ChoiceRule::Unique))
    } else if let Some(prev) = remembered {
        choose_nearest(&visible, &prev.decomposition).map(|i| (i, ChoiceRule::Nearest))
    } else if method == HomographyMethod::VirtualParallax {
        second_plane_solutions(input, plane)
            .and_then(|other| choose_by_second_plane(&visible, &other))
            .map(|i| (i, ChoiceRule::SecondPlane))
            .or_else(|| by_prior(&visible))
    } else {
        by_prior(&visible)
    };
    let (index, rule) = choice.ok_or(Vs25dError::NoVisibleSolution)?;
    let mut chosen = visible[index];
    let mut normal_from_memory = false;
    let weak =
        !chosen.normal_observable || chosen.t_over_d.norm() < config.min_translation_for_normal;
    if weak {
        if let Some(prev) = remembered {
            chosen.normal = prev.decomposition.normal;
            chosen.normal_observable = true;
            normal_from_memory = true;
        } else {
            if !chosen.normal_observable {
                chosen.normal = config.prior_normal.normalize();
            }
            chosen.normal_observable = false;
        }
    }

    let reference = ReferencePoint {
        current: input.current[input.reference],
        desired: input.desired[input.reference],
    };
    let remembered_beta = previous
        .filter(|p| p.reference == input.reference)
        .and_then(|p| p.reference_parallax);
    let on_plane = method == HomographyMethod::Planar || plane.contains(&input.reference);
    let measured = (!on_plane
        && parallax_observability(&chosen, reference.current) >= config.min_parallax)
        .then(|| parallax_depth_ratios(&chosen, &reference, None).ok())
        .flatten();
    let (depth, reference_depth) = if on_plane {
        (
            plane_depth_ratios(&chosen, &reference)?,
            ReferenceDepth::OnPlane,
        )
    } else if let Some(depth) = measured {
        (depth, ReferenceDepth::ParallaxMeasured)
    } else if let Some(beta) = remembered_beta {
        let depth = parallax_depth_ratios(&chosen, &reference, Some(beta))?;
        (depth, ReferenceDepth::ParallaxRemembered)
    } else {
        let depth = parallax_depth_ratios(&chosen, &reference, Some(0.0))?;
        (depth, ReferenceDepth::PlaneApproximation)
    };

    let theta_r = theta_r(&chosen);
    let error = error_25d(&reference, depth.z_over_z_star, &theta_r);
    let [x, y] = reference.current;
    let l = interaction_matrix(x, y, depth.rho1, config.d_star_m, &theta_r);
    let twist = camera_twist(&l, &error, config.lambda_per_s)?;
    let reference_parallax = match reference_depth {
        ReferenceDepth::ParallaxMeasured | ReferenceDepth::ParallaxRemembered => {
            Some(depth.parallax)
        }
        ReferenceDepth::OnPlane | ReferenceDepth::PlaneApproximation => None,
    };
    Ok(Vs25dOutput {
        twist,
        error,
        decomposition: chosen,
        homography,
        plane,
        diagnostics: Diagnostics {
            solutions,
            visible: visible.len(),
            planar_rms,
            rule,
            normal_from_memory,
            depth,
            reference_depth,
        },
        memory: ServoMemory {
            plane,
            decomposition: chosen,
            reference: input.reference,
            reference_parallax,
        },
    })
}

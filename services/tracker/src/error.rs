//! Why the tracker could not be started: one line each, saying what was
//! found against what was needed, and what to change.

use thiserror::Error;

/// The usual way out when the image cannot be matched to the model.
const BY_HAND: &str = "place the features by hand with [model.tracker] explicit_correspondence";

#[derive(Debug, Clone, PartialEq, Error)]
pub enum CorrespondenceError {
    #[error("{count} model points, at most {max} can be tracked")]
    TooManyModelPoints { count: usize, max: usize },
    #[error(
        "only {predicted} model points project in front of the camera at the rough pose, \
         {needed} needed: check [model] object_pose and e_t_c"
    )]
    TooFewPredictions { predicted: usize, needed: usize },
    #[error(
        "only {detected} feature-like blobs in the image, {needed} needed: frame the object \
         or relax the [model.tracker] blob filters"
    )]
    TooFewDetections { detected: usize, needed: usize },
    #[error(
        "only {matched} model points match a blob within {gate_px} px under any pattern \
         pose tried, {needed} needed: check [model] object_pose, or {BY_HAND}"
    )]
    TooFewMatches {
        matched: usize,
        needed: usize,
        gate_px: f64,
    },
    #[error(
        "ambiguous correspondence: the {what} costs {second_px2:.1} px^2 against \
         {best_px2:.1} px^2 for the best (ratio {ratio:.2}, {required} needed): {BY_HAND}"
    )]
    Ambiguous {
        what: &'static str,
        best_px2: f64,
        second_px2: f64,
        ratio: f64,
        required: f64,
    },
    #[error(
        "ambiguous correspondence: the object turned {turn_deg:.0} deg about its z axis \
         matches the blobs almost as well ({second_px2:.1} px^2 against {best_px2:.1} px^2, \
         ratio {ratio:.2}, {required} needed), the pattern looks alike both ways: {BY_HAND}"
    )]
    AmbiguousPose {
        turn_deg: f64,
        best_px2: f64,
        second_px2: f64,
        ratio: f64,
        required: f64,
    },
    #[error(
        "matched features are {rms_px:.2} px RMS from the fitted model pattern, \
         at most {max_px:.2} px allowed (max_residual_fraction of its {spread_px:.0} px \
         spread): check [model] object_points_m, or {BY_HAND}"
    )]
    ResidualTooLarge {
        rms_px: f64,
        max_px: f64,
        spread_px: f64,
    },
    #[error("explicit correspondence names model point {model_index}, the model has {count}")]
    ExplicitIndexOutOfRange { model_index: usize, count: usize },
    #[error(
        "only {found} of the {listed} explicitly placed features were found unambiguously, \
         {needed} needed"
    )]
    ExplicitNotFound {
        found: usize,
        listed: usize,
        needed: usize,
    },
    #[error("explicit correspondence names model point {model_index} twice")]
    ExplicitDuplicate { model_index: usize },
    #[error(
        "only {found} of the {count} model points found in the reference image (missing \
         {}), the controller needs every one: frame the whole object in the reference view, \
         or {BY_HAND}", list(.missing)
    )]
    IncompleteReference {
        found: usize,
        count: usize,
        missing: Vec<usize>,
    },
}

impl CorrespondenceError {
    /// `ResidualTooLarge` when the matched RMS `rms_px` exceeds
    /// `max_residual_fraction` of the fitted pattern's spread.
    pub fn check_residual(
        rms_px: f64,
        spread_px: f64,
        max_residual_fraction: f64,
    ) -> Result<(), Self> {
        let max_px = max_residual_fraction * spread_px;
        if rms_px > max_px {
            return Err(CorrespondenceError::ResidualTooLarge {
                rms_px,
                max_px,
                spread_px,
            });
        }
        Ok(())
    }
}

/// "1, 4, 7".
fn list(indices: &[usize]) -> String {
    let text: Vec<String> = indices.iter().map(|i| i.to_string()).collect();
    text.join(", ")
}

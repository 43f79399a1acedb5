//! Why the tracker could not be started: one line each, saying what was
//! found against what was needed.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum CorrespondenceError {
    #[error("{count} model points, at most {max} can be tracked")]
    TooManyModelPoints { count: usize, max: usize },
    #[error("only {predicted} model points have an image prediction, {needed} needed")]
    TooFewPredictions { predicted: usize, needed: usize },
    #[error("only {detected} feature-like blobs in the image, {needed} needed")]
    TooFewDetections { detected: usize, needed: usize },
    #[error(
        "only {matched} model points match a blob within {gate_px} px under any pattern \
         pose within the search range, {needed} needed"
    )]
    TooFewMatches {
        matched: usize,
        needed: usize,
        gate_px: f64,
    },
    #[error(
        "ambiguous correspondence: the {what} costs {second_px2:.1} px^2 against \
         {best_px2:.1} px^2 for the best (ratio {ratio:.2}, {required} needed)"
    )]
    Ambiguous {
        what: &'static str,
        best_px2: f64,
        second_px2: f64,
        ratio: f64,
        required: f64,
    },
    #[error(
        "matched features are {rms_px:.2} px RMS from the fitted model pattern, \
         at most {max_px:.2} px allowed (max_residual_fraction of its {spread_px:.0} px spread)"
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
}

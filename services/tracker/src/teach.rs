//! The teach step's reference features: every model point's position in
//! the reference image, or an error. A partial reference is never the
//! result: the controller needs a desired position for every model point.

use common::reference::ReferenceFeature;

use crate::error::CorrespondenceError;
use crate::tracker::TrackedFeature;

/// The valid `features` (one per model point, as [`crate::Tracker::features`]
/// gives them) as reference features, when every model point is valid.
pub fn reference_features(
    features: &[TrackedFeature],
) -> Result<Vec<ReferenceFeature>, CorrespondenceError> {
    let missing: Vec<usize> = features
        .iter()
        .filter(|f| !f.valid)
        .map(|f| f.model_index)
        .collect();
    if !missing.is_empty() {
        return Err(CorrespondenceError::IncompleteReference {
            found: features.len() - missing.len(),
            count: features.len(),
            missing,
        });
    }
    let reference = features.iter().map(|f| ReferenceFeature {
        model_index: u32::try_from(f.model_index).unwrap_or(u32::MAX),
        u_px: f.uv_px[0],
        v_px: f.uv_px[1],
    });
    Ok(reference.collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feature(model_index: usize, valid: bool) -> TrackedFeature {
        TrackedFeature {
            model_index,
            uv_px: [100.0 + model_index as f64, 50.0],
            valid,
            area_px: 200.0,
            frames_lost: u32::from(!valid),
        }
    }

    #[test]
    fn a_reference_needs_every_model_point() {
        let all: Vec<_> = (0..4).map(|i| feature(i, true)).collect();
        let reference = reference_features(&all).expect("complete");
        assert_eq!(reference.len(), 4);
        assert_eq!((reference[2].model_index, reference[2].u_px), (2, 102.0));
        let some: Vec<_> = (0..4).map(|i| feature(i, i % 2 == 0)).collect();
        let e = reference_features(&some).expect_err("partial");
        let line = e.to_string();
        assert!(
            line.contains("only 2 of the 4 model points")
                && line.contains("missing 1, 3")
                && line.contains("explicit_correspondence")
                && !line.contains('\n'),
            "{line}"
        );
    }
}

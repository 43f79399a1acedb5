//! The `{ns}/vision/features` payload of the tracked features.

use common::msg::{Feature, Features, MAX_FEATURES};

use crate::tracker::TrackedFeature;

/// Writes `features` (at most [`MAX_FEATURES`], the tracker never holds
/// more) into `out.items` and `out.count`. The header and `frame_seq` are
/// the caller's: they carry stamps this pure library does not know. An
/// invalid feature keeps its best-guess position (finite, so that a reader
/// that forgets the flag gets a large error rather than NaN in its state).
pub fn fill_features(features: &[TrackedFeature], out: &mut Features) {
    let n = features.len().min(MAX_FEATURES);
    for (item, f) in out.items.iter_mut().zip(&features[..n]) {
        let finite = f.uv_px[0].is_finite() && f.uv_px[1].is_finite();
        *item = Feature {
            model_index: u32::try_from(f.model_index).unwrap_or(u32::MAX),
            valid: u32::from(f.valid && finite),
            u_px: if finite { f.uv_px[0] } else { 0.0 },
            v_px: if finite { f.uv_px[1] } else { 0.0 },
        };
    }
    for item in out.items.iter_mut().skip(n) {
        *item = Feature::default();
    }
    out.count = n as u32;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_count_items_and_clears_the_rest() {
        let mut out = Features::default();
        out.items[5].valid = 1;
        let f = [
            TrackedFeature {
                model_index: 0,
                uv_px: [10.5, 20.25],
                valid: true,
                area_px: 300.0,
                frames_lost: 0,
            },
            TrackedFeature {
                model_index: 1,
                uv_px: [f64::NAN, 3.0],
                valid: true,
                area_px: 0.0,
                frames_lost: 4,
            },
        ];
        fill_features(&f, &mut out);
        assert_eq!(out.count, 2);
        assert_eq!(
            (out.items[0].u_px, out.items[0].v_px, out.items[0].valid),
            (10.5, 20.25, 1)
        );
        assert_eq!(
            (
                out.items[1].model_index,
                out.items[1].valid,
                out.items[1].u_px
            ),
            (1, 0, 0.0)
        );
        assert_eq!(out.items[5], Feature::default());
    }
}

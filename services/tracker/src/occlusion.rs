//! Partly hidden blobs: a feature whose disc is cut by something in front
//! of it (an obstacle's edge, the arm) still gives a blob, but its centroid
//! is pulled away from the hidden part (an 8 % cut moves it by about 0.07
//! radius). The cut shows as a loss of area that the other features do not
//! share: all discs of the object scale alike as the camera moves, so each
//! feature's area is compared with its own reference area carried by the
//! frame's common area scale (the median ratio over the features). A blob
//! short of that by more than `MAX_AREA_DEFICIT` is followed but reported
//! invalid. The reference follows the measured area slowly, absorbing the
//! perspective changes of one feature's area relative to the others, which
//! build up over seconds, while a cut passing over a disc takes a fraction
//! of a second.

use crate::search::Outcome;

/// Largest fraction of its expected area a whole measurement may lack.
pub(crate) const MAX_AREA_DEFICIT: f64 = 0.08;
/// Weight of the newest whole area in the reference, per frame.
const REFERENCE_GAIN: f64 = 0.05;
/// Fewest whole measurements for a common scale (else the last one holds).
const MIN_FOR_SCALE: usize = 3;

/// The frame's common area scale and a reusable buffer.
#[derive(Debug, Clone)]
pub(crate) struct AreaScreen {
    ratios: Vec<f64>,
    /// This frame's area over the references' (1 until measured).
    scale: f64,
}

impl Default for AreaScreen {
    fn default() -> Self {
        AreaScreen {
            ratios: Vec::new(),
            scale: 1.0,
        }
    }
}

impl AreaScreen {
    /// The common scale of this frame from the measured `outcomes` against
    /// `reference(feature)` (0 = none yet).
    pub fn begin_frame(&mut self, outcomes: &[(usize, Outcome)], reference: impl Fn(usize) -> f64) {
        self.ratios.clear();
        for (i, o) in outcomes {
            if let (Outcome::Measured(r), a) = (o, reference(*i))
                && a > 0.0
            {
                self.ratios.push(r.area_px / a);
            }
        }
        let n = self.ratios.len();
        self.scale = if n >= MIN_FOR_SCALE {
            self.ratios.sort_by(f64::total_cmp);
            if n % 2 == 1 {
                self.ratios[n / 2]
            } else {
                0.5 * (self.ratios[n / 2 - 1] + self.ratios[n / 2])
            }
        } else {
            1.0
        };
    }

    /// Turns the measurements that lack area into followed-but-invalid
    /// outcomes.
    pub fn screen(&self, outcomes: &mut [(usize, Outcome)], reference: impl Fn(usize) -> f64) {
        for (i, o) in outcomes.iter_mut() {
            if let Outcome::Measured(r) = *o {
                let expected = reference(*i) * self.scale;
                if expected > 0.0 && r.area_px < (1.0 - MAX_AREA_DEFICIT) * expected {
                    *o = Outcome::Clipped { uv_px: r.uv_px };
                }
            }
        }
    }

    /// The reference for the next frame: carried by the scale, blended
    /// toward `whole_area_px` when the feature was measured whole (a first
    /// measurement sets it).
    pub fn next_reference(&self, reference_px: f64, whole_area_px: Option<f64>) -> f64 {
        match whole_area_px {
            Some(a) if reference_px <= 0.0 => a,
            Some(a) => (1.0 - REFERENCE_GAIN) * reference_px * self.scale + REFERENCE_GAIN * a,
            None => reference_px * self.scale,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::centroid::Refined;

    fn measured(area_px: f64) -> Outcome {
        Outcome::Measured(Refined {
            uv_px: [1.0, 2.0],
            area_px,
            contrast_grey: 140.0,
            edge_width_px: 1.0,
        })
    }

    #[test]
    fn a_blob_short_of_the_common_scale_is_invalid_and_the_rest_pass() {
        let references = [300.0, 280.0, 320.0, 300.0];
        // The camera came closer: every area 10 % up, but feature 3 lost
        // 15 % of its disc to an edge.
        let mut outcomes: Vec<(usize, Outcome)> = vec![
            (0, measured(330.0)),
            (1, measured(308.0)),
            (2, measured(352.0)),
            (3, measured(0.85 * 330.0)),
        ];
        let mut screen = AreaScreen::default();
        screen.begin_frame(&outcomes, |i| references[i]);
        screen.screen(&mut outcomes, |i| references[i]);
        assert!(matches!(
            outcomes[3].1,
            Outcome::Clipped { uv_px: [1.0, 2.0] }
        ));
        assert!(
            outcomes[..3]
                .iter()
                .all(|(_, o)| matches!(o, Outcome::Measured(_)))
        );
        // The hidden feature's reference follows the scale only.
        assert!((screen.next_reference(300.0, None) - 330.0).abs() < 1e-9);
        let blended = screen.next_reference(300.0, Some(340.0));
        assert!((blended - (0.95 * 330.0 + 0.05 * 340.0)).abs() < 1e-9);
        assert_eq!(screen.next_reference(0.0, Some(123.0)), 123.0);
    }
}

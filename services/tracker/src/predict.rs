//! Where to look for a feature in the next frame, and how big a window.
//!
//! A followed feature is predicted from its own motion (or from the
//! caller's camera self-motion). A lost one is predicted from a reference
//! pattern (the caller's model prediction for this frame, or the
//! constellation of the features when it was last seen) carried onto the
//! image by the similarity that maps the same pattern's *tracked* features
//! onto where they are measured now: the rough model's centimetre errors
//! and the motion since the loss are both absorbed by the tracked features.

use common::config::TrackerConfig;

use crate::similarity::Similarity;

/// Fewest pairs for a full similarity; with fewer, only the mean offset is
/// trusted (two nearby points say little about rotation and scale).
const MIN_PAIRS_FOR_SIMILARITY: usize = 3;

/// `own` (a point of the reference pattern) carried onto the image by the
/// fit of `from` (the same pattern's tracked points) onto `to` (their
/// measured positions); `own` itself when there is nothing to fit.
pub(crate) fn carried(own: [f64; 2], from: &[[f64; 2]], to: &[[f64; 2]]) -> [f64; 2] {
    let fit = if from.len() >= MIN_PAIRS_FOR_SIMILARITY {
        Similarity::fit(from, to)
    } else {
        (!from.is_empty()).then(|| Similarity::aligning_means(1.0, 0.0, from, to))
    };
    fit.map_or(own, |t| t.apply(own))
}

/// Half-size of the window of a followed feature, px: the blob with a
/// margin, plus its speed (a constant-velocity prediction can be off by up
/// to the whole displacement when the motion changes).
pub(crate) fn follow_half_px(config: &TrackerConfig, radius_px: f64, velocity_px: [f64; 2]) -> f64 {
    let speed = velocity_px[0].hypot(velocity_px[1]);
    let half = config.window_margin * radius_px + speed;
    // max-then-min, not clamp: an unvalidated config must not panic.
    half.max(0.5 * config.min_window_px)
        .min(0.5 * config.max_window_px)
}

/// Half-size of the search window of a feature lost for `frames_lost`
/// frames: grows by `search_growth` per frame, then the largest
/// (re-acquisition mode, also for a feature never seen).
pub(crate) fn search_half_px(
    config: &TrackerConfig,
    follow_half_px: f64,
    frames_lost: u32,
    located: bool,
) -> f64 {
    let largest = 0.5 * config.max_window_px;
    if !located || frames_lost > config.max_frames_lost {
        return largest;
    }
    let exponent = i32::try_from(frames_lost).unwrap_or(i32::MAX);
    (follow_half_px * config.search_growth.powi(exponent)).min(largest)
}

/// Constant-velocity step of the image velocity: `gain` of the newest
/// displacement, the rest of the old velocity.
pub(crate) fn updated_velocity(old: [f64; 2], displacement: [f64; 2], gain: f64) -> [f64; 2] {
    [
        (1.0 - gain) * old[0] + gain * displacement[0],
        (1.0 - gain) * old[1] + gain * displacement[1],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lost_point_follows_the_rotated_and_shifted_pattern() {
        let truth = Similarity {
            scale: 1.1,
            rotation_rad: 0.5,
            translation_px: [30.0, -20.0],
        };
        let reference = [[0.0, 0.0], [50.0, 0.0], [0.0, 40.0], [60.0, 60.0]];
        let measured: Vec<_> = reference[1..].iter().map(|&p| truth.apply(p)).collect();
        let guess = carried(reference[0], &reference[1..], &measured);
        let want = truth.apply(reference[0]);
        assert!((guess[0] - want[0]).hypot(guess[1] - want[1]) < 1e-9);
        // One tracked neighbour: only its offset.
        let guess = carried([0.0, 0.0], &[[10.0, 0.0]], &[[15.0, 2.0]]);
        assert_eq!(guess, [5.0, 2.0]);
        assert_eq!(carried([1.0, 2.0], &[], &[]), [1.0, 2.0]);
    }

    #[test]
    fn windows_grow_while_lost_and_stay_bounded() {
        let c = TrackerConfig::default();
        let follow = follow_half_px(&c, 10.0, [3.0, 4.0]);
        assert_eq!(follow, 25.0);
        assert_eq!(follow_half_px(&c, 0.5, [0.0, 0.0]), 0.5 * c.min_window_px);
        assert_eq!(search_half_px(&c, follow, 1, true), 50.0);
        assert_eq!(search_half_px(&c, follow, 2, true), 100.0);
        assert_eq!(search_half_px(&c, follow, 9, true), 0.5 * c.max_window_px);
        assert_eq!(search_half_px(&c, follow, 1, false), 0.5 * c.max_window_px);
    }
}

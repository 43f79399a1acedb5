//! The camera fault schedule of `[truth.faults]`, as pure functions of time
//! and frame number.
//!
//! Windows cover `[start_s, start_s + duration_s)`: INCLUSIVE at the start,
//! EXCLUSIVE at the end, times in seconds since the run start (the exposure
//! time of a frame). Random drops are a fixed function of `(seed,
//! frame_index)` (a splitmix64 hash, no generator state), so a camera
//! restarted mid-run that numbers its frames from the run start makes the
//! same decisions, and a run is reproducible.

use common::config::FaultConfig;

/// One window, `[start_s, end_s)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Window {
    start_s: f64,
    end_s: f64,
}

impl Window {
    fn new(start_s: f64, duration_s: f64) -> Self {
        Window {
            start_s,
            end_s: start_s + duration_s,
        }
    }

    fn contains(&self, t_s: f64) -> bool {
        t_s >= self.start_s && t_s < self.end_s
    }
}

/// The evaluated `[truth.faults]` table for a camera with `feature_count`
/// features.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSchedule {
    drop_probability: f64,
    seed: u64,
    drop_windows: Vec<Window>,
    /// Each occlusion window with its hidden features (indices below
    /// `feature_count` only).
    occlusions: Vec<(Window, Vec<usize>)>,
    /// Each spike window with its delay, ns.
    delay_spikes: Vec<(Window, u64)>,
    feature_count: usize,
}

impl FaultSchedule {
    /// The schedule of a (validated) fault table. Occluded indices at or
    /// above `feature_count` name no feature and are ignored; validation
    /// rejects them in a scenario.
    pub fn new(config: &FaultConfig, feature_count: usize) -> Self {
        FaultSchedule {
            drop_probability: config.frame_drop_probability,
            seed: config.seed,
            drop_windows: config
                .frame_drop_windows
                .iter()
                .map(|w| Window::new(w.start_s, w.duration_s))
                .collect(),
            occlusions: config
                .occlusions
                .iter()
                .map(|o| {
                    let features = o
                        .features
                        .iter()
                        .copied()
                        .filter(|f| *f < feature_count)
                        .collect();
                    (Window::new(o.start_s, o.duration_s), features)
                })
                .collect(),
            delay_spikes: config
                .delay_spikes
                .iter()
                .map(|d| {
                    // ms -> ns; validation bounds delay_ms to (0, 1000).
                    let delay_ns = (d.delay_ms * 1e6).round().max(0.0) as u64;
                    (Window::new(d.start_s, d.duration_s), delay_ns)
                })
                .collect(),
            feature_count,
        }
    }

    /// True if frame `frame_index` (counted from the run start), exposed at
    /// `t_s`, is dropped: inside a drop window, or by the random draw for
    /// this frame.
    pub fn frame_dropped(&self, frame_index: u64, t_s: f64) -> bool {
        if self.drop_windows.iter().any(|w| w.contains(t_s)) {
            return true;
        }
        self.drop_probability > 0.0 && unit_draw(self.seed, frame_index) < self.drop_probability
    }

    /// Which features are hidden at `t_s`, one flag per feature (true =
    /// not drawn); overlapping occlusions hide the union.
    pub fn hidden_features(&self, t_s: f64) -> Vec<bool> {
        let mut hidden = vec![false; self.feature_count];
        self.fill_hidden_features(t_s, &mut hidden);
        hidden
    }

    /// [`Self::hidden_features`] into `hidden` without allocating: sets the
    /// flags of hidden features, clears the others; indices beyond
    /// `hidden.len()` are skipped.
    pub fn fill_hidden_features(&self, t_s: f64, hidden: &mut [bool]) {
        hidden.fill(false);
        for (window, features) in &self.occlusions {
            if window.contains(t_s) {
                for f in features {
                    if let Some(flag) = hidden.get_mut(*f) {
                        *flag = true;
                    }
                }
            }
        }
    }

    /// Extra exposure-to-publish delay of a frame exposed at `t_s`, ns: the
    /// largest spike containing `t_s`, 0 outside every spike.
    pub fn publish_delay_ns(&self, t_s: f64) -> u64 {
        self.delay_spikes
            .iter()
            .filter(|(w, _)| w.contains(t_s))
            .map(|(_, d)| *d)
            .max()
            .unwrap_or(0)
    }

    /// End of the latest window of any kind, s since the run start (0
    /// without windows), so a launcher can check the schedule fits in the
    /// run. Random drops have no end: they last the whole run.
    pub fn last_fault_end_s(&self) -> f64 {
        let drops = self.drop_windows.iter();
        let occlusions = self.occlusions.iter().map(|(w, _)| w);
        let spikes = self.delay_spikes.iter().map(|(w, _)| w);
        drops
            .chain(occlusions)
            .chain(spikes)
            .map(|w| w.end_s)
            .fold(0.0, f64::max)
    }
}

/// The splitmix64 output function (Steele, Lea and Flood 2014).
fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in [0, 1) that depends only on (seed, index): the
/// (index + 1)-th output of a splitmix64 stream seeded with `seed`.
fn unit_draw(seed: u64, index: u64) -> f64 {
    const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
    let state = seed.wrapping_add(GOLDEN_GAMMA.wrapping_mul(index.wrapping_add(1)));
    // The top 53 bits fill an f64 mantissa exactly.
    (splitmix64(state) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::config::{DelaySpike, FaultWindow, Occlusion};

    fn random_only(p: f64, seed: u64) -> FaultSchedule {
        let config = FaultConfig {
            frame_drop_probability: p,
            seed,
            ..FaultConfig::default()
        };
        FaultSchedule::new(&config, 10)
    }

    #[test]
    fn splitmix64_matches_the_reference_stream() {
        // First outputs of the reference splitmix64 seeded with 1234567
        // (the values published with the algorithm's C implementation).
        let mut state: u64 = 1_234_567;
        let mut next = || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            splitmix64(state)
        };
        assert_eq!(next(), 6_457_827_717_110_365_317);
        assert_eq!(next(), 3_203_168_211_198_807_973);
    }

    #[test]
    fn no_faults_touch_nothing() {
        let s = FaultSchedule::new(&FaultConfig::default(), 10);
        assert!((0..10_000).all(|k| !s.frame_dropped(k, k as f64 / 30.0)));
        assert_eq!(s.hidden_features(1.0), vec![false; 10]);
        assert_eq!(s.publish_delay_ns(1.0), 0);
        assert_eq!(s.last_fault_end_s(), 0.0);
    }

    #[test]
    fn random_drop_rate_is_within_binomial_tolerance() {
        let n = 100_000u64;
        for (p, seed) in [(0.05, 1), (0.3, 42), (0.9, 7)] {
            let s = random_only(p, seed);
            let dropped = (0..n).filter(|k| s.frame_dropped(*k, 0.0)).count() as f64;
            let sigma = (n as f64 * p * (1.0 - p)).sqrt();
            let off = (dropped - n as f64 * p).abs();
            assert!(off < 4.5 * sigma, "p = {p}: {dropped} of {n} dropped");
        }
    }

    #[test]
    fn random_drops_are_a_function_of_seed_and_frame_only() {
        let a = random_only(0.2, 99);
        let b = random_only(0.2, 99);
        let first: Vec<bool> = (0..5000).map(|k| a.frame_dropped(k, 0.0)).collect();
        let again: Vec<bool> = (0..5000).map(|k| b.frame_dropped(k, 123.0)).collect();
        assert_eq!(first, again, "same seed, same frames: same drops");
        // Asking out of order (a restarted camera) changes nothing.
        for k in (0..5000u64).rev().step_by(7) {
            assert_eq!(b.frame_dropped(k, 0.0), first[k as usize]);
        }
        let other = random_only(0.2, 100);
        let differs = (0..5000).filter(|k| other.frame_dropped(*k, 0.0) != first[*k as usize]);
        assert!(differs.count() > 500, "another seed, other drops");
    }

    #[test]
    fn drop_windows_drop_every_frame_from_start_to_before_end() {
        let config = FaultConfig {
            frame_drop_windows: vec![FaultWindow {
                start_s: 2.0,
                duration_s: 0.5,
            }],
            ..FaultConfig::default()
        };
        let s = FaultSchedule::new(&config, 4);
        assert!(!s.frame_dropped(0, 1.999_999));
        assert!(s.frame_dropped(1, 2.0), "start is inclusive");
        assert!(s.frame_dropped(2, 2.25));
        assert!(s.frame_dropped(3, 2.499_999));
        assert!(!s.frame_dropped(4, 2.5), "end is exclusive");
        assert_eq!(s.last_fault_end_s(), 2.5);
    }

    #[test]
    fn occlusions_hide_the_named_features_in_their_windows() {
        let config = FaultConfig {
            occlusions: vec![
                Occlusion {
                    start_s: 1.0,
                    duration_s: 2.0,
                    features: vec![0, 3],
                },
                Occlusion {
                    start_s: 2.0,
                    duration_s: 2.0,
                    features: vec![3, 5, 42],
                },
            ],
            ..FaultConfig::default()
        };
        let s = FaultSchedule::new(&config, 6);
        let mask = |t: f64| s.hidden_features(t);
        assert_eq!(mask(0.5), vec![false; 6]);
        assert_eq!(mask(1.0), vec![true, false, false, true, false, false]);
        // Overlap: the union; the out-of-range 42 is ignored.
        assert_eq!(mask(2.5), vec![true, false, false, true, false, true]);
        assert_eq!(mask(3.0), vec![false, false, false, true, false, true]);
        assert_eq!(mask(4.0), vec![false; 6]);
        let mut buffer = [true; 6];
        s.fill_hidden_features(3.5, &mut buffer);
        assert_eq!(buffer, [false, false, false, true, false, true]);
        assert_eq!(s.last_fault_end_s(), 4.0);
        assert!(!s.frame_dropped(0, 2.5), "occlusions do not drop frames");
    }

    #[test]
    fn delay_spikes_delay_only_frames_exposed_inside() {
        let config = FaultConfig {
            delay_spikes: vec![
                DelaySpike {
                    start_s: 1.0,
                    duration_s: 1.0,
                    delay_ms: 80.0,
                },
                DelaySpike {
                    start_s: 1.5,
                    duration_s: 1.0,
                    delay_ms: 250.5,
                },
            ],
            frame_drop_windows: vec![FaultWindow {
                start_s: 0.0,
                duration_s: 0.1,
            }],
            ..FaultConfig::default()
        };
        let s = FaultSchedule::new(&config, 10);
        assert_eq!(s.publish_delay_ns(0.999), 0);
        assert_eq!(s.publish_delay_ns(1.0), 80_000_000);
        assert_eq!(s.publish_delay_ns(1.7), 250_500_000, "overlap: the largest");
        assert_eq!(s.publish_delay_ns(2.0), 250_500_000);
        assert_eq!(s.publish_delay_ns(2.5), 0);
        assert_eq!(s.last_fault_end_s(), 2.5);
    }
}

//! Task completion: the RMS pixel error stays below a threshold for a hold time.

/// Task completion: RMS error at most `threshold_px` continuously for
/// `hold_s`, on the features' own time stamps (exposures).
#[derive(Debug, Clone, PartialEq)]
pub struct FinishDetector {
    threshold_px: f64,
    hold_s: f64,
    below_since_ns: Option<u64>,
}

impl FinishDetector {
    pub fn new(threshold_px: f64, hold_s: f64) -> Self {
        FinishDetector {
            threshold_px,
            hold_s,
            below_since_ns: None,
        }
    }

    /// Feeds the RMS error of features stamped `t_ns`; true once finished.
    pub fn update(&mut self, rms_px: f64, t_ns: u64) -> bool {
        if rms_px <= self.threshold_px {
            let since = *self.below_since_ns.get_or_insert(t_ns);
            t_ns.saturating_sub(since) as f64 * 1e-9 >= self.hold_s
        } else {
            self.below_since_ns = None;
            false
        }
    }
}

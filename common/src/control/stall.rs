//! Stall detection: the loop must not run forever when the constraints (a
//! blocked route, a joint limit) or a local minimum keep the feature error
//! from falling. The controller then stops the arm and says why.

/// Watches the RMS feature error for progress.
#[derive(Debug, Clone, PartialEq)]
pub struct StallDetector {
    window_s: f64,
    ignore_below_px: f64,
    best_px: f64,
    since_best_s: f64,
}

/// An improvement must beat the best so far by this share (or 0.05 px).
const MIN_RELATIVE_GAIN: f64 = 0.01;
const MIN_ABSOLUTE_GAIN_PX: f64 = 0.05;

impl StallDetector {
    /// Stalled when the error has not improved for `window_s`, unless it is
    /// already below `ignore_below_px` (the slow tail of a converging run).
    pub fn new(window_s: f64, ignore_below_px: f64) -> Self {
        StallDetector {
            window_s,
            ignore_below_px,
            best_px: f64::INFINITY,
            since_best_s: 0.0,
        }
    }

    /// Feed one step's RMS error and the time since the previous step, s;
    /// true once stalled.
    pub fn update(&mut self, rms_px: f64, elapsed_s: f64) -> bool {
        let gain = (MIN_RELATIVE_GAIN * self.best_px).max(MIN_ABSOLUTE_GAIN_PX);
        if rms_px < self.best_px - gain || !self.best_px.is_finite() {
            self.best_px = rms_px;
            self.since_best_s = 0.0;
        } else {
            self.since_best_s += elapsed_s.max(0.0);
        }
        rms_px > self.ignore_below_px && self.since_best_s >= self.window_s
    }

    /// Time without progress, s.
    pub fn since_progress_s(&self) -> f64 {
        self.since_best_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_error_stalls_after_the_window_a_falling_one_never() {
        let mut s = StallDetector::new(2.0, 2.0);
        let stalled = (0..30).any(|_| s.update(50.0, 0.1));
        assert!(stalled && s.since_progress_s() >= 2.0);
        let mut s = StallDetector::new(2.0, 2.0);
        assert!(!(0..300).any(|k| s.update(100.0 * 0.99_f64.powi(k), 0.1)));
    }

    #[test]
    fn the_slow_tail_below_the_floor_is_not_a_stall() {
        let mut s = StallDetector::new(1.0, 2.0);
        assert!(!(0..100).any(|_| s.update(1.5, 0.1)));
        // Noise around a plateau does not count as progress.
        let mut s = StallDetector::new(1.0, 2.0);
        assert!((0..100).any(|k| s.update(30.0 + 0.01 * f64::from(k % 3), 0.1)));
    }
}

//! Task completion: the RMS pixel error stays below a threshold for a hold time.

/// RMS over the measured features of |p_k - p_d|, px; `None` without any.
pub fn rms_px(measured_px: &[Option<[f64; 2]>], desired_px: &[[f64; 2]]) -> Option<f64> {
    let (sum, n) = measured_px
        .iter()
        .zip(desired_px)
        .filter_map(|(m, d)| m.map(|m| (m[0] - d[0]).powi(2) + (m[1] - d[1]).powi(2)))
        .fold((0.0, 0_usize), |(s, n), e| (s + e, n + 1));
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Finished once `rms <= threshold_px` held for `hold_s` of elapsed step time.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishDetector {
    threshold_px: f64,
    hold_s: f64,
    below_s: Option<f64>,
}

impl FinishDetector {
    pub fn new(threshold_px: f64, hold_s: f64) -> Self {
        FinishDetector {
            threshold_px,
            hold_s,
            below_s: None,
        }
    }

    /// Feed one step's RMS error and the time since the previous call, s;
    /// true while finished.
    pub fn update(&mut self, rms_px: f64, elapsed_s: f64) -> bool {
        self.below_s = if rms_px <= self.threshold_px {
            Some(self.below_s.map_or(0.0, |t| t + elapsed_s.max(0.0)))
        } else {
            None
        };
        self.below_s.is_some_and(|t| t >= self.hold_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn needs_the_hold_time() {
        let mut f = FinishDetector::new(0.5, 0.25);
        assert!(!f.update(0.4, 0.1));
        assert!(!f.update(0.4, 0.1));
        assert!(!f.update(0.6, 0.1));
        for _ in 0..2 {
            assert!(!f.update(0.4, 0.1));
        }
        assert!(!f.update(0.4, 0.1));
        assert!(f.update(0.4, 0.1));
        let rms = rms_px(&[Some([3.0, 4.0]), None], &[[0.0, 0.0], [9.0, 9.0]]);
        assert_eq!(rms, Some(5.0));
    }
}

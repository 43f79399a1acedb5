//! Instants on the CLOCK_MONOTONIC nanosecond axis with sub-nanosecond
//! precision, so that analytic transition times (segment ends, brake starts)
//! are kept exactly instead of being rounded to the loop's nanoseconds.

/// An instant with sub-nanosecond precision: `ns` plus `frac_s` (in
/// [0, 1e-9) up to rounding), so analytic transition times are not rounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TimePoint {
    ns: u64,
    frac_s: f64,
}

impl TimePoint {
    pub(crate) fn at(ns: u64) -> Self {
        Self { ns, frac_s: 0.0 }
    }

    /// This instant plus `dt_s >= 0` (a negative `dt_s` counts as 0).
    pub(crate) fn plus(self, dt_s: f64) -> Self {
        let total_s = self.frac_s + dt_s.max(0.0);
        // Float-to-int casts saturate, so an absurd delay saturates too.
        let whole_ns = (total_s * 1e9).floor();
        Self {
            ns: self.ns.saturating_add(whole_ns as u64),
            frac_s: total_s - whole_ns * 1e-9,
        }
    }

    /// Seconds from `self` to `later` (negative if `later` is earlier).
    pub(crate) fn until(self, later: Self) -> f64 {
        let dns = i128::from(later.ns) - i128::from(self.ns);
        dns as f64 * 1e-9 + (later.frac_s - self.frac_s)
    }

    /// Seconds from `self` to `now_ns`.
    pub(crate) fn until_ns(self, now_ns: u64) -> f64 {
        self.until(Self::at(now_ns))
    }
}

#[cfg(test)]
mod tests {
    use super::TimePoint;

    #[test]
    fn sums_keep_sub_nanosecond_parts() {
        let t = TimePoint::at(1_000).plus(0.25e-9).plus(1.0e-9 + 0.5e-9);
        assert_eq!(t.ns, 1_001);
        assert!((t.frac_s - 0.75e-9).abs() < 1e-18);
        assert!((TimePoint::at(1_000).until(t) - 1.75e-9).abs() < 1e-18);
        assert!((t.until_ns(1_000) + 1.75e-9).abs() < 1e-18);
        // Negative and absurd durations do not wrap.
        assert_eq!(TimePoint::at(5).plus(-1.0), TimePoint::at(5));
        assert_eq!(TimePoint::at(5).plus(1e30).ns, u64::MAX);
    }
}

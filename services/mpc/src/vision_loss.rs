//! What the controller does while the tracker reports too few features
//! (thesis 7.3.1), as a clock-free state machine: servo while enough are
//! seen; for a short loss coast on the model's prediction; then halt and
//! search back along the recent path; then give up. A tracker or camera
//! that sends nothing at all is another case (`hold.rs`: hold at rest for
//! the restart), which the caller keeps apart.

/// The phase of a loss.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VisionStep {
    /// Lost for `lost_s` <= the coast time: servo on the prediction.
    Coast { lost_s: f64 },
    /// The coast is over (or impossible): halt and plan the search now.
    StartSearch { lost_s: f64 },
    /// Searching for `searched_s` of the budget.
    Search { lost_s: f64, searched_s: f64 },
    /// The search budget is spent: stop.
    GiveUp { lost_s: f64, searched_s: f64 },
}

/// The loss timers.
#[derive(Debug, Clone, PartialEq)]
pub struct VisionLoss {
    coast_ns: u64,
    search_ns: u64,
    /// When enough features were last seen; `None` before the first time
    /// (the caller's start-up rules apply then).
    seen_ns: Option<u64>,
    /// Lost since (== `seen_ns` of the loss).
    lost_from_ns: Option<u64>,
    /// The search started at.
    search_from_ns: Option<u64>,
}

impl VisionLoss {
    pub fn new(coast_s: f64, search_s: f64) -> Self {
        let ns = |s: f64| (s.max(0.0) * 1e9) as u64;
        VisionLoss {
            coast_ns: ns(coast_s),
            search_ns: ns(search_s),
            seen_ns: None,
            lost_from_ns: None,
            search_from_ns: None,
        }
    }

    /// True once features were seen since the start or the last
    /// [`Self::reset`]: only then is a loss coasted and searched.
    pub fn armed(&self) -> bool {
        self.seen_ns.is_some()
    }

    /// Forget everything (after a followed path the tracker re-acquires
    /// under its own timeout).
    pub fn reset(&mut self) {
        self.seen_ns = None;
        self.lost_from_ns = None;
        self.search_from_ns = None;
    }

    /// Enough features at `now_ns`: servo on them. How long they had been
    /// lost, if they had.
    pub fn seen(&mut self, now_ns: u64) -> Option<f64> {
        let lost_s = self
            .lost_from_ns
            .take()
            .map(|t| now_ns.saturating_sub(t) as f64 / 1e9);
        self.search_from_ns = None;
        self.seen_ns = Some(now_ns);
        lost_s
    }

    /// Too few features at `now_ns` (messages still arriving). `can_coast`:
    /// a pose estimate to predict them from. Call only when [`Self::armed`].
    pub fn lost(&mut self, now_ns: u64, can_coast: bool) -> VisionStep {
        let from = *self
            .lost_from_ns
            .get_or_insert(self.seen_ns.unwrap_or(now_ns));
        let lost_ns = now_ns.saturating_sub(from);
        let lost_s = lost_ns as f64 / 1e9;
        match self.search_from_ns {
            None if can_coast && lost_ns <= self.coast_ns => VisionStep::Coast { lost_s },
            None => {
                self.search_from_ns = Some(now_ns);
                if self.search_ns == 0 {
                    VisionStep::GiveUp {
                        lost_s,
                        searched_s: 0.0,
                    }
                } else {
                    VisionStep::StartSearch { lost_s }
                }
            }
            Some(t) => {
                let searched_ns = now_ns.saturating_sub(t);
                let searched_s = searched_ns as f64 / 1e9;
                if searched_ns > self.search_ns {
                    VisionStep::GiveUp { lost_s, searched_s }
                } else {
                    VisionStep::Search { lost_s, searched_s }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn servo_coast_search_servo_then_give_up() {
        let mut v = VisionLoss::new(1.0, 5.0);
        assert!(!v.armed());
        assert_eq!(v.seen(1_000 * MS), None);
        assert!(v.armed());
        // Lost from the last sighting at 1.0 s: coasting up to 2.0 s.
        assert_eq!(v.lost(1_500 * MS, true), VisionStep::Coast { lost_s: 0.5 });
        assert_eq!(v.lost(2_000 * MS, true), VisionStep::Coast { lost_s: 1.0 });
        assert_eq!(
            v.lost(2_100 * MS, true),
            VisionStep::StartSearch { lost_s: 1.1 }
        );
        // Once searching, never back to coasting.
        assert_eq!(
            v.lost(3_100 * MS, true),
            VisionStep::Search {
                lost_s: 2.1,
                searched_s: 1.0
            }
        );
        // Found again: servo, and the loss time is reported.
        assert_eq!(v.seen(4_100 * MS), Some(3.1));
        // A new loss starts its own coast.
        assert_eq!(v.lost(4_200 * MS, true), VisionStep::Coast { lost_s: 0.1 });
        assert_eq!(
            v.lost(5_200 * MS, true),
            VisionStep::StartSearch { lost_s: 1.1 }
        );
        assert_eq!(
            v.lost(10_200 * MS, true),
            VisionStep::Search {
                lost_s: 6.1,
                searched_s: 5.0
            }
        );
        assert_eq!(
            v.lost(10_300 * MS, true),
            VisionStep::GiveUp {
                lost_s: 6.2,
                searched_s: 5.1
            }
        );
    }

    #[test]
    fn without_an_estimate_or_a_coast_the_search_starts_at_once() {
        let mut v = VisionLoss::new(1.0, 5.0);
        v.seen(0);
        assert_eq!(
            v.lost(100 * MS, false),
            VisionStep::StartSearch { lost_s: 0.1 }
        );
        let mut v = VisionLoss::new(0.0, 5.0);
        v.seen(0);
        assert_eq!(
            v.lost(100 * MS, true),
            VisionStep::StartSearch { lost_s: 0.1 }
        );
        // No search budget: give up when the coast ends.
        let mut v = VisionLoss::new(1.0, 0.0);
        v.seen(0);
        assert_eq!(v.lost(900 * MS, true), VisionStep::Coast { lost_s: 0.9 });
        assert_eq!(
            v.lost(1_100 * MS, true),
            VisionStep::GiveUp {
                lost_s: 1.1,
                searched_s: 0.0
            }
        );
        // A reset disarms but keeps the times.
        v.reset();
        assert!(!v.armed());
        v.seen(5_000 * MS);
        assert_eq!(v.lost(5_500 * MS, true), VisionStep::Coast { lost_s: 0.5 });
    }
}

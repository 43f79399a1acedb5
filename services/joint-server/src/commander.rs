//! One commander at a time (docs/DESIGN.md §7 (joint server)): two
//! controllers publishing on `robot/joint_command` (a wrong `--replace`, a
//! test script beside the MPC) must not fight over the arm. The first
//! publisher heard owns the arm; commands of any other are refused with
//! `FOREIGN_SOURCE` until the owner has been silent for as long as the
//! watchdog would wait on its last accepted segment (`watchdog_segments`
//! segment durations, and never less than the command age limit), after
//! which the next publisher heard takes over. A publisher that disconnects
//! stops publishing, so it is released the same way: the arm is already
//! braking under the watchdog by then.

use crate::Rejection;

/// Publishers are told apart by their iceoryx2 publisher id.
pub type SourceId = u128;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Owner {
    source: SourceId,
    /// After this instant (ns) the owner no longer holds the arm.
    released_at_ns: u64,
}

/// Who may command the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Commander {
    owner: Option<Owner>,
    /// Least hold after any command of the owner, ns.
    min_hold_ns: u64,
    /// Watchdog segments per accepted segment duration.
    watchdog_segments: f64,
}

impl Commander {
    /// `min_hold_s`: the owner holds the arm at least this long after each
    /// of its commands (the command age limit); `watchdog_segments`: and
    /// this many durations of its last accepted segment.
    pub fn new(min_hold_s: f64, watchdog_segments: f64) -> Self {
        Commander {
            owner: None,
            min_hold_ns: seconds_to_ns(min_hold_s),
            watchdog_segments,
        }
    }

    /// The owner at `now_ns`, if one holds the arm.
    pub fn owner(&self, now_ns: u64) -> Option<SourceId> {
        self.owner
            .filter(|o| now_ns <= o.released_at_ns)
            .map(|o| o.source)
    }

    /// Whether a command of `source` heard at `now_ns` may reach the
    /// interpolator. A free arm is taken by `source`.
    pub fn admit(&mut self, source: SourceId, now_ns: u64) -> Result<(), Rejection> {
        match self.owner {
            Some(o) if o.source != source && now_ns <= o.released_at_ns => {
                Err(Rejection::ForeignSource {
                    released_in_s: (o.released_at_ns - now_ns) as f64 * 1e-9,
                })
            }
            Some(o) if o.source == source => {
                self.hold(source, now_ns, 0.0);
                Ok(())
            }
            _ => {
                if self.owner.is_some() {
                    tracing::info!("a new commander takes the arm (the previous one fell silent)");
                }
                self.owner = None;
                self.hold(source, now_ns, 0.0);
                Ok(())
            }
        }
    }

    /// After the interpolator accepted a segment of `duration_s` from the
    /// owner: it holds the arm for the watchdog time of that segment.
    pub fn accepted(&mut self, source: SourceId, now_ns: u64, duration_s: f64) {
        self.hold(source, now_ns, duration_s);
    }

    fn hold(&mut self, source: SourceId, now_ns: u64, duration_s: f64) {
        let watchdog_ns = seconds_to_ns(self.watchdog_segments * duration_s);
        let until = now_ns.saturating_add(self.min_hold_ns.max(watchdog_ns));
        let kept = self
            .owner
            .filter(|o| o.source == source)
            .map_or(0, |o| o.released_at_ns);
        self.owner = Some(Owner {
            source,
            released_at_ns: until.max(kept),
        });
    }
}

fn seconds_to_ns(s: f64) -> u64 {
    if s.is_finite() && s > 0.0 {
        (s * 1e9).min(u64::MAX as f64) as u64
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn the_first_publisher_owns_the_arm_and_others_are_refused() {
        let mut c = Commander::new(0.25, 3.0);
        assert_eq!(c.owner(0), None);
        assert!(c.admit(7, 1000 * MS).is_ok());
        c.accepted(7, 1000 * MS, 0.1);
        assert_eq!(c.owner(1000 * MS), Some(7));
        match c.admit(9, 1100 * MS) {
            Err(Rejection::ForeignSource { released_in_s }) => {
                // Held 0.3 s (3 x 0.1 s) after the accepted command.
                assert!((released_in_s - 0.2).abs() < 1e-9, "{released_in_s}");
            }
            other => panic!("expected FOREIGN_SOURCE, got {other:?}"),
        }
        // The owner keeps commanding: it keeps the arm.
        assert!(c.admit(7, 1200 * MS).is_ok());
        c.accepted(7, 1200 * MS, 0.1);
        assert!(c.admit(9, 1450 * MS).is_err());
    }

    #[test]
    fn a_silent_owner_is_released_after_its_watchdog_time() {
        let mut c = Commander::new(0.25, 3.0);
        assert!(c.admit(7, 0).is_ok());
        c.accepted(7, 0, 2.0);
        // A long rest-to-rest segment: held for 3 x 2 s.
        assert!(c.admit(9, 5_900 * MS).is_err());
        assert!(c.admit(9, 6_001 * MS).is_ok(), "released after 6 s");
        assert_eq!(c.owner(6_001 * MS), Some(9));
        assert!(
            c.admit(7, 6_002 * MS).is_err(),
            "the old owner is now foreign"
        );
    }

    #[test]
    fn a_rejected_command_still_holds_for_the_age_limit() {
        let mut c = Commander::new(0.25, 3.0);
        // Admitted but then refused by the interpolator: no `accepted`.
        assert!(c.admit(7, 0).is_ok());
        assert!(c.admit(9, 200 * MS).is_err());
        assert!(c.admit(9, 251 * MS).is_ok());
    }
}

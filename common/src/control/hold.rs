//! Holding the arm at rest while an input is missing, and resuming when it
//! returns: a tracker, camera, observer or collision service restarted by
//! the launcher's restart policy comes back within a second or two, and a
//! controller that quit at the first gap would end a run the restart was
//! meant to save. The arm is stopped when the input goes missing; the
//! controller gives up only after the wait (docs/DESIGN.md §9).

/// One input's absence.
#[derive(Debug, Clone, PartialEq)]
pub struct InputHold {
    wait_ns: u64,
    since_ns: Option<u64>,
}

/// What a missing input means now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HoldStep {
    /// Just went missing: stop the arm and say so.
    Started,
    /// Still missing, within the wait.
    Holding,
    /// Missing for longer than the wait: stop for good.
    Expired { waited_s: f64 },
}

impl InputHold {
    pub fn new(wait_s: f64) -> Self {
        InputHold {
            wait_ns: (wait_s.max(0.0) * 1e9) as u64,
            since_ns: None,
        }
    }

    /// The input is missing at `now_ns`.
    pub fn missing(&mut self, now_ns: u64) -> HoldStep {
        match self.since_ns {
            None => {
                self.since_ns = Some(now_ns);
                HoldStep::Started
            }
            Some(t) if now_ns.saturating_sub(t) > self.wait_ns => HoldStep::Expired {
                waited_s: (now_ns - t) as f64 * 1e-9,
            },
            Some(_) => HoldStep::Holding,
        }
    }

    /// The input is back: how long the arm was held for it, if it was.
    pub fn resumed(&mut self, now_ns: u64) -> Option<f64> {
        self.since_ns
            .take()
            .map(|t| now_ns.saturating_sub(t) as f64 * 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn a_gap_is_held_then_resumed_and_a_long_one_expires() {
        let mut h = InputHold::new(2.0);
        assert_eq!(h.resumed(0), None, "nothing was missing");
        assert_eq!(h.missing(10 * S), HoldStep::Started);
        assert_eq!(h.missing(11 * S), HoldStep::Holding);
        assert_eq!(h.resumed(11 * S + S / 2), Some(1.5));
        // A new gap starts its own wait.
        assert_eq!(h.missing(20 * S), HoldStep::Started);
        assert_eq!(h.missing(22 * S), HoldStep::Holding);
        assert_eq!(
            h.missing(22 * S + 1),
            HoldStep::Expired {
                waited_s: 2.000000001
            }
        );
    }
}

//! When frames are due: absolute deadlines on a fixed grid (docs/DESIGN.md §3 (topics): never
//! sleep(period), which accumulates the render time as drift).
//!
//! Deadline k is start + k period. The deadline is the frame's exposure
//! instant, so exposure stamps lie exactly on the 30 Hz grid whatever the
//! wake-up jitter. When a frame overruns past later deadlines, those frames
//! are skipped (counted), never rendered late in a burst: a late frame is a
//! stale frame for the tracker and the observer.

/// A frame-rate clock; times are CLOCK_MONOTONIC ns passed in by the caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameClock {
    start_ns: u64,
    period_ns: u64,
    /// Index of the next deadline.
    next_index: u64,
    skipped_total: u64,
}

impl FrameClock {
    /// The first deadline is `start_ns`. `frame_rate_hz` comes validated from
    /// `[truth.render]` (0-1000 Hz); the period is rounded to whole ns. Out of
    /// that range the clock stays defined: a rate of 0 never ticks again, a
    /// negative, NaN or huge rate gets a 1 ns period.
    pub fn new(frame_rate_hz: f64, start_ns: u64) -> FrameClock {
        let period = (1e9 / frame_rate_hz).round();
        let period_ns = if period.is_nan() {
            1
        } else {
            (period as u64).max(1)
        };
        FrameClock {
            start_ns,
            period_ns,
            next_index: 0,
            skipped_total: 0,
        }
    }

    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The next frame's exposure instant (sleep until then).
    pub fn next_deadline_ns(&self) -> u64 {
        self.deadline_ns(self.next_index)
    }

    fn deadline_ns(&self, index: u64) -> u64 {
        self.start_ns
            .saturating_add(index.saturating_mul(self.period_ns))
    }

    /// Consumes the next deadline at wake-up time `now_ns` and arms the first
    /// deadline after `now_ns`; returns how many deadlines in between had
    /// already passed (frames skipped, 0 on time).
    pub fn advance(&mut self, now_ns: u64) -> u64 {
        let consumed = self.next_index;
        let due = if now_ns < self.start_ns {
            0
        } else {
            // Deadlines at or before now: indices 0..=(now - start) / period.
            (now_ns - self.start_ns) / self.period_ns
        };
        self.next_index = consumed.saturating_add(1).max(due.saturating_add(1));
        let skipped = self.next_index - consumed - 1;
        self.skipped_total += skipped;
        skipped
    }

    /// Frames skipped since the start.
    pub fn skipped_total(&self) -> u64 {
        self.skipped_total
    }
}

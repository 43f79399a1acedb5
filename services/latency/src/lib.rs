//! Pure bookkeeping of the latency tool: per-sample latencies, sequence gaps.

use common::timing::Summary;

/// Samples of one measured quantity, ns.
#[derive(Debug, Default)]
pub struct Series {
    samples_ns: Vec<u64>,
}

impl Series {
    pub fn push(&mut self, value_ns: u64) {
        self.samples_ns.push(value_ns);
    }

    pub fn summary(&mut self) -> Summary {
        Summary::of(&mut self.samples_ns)
    }
}

/// Counts messages lost between publisher and subscriber from their
/// sequence numbers (consecutive from 1 per publisher).
#[derive(Debug, Default)]
pub struct GapCounter {
    last_seq: Option<u64>,
    pub received: u64,
    pub missing: u64,
    /// Sequence numbers that went backwards (a restarted publisher).
    pub restarts: u64,
}

impl GapCounter {
    pub fn observe(&mut self, seq: u64) {
        self.received += 1;
        match self.last_seq {
            Some(last) if seq > last => self.missing += seq - last - 1,
            Some(_) => self.restarts += 1,
            None => {}
        }
        self.last_seq = Some(seq);
    }
}

/// One table row: `name  count  p50  p99  p99.9  max` in microseconds.
pub fn row(name: &str, s: &Summary) -> String {
    let us = |ns: u64| ns as f64 / 1000.0;
    format!(
        "{name:<28} {:>8} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
        s.count,
        us(s.p50),
        us(s.p99),
        us(s.p999),
        us(s.max)
    )
}

pub fn header() -> String {
    format!(
        "{:<28} {:>8} {:>9} {:>9} {:>9} {:>9}",
        "quantity [us]", "count", "p50", "p99", "p99.9", "max"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_and_restarts_are_counted() {
        let mut g = GapCounter::default();
        for seq in [1, 2, 3, 6, 7, 9, 1, 2] {
            g.observe(seq);
        }
        assert_eq!((g.received, g.missing, g.restarts), (8, 3, 1));
    }

    #[test]
    fn rows_are_in_microseconds() {
        let mut s = Series::default();
        for v in [1000, 2000, 3000] {
            s.push(v);
        }
        let line = row("x", &s.summary());
        assert!(line.contains("2.0") && line.contains("3.0"), "{line}");
    }
}

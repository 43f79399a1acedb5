//! The per-process heartbeat and loop statistics on `{ns}/status/<process>`.

use super::{Bus, BusError, Publisher};
use crate::msg::{Status, TEXT_BYTES, process_state, write_text};
use crate::timing::{Summary, now_ns};

/// Heartbeats are published at most this often (docs/DESIGN.md §3 (topics): 1-10 Hz).
pub const STATUS_INTERVAL_NS: u64 = 200_000_000;

/// Collects loop statistics and publishes them every [`STATUS_INTERVAL_NS`].
pub struct StatusReporter {
    publisher: Publisher<Status>,
    process: String,
    period_ns: u64,
    state: u32,
    cycles: u64,
    overruns: u64,
    errors: u64,
    last_error: String,
    lateness_ns: Vec<u64>,
    work_ns: Vec<u64>,
    last_publish_ns: u64,
}

impl StatusReporter {
    pub(crate) fn new(bus: &Bus, period_ns: u64) -> Result<Self, BusError> {
        Ok(StatusReporter {
            publisher: bus.publisher_instance::<Status>(bus.process())?,
            process: bus.process().to_string(),
            period_ns,
            state: process_state::STARTING,
            cycles: 0,
            overruns: 0,
            errors: 0,
            last_error: String::new(),
            lateness_ns: Vec::with_capacity(4096),
            work_ns: Vec::with_capacity(4096),
            last_publish_ns: 0,
        })
    }

    /// Records one loop iteration: how late it woke (or how old its input
    /// was) and how long it worked.
    pub fn record_cycle(&mut self, lateness_ns: u64, work_ns: u64) {
        self.cycles += 1;
        // Bounded: a stalled publisher must not grow memory in a 1 kHz loop.
        if self.lateness_ns.len() < 1 << 16 {
            self.lateness_ns.push(lateness_ns);
            self.work_ns.push(work_ns);
        }
    }

    pub fn record_overrun(&mut self) {
        self.overruns += 1;
    }

    pub fn record_error(&mut self, line: &str) {
        self.errors += 1;
        self.last_error = line.chars().take(TEXT_BYTES - 1).collect();
    }

    pub fn set_state(&mut self, state: u32) {
        self.state = state;
    }

    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Publishes if the interval has passed since the last heartbeat.
    pub fn tick(&mut self) -> Result<(), BusError> {
        if now_ns().saturating_sub(self.last_publish_ns) >= STATUS_INTERVAL_NS {
            self.publish_now()?;
        }
        Ok(())
    }

    /// Publishes the window's statistics now and starts a new window.
    pub fn publish_now(&mut self) -> Result<(), BusError> {
        let late = Summary::of(&mut self.lateness_ns);
        let work = Summary::of(&mut self.work_ns);
        self.lateness_ns.clear();
        self.work_ns.clear();
        self.last_publish_ns = now_ns();
        self.publisher.publish_with(0, |s| {
            write_text(&mut s.process, &self.process);
            s.state = self.state;
            s.cycles = self.cycles;
            s.period_ns = self.period_ns;
            s.overruns = self.overruns;
            s.lateness_p50_ns = late.p50;
            s.lateness_p99_ns = late.p99;
            s.lateness_max_ns = late.max;
            s.work_p50_ns = work.p50;
            s.work_p99_ns = work.p99;
            s.errors = self.errors;
            write_text(&mut s.last_error, &self.last_error);
        })?;
        Ok(())
    }
}

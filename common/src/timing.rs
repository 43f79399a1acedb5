//! Clocks, absolute-deadline sleeping and latency statistics.

/// CLOCK_MONOTONIC now, ns: the time base of every message stamp (docs/DESIGN.md §4 (messages)).
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid pointer to a timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Environment variable the launcher sets for every process it starts: the
/// CLOCK_MONOTONIC time the run's processes started, ns (docs/DESIGN.md §6).
pub const RUN_START_ENV: &str = "CAVS_RUN_START_NS";

/// The run's time origin for the scenario's timed events (object motion,
/// faults): `CAVS_RUN_START_NS` when the launcher set it, otherwise
/// `fallback_ns` (a process started by hand counts from its own start).
/// A value that does not parse is an error naming the variable.
pub fn run_start_ns(fallback_ns: u64) -> Result<u64, String> {
    match std::env::var(RUN_START_ENV) {
        Err(_) => Ok(fallback_ns),
        Ok(v) => v
            .trim()
            .parse()
            .map_err(|_| format!("{RUN_START_ENV} = {v:?}: expected CLOCK_MONOTONIC nanoseconds")),
    }
}

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns`. Absolute
/// deadlines do not accumulate the drift of `sleep(period)` (docs/DESIGN.md §3 (topics)).
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Percentiles of a sample set, by nearest rank.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Summary {
    pub count: usize,
    pub p50: u64,
    pub p99: u64,
    pub p999: u64,
    pub max: u64,
}

impl Summary {
    /// Sorts `samples` in place and reads the percentiles off it.
    pub fn of(samples: &mut [u64]) -> Summary {
        if samples.is_empty() {
            return Summary::default();
        }
        samples.sort_unstable();
        let rank = |p: f64| {
            let i = ((p * samples.len() as f64).ceil() as usize).clamp(1, samples.len());
            samples[i - 1]
        };
        Summary {
            count: samples.len(),
            p50: rank(0.50),
            p99: rank(0.99),
            p999: rank(0.999),
            max: samples[samples.len() - 1],
        }
    }

    /// The benchmarks' one-line report, e.g. `d(q): 5000 runs, median 19.9
    /// us, p99 31.1 us, max 53.5 us`; `ns_per_unit` 1e3 for us, 1e6 for ms.
    pub fn bench_line(&self, name: &str, ns_per_unit: f64, unit: &str, decimals: usize) -> String {
        let v = |ns: u64| ns as f64 / ns_per_unit;
        format!(
            "{name}: {} runs, median {:.d$} {unit}, p99 {:.d$} {unit}, max {:.d$} {unit}",
            self.count,
            v(self.p50),
            v(self.p99),
            v(self.max),
            d = decimals
        )
    }
}

/// CPUs online on this machine (not only those this process may use: a
/// process started off the joint server's core still validates its
/// scenario against the machine).
pub fn online_cpus() -> usize {
    // SAFETY: sysconf has no preconditions.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    usize::try_from(n).ok().filter(|&n| n > 0).unwrap_or(1)
}

/// The CPU set holding `cpus` (indices past `CPU_SETSIZE` are left out).
pub fn cpu_set(cpus: impl IntoIterator<Item = usize>) -> libc::cpu_set_t {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET gets in-range
    // indices only.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for c in cpus.into_iter().filter(|&c| c < libc::CPU_SETSIZE as usize) {
            libc::CPU_SET(c, &mut set);
        }
        set
    }
}

/// Restricts the calling thread (and the threads and children it creates
/// afterwards) to the CPUs in `cpus`. Errors name the CPUs and why.
pub fn set_cpu_affinity(cpus: &[usize]) -> Result<(), String> {
    let online = crate::timing::online_cpus();
    if cpus.is_empty() {
        return Err("no CPU to run on".into());
    }
    if let Some(bad) = cpus.iter().find(|&&c| c >= libc::CPU_SETSIZE as usize) {
        return Err(format!(
            "CPU {bad} does not exist (this machine has CPUs 0..{online})"
        ));
    }
    let set = cpu_set(cpus.iter().copied());
    // SAFETY: sched_setaffinity on this thread with a valid set.
    let rc = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!(
            "cannot run on CPUs {cpus:?}: {} (this machine has CPUs 0..{online})",
            std::io::Error::last_os_error()
        ))
    }
}

/// What [`try_enable_realtime`] achieved; never required to run.
#[derive(Debug, Clone, Default)]
pub struct RealtimeReport {
    pub memory_locked: bool,
    pub fifo_priority: Option<i32>,
    pub notes: Vec<String>,
}

impl core::fmt::Display for RealtimeReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "mlockall: {}, SCHED_FIFO: {}",
            if self.memory_locked { "yes" } else { "no" },
            match self.fifo_priority {
                Some(p) => format!("priority {p}"),
                None => "no".to_string(),
            }
        )?;
        for n in &self.notes {
            write!(f, "; {n}")?;
        }
        Ok(())
    }
}

/// Locks memory (no page faults in the loop) and asks for SCHED_FIFO at
/// `priority` for the calling thread, when the process is permitted to.
pub fn try_enable_realtime(priority: i32) -> RealtimeReport {
    let mut report = RealtimeReport::default();
    // SAFETY: plain syscalls with valid arguments.
    unsafe {
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 {
            report.memory_locked = true;
        } else {
            report.notes.push(format!(
                "mlockall failed: {}",
                std::io::Error::last_os_error()
            ));
        }
        let param = libc::sched_param {
            sched_priority: priority,
        };
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 {
            report.fifo_priority = Some(priority);
        } else {
            report.notes.push(format!(
                "SCHED_FIFO {priority} refused: {}",
                std::io::Error::last_os_error()
            ));
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_uses_nearest_rank() {
        let mut v: Vec<u64> = (1..=1000).rev().collect();
        let s = Summary::of(&mut v);
        assert_eq!(
            (s.count, s.p50, s.p99, s.p999, s.max),
            (1000, 500, 990, 999, 1000)
        );
        assert_eq!(Summary::of(&mut []), Summary::default());
        assert_eq!(
            s.bench_line("x", 1e3, "us", 2),
            "x: 1000 runs, median 0.50 us, p99 0.99 us, max 1.00 us"
        );
    }

    #[test]
    fn sleep_until_reaches_the_deadline() {
        let deadline = now_ns() + 2_000_000;
        sleep_until_ns(deadline);
        assert!(now_ns() >= deadline);
    }
}

//! `--kill NAME@SECONDS`: SIGKILL a process of the run once, at a set time
//! after the processes started. Fault campaigns and restart tests use it to
//! try the restart policies on a real run the way a crash would.

use std::time::{Duration, Instant};

/// One scheduled SIGKILL.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledKill {
    /// The pipeline's process name.
    pub process: String,
    /// Time after the processes started, s.
    pub after_s: f64,
}

/// Parses `NAME@SECONDS` (clap value parser).
pub fn parse_kill(text: &str) -> Result<ScheduledKill, String> {
    let (name, seconds) = text
        .rsplit_once('@')
        .ok_or_else(|| format!("`{text}`: expected NAME@SECONDS, e.g. tracker@4.5"))?;
    let after_s: f64 = seconds
        .trim()
        .parse()
        .map_err(|_| format!("`{text}`: `{seconds}` is not a number of seconds"))?;
    if name.trim().is_empty() {
        return Err(format!("`{text}`: no process name before @"));
    }
    if !(after_s.is_finite() && after_s >= 0.0) {
        return Err(format!("`{text}`: expected seconds >= 0, got {after_s}"));
    }
    Ok(ScheduledKill {
        process: name.trim().to_string(),
        after_s,
    })
}

/// The kills still to do, in time order.
pub struct KillSchedule {
    pending: Vec<(Instant, String)>,
}

impl KillSchedule {
    /// Times count from `started` (the processes' start).
    pub fn new(kills: &[ScheduledKill], started: Instant) -> Self {
        let mut pending: Vec<(Instant, String)> = kills
            .iter()
            .map(|k| {
                (
                    started + Duration::from_secs_f64(k.after_s),
                    k.process.clone(),
                )
            })
            .collect();
        pending.sort_by_key(|(at, _)| *at);
        KillSchedule { pending }
    }

    /// The processes whose kill is due at `now`, each returned once.
    pub fn due(&mut self, now: Instant) -> Vec<String> {
        let split = self.pending.partition_point(|(at, _)| *at <= now);
        self.pending.drain(..split).map(|(_, name)| name).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kills_parse_and_bad_ones_say_why() {
        assert_eq!(
            parse_kill("tracker@4.5"),
            Ok(ScheduledKill {
                process: "tracker".into(),
                after_s: 4.5
            })
        );
        for bad in ["tracker", "@3", "tracker@soon", "tracker@-1", "tracker@inf"] {
            let e = parse_kill(bad).expect_err(bad);
            assert!(e.contains(bad), "{e}");
        }
    }

    #[test]
    fn each_kill_falls_due_once_in_time_order() {
        let t0 = Instant::now();
        let kills = [
            parse_kill("mpc@2").expect("kill"),
            parse_kill("camera@1").expect("kill"),
        ];
        let mut s = KillSchedule::new(&kills, t0);
        assert!(s.due(t0 + Duration::from_millis(500)).is_empty());
        assert_eq!(s.due(t0 + Duration::from_millis(1500)), vec!["camera"]);
        assert_eq!(s.due(t0 + Duration::from_secs(3)), vec!["mpc"]);
        assert!(s.due(t0 + Duration::from_secs(9)).is_empty());
    }
}

//! `./run.sh campaign --faults random`: the faults one run of a reliability
//! campaign gets (issue 12 point 8): random frame drops, an occlusion of
//! part of the features, a publish-delay spike (all `[truth.faults]` of the
//! run's scenario copy), and one SIGKILL of a random process of the
//! pipeline at a random time mid-approach (`--kill` of the run).

use std::fmt::Write as _;

use rand::rngs::StdRng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::config::{DelaySpike, FaultConfig, Occlusion};

/// The fault sets `--faults` accepts.
pub const FAULT_PRESETS: &[&str] = &["none", "random"];

/// Largest random frame-drop probability of `random`.
const MAX_DROP_PROBABILITY: f64 = 0.2;
/// Fraction of the features one occlusion hides (rounded up).
const OCCLUDED_FRACTION: f64 = 0.3;
/// Occlusion length range, s.
const OCCLUSION_S: (f64, f64) = (0.3, 1.0);
/// Delay spike length, s, and its delay range, ms.
const SPIKE_S: f64 = 0.3;
const SPIKE_DELAY_MS: (f64, f64) = (30.0, 150.0);
/// When the timed faults and the kill fall, s after the processes start:
/// the servoing starts about 1-2 s in and takes 5-10 s on conrod.
const FAULT_START_S: (f64, f64) = (2.0, 7.0);

/// One run's faults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultSample {
    /// Written as the run's `[truth.faults]`.
    pub faults: FaultConfig,
    /// The process SIGKILLed once, and when (s after the processes start).
    pub kill_process: Option<String>,
    pub kill_after_s: Option<f64>,
}

/// The faults `preset` gives the run with `seed` on a scenario with
/// `feature_count` features; `processes` are the pipeline's process names
/// (one is killed). `none` gives `None`; an unknown name is an error naming
/// the choices.
pub fn sample_faults(
    preset: &str,
    seed: u64,
    feature_count: usize,
    processes: &[String],
) -> Result<Option<FaultSample>, String> {
    match preset {
        "none" => return Ok(None),
        "random" => {}
        other => {
            return Err(format!(
                "--faults {other}: unknown fault set, expected one of {}",
                FAULT_PRESETS.join(", ")
            ));
        }
    }
    if feature_count == 0 {
        return Err("--faults random: the scenario has no features to occlude".into());
    }
    // Apart from the perturbation's stream, so adding faults leaves the
    // campaign's perturbed poses as they were.
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed_fa17_0000_0000);
    let mut features: Vec<usize> = (0..feature_count).collect();
    features.shuffle(&mut rng);
    let hidden = ((OCCLUDED_FRACTION * feature_count as f64).ceil() as usize).max(1);
    features.truncate(hidden);
    features.sort_unstable();
    let mut start = || rng.random_range(FAULT_START_S.0..FAULT_START_S.1);
    let (occlusion_start_s, spike_start_s, kill_after_s) = (start(), start(), start());
    let faults = FaultConfig {
        frame_drop_probability: rng.random_range(0.0..MAX_DROP_PROBABILITY),
        frame_drop_windows: Vec::new(),
        occlusions: vec![Occlusion {
            start_s: occlusion_start_s,
            duration_s: rng.random_range(OCCLUSION_S.0..OCCLUSION_S.1),
            features,
        }],
        delay_spikes: vec![DelaySpike {
            start_s: spike_start_s,
            duration_s: SPIKE_S,
            delay_ms: rng.random_range(SPIKE_DELAY_MS.0..SPIKE_DELAY_MS.1),
        }],
        seed,
    };
    let kill_process = processes.choose(&mut rng).cloned();
    Ok(Some(FaultSample {
        faults,
        kill_after_s: kill_process.as_ref().map(|_| kill_after_s),
        kill_process,
    }))
}

impl FaultSample {
    /// One line for the campaign's progress and table.
    pub fn describe(&self) -> String {
        let f = &self.faults;
        let mut out = format!("drops {:.0} %", f.frame_drop_probability * 100.0);
        for o in &f.occlusions {
            let _ = write!(
                out,
                "; {} hidden {:.1}-{:.1} s",
                o.features.len(),
                o.start_s,
                o.start_s + o.duration_s
            );
        }
        for d in &f.delay_spikes {
            let _ = write!(out, "; +{:.0} ms at {:.1} s", d.delay_ms, d.start_s);
        }
        if let (Some(p), Some(t)) = (&self.kill_process, self.kill_after_s) {
            let _ = write!(out, "; kill {p} at {t:.1} s");
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn processes() -> Vec<String> {
        ["camera", "tracker", "mpc"].map(String::from).to_vec()
    }

    #[test]
    fn random_faults_are_reproducible_within_their_ranges() {
        let a = sample_faults("random", 7, 10, &processes())
            .expect("ok")
            .expect("some");
        let b = sample_faults("random", 7, 10, &processes())
            .expect("ok")
            .expect("some");
        assert_eq!(a, b);
        let f = &a.faults;
        assert!((0.0..MAX_DROP_PROBABILITY).contains(&f.frame_drop_probability));
        assert_eq!(f.occlusions[0].features.len(), 3, "30 % of 10");
        assert!(f.occlusions[0].features.iter().all(|&i| i < 10));
        assert!(processes().contains(a.kill_process.as_ref().expect("kill")));
        let t = a.kill_after_s.expect("time");
        assert!((FAULT_START_S.0..FAULT_START_S.1).contains(&t));
        f.validate(std::path::Path::new("s.toml"), "truth.faults", 10)
            .expect("a sample is a valid table");
        // Other seeds differ, and over many every process gets killed.
        let killed: std::collections::BTreeSet<String> = (0..60)
            .filter_map(|s| sample_faults("random", s, 10, &processes()).ok().flatten())
            .filter_map(|s| s.kill_process)
            .collect();
        assert_eq!(killed.len(), 3, "{killed:?}");
        assert!(a.describe().contains("kill"), "{}", a.describe());
    }

    #[test]
    fn none_gives_nothing_and_unknown_names_say_the_choices() {
        assert_eq!(sample_faults("none", 1, 10, &processes()), Ok(None));
        let e = sample_faults("chaos", 1, 10, &processes()).expect_err("unknown");
        assert!(e.contains("chaos") && e.contains("random"), "{e}");
        assert!(sample_faults("random", 1, 0, &processes()).is_err());
    }
}

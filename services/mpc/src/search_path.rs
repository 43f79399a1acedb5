//! The vision-loss search path (thesis 7.3.1): the joint states at which
//! the tracker last saw enough features, retraced backwards at a reduced
//! speed. Those states are where the camera saw the object, so going back
//! along them is the motion most likely to bring it into view again, and
//! (in a static scene) the one the arm has just shown to be free; every
//! command along it is still checked by the collision service.

use std::collections::VecDeque;

use common::robot::JointVector;

/// The recent joint states with enough features, oldest first.
#[derive(Debug, Clone, PartialEq)]
pub struct JointHistory {
    window_ns: u64,
    samples: VecDeque<(u64, JointVector)>,
}

impl JointHistory {
    /// Keeps the last `window_s` seconds.
    pub fn new(window_s: f64) -> Self {
        JointHistory {
            window_ns: (window_s.max(0.0) * 1e9) as u64,
            samples: VecDeque::new(),
        }
    }

    /// Features were seen with the joints at `q_rad` at `t_ns`. Non-finite
    /// joints and samples older than the newest are ignored.
    pub fn push(&mut self, t_ns: u64, q_rad: &JointVector) {
        let newest = self.samples.back().map_or(0, |s| s.0);
        if !q_rad.iter().all(|v| v.is_finite()) || t_ns < newest {
            return;
        }
        self.samples.push_back((t_ns, *q_rad));
        let oldest_kept = t_ns.saturating_sub(self.window_ns);
        while self.samples.front().is_some_and(|s| s.0 < oldest_kept) {
            self.samples.pop_front();
        }
    }

    /// When the newest sample was taken, ns.
    pub fn newest_ns(&self) -> Option<u64> {
        self.samples.back().map(|s| s.0)
    }

    pub fn clear(&mut self) {
        self.samples.clear();
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
}

/// A joint path sampled every `dt_s` at a bounded per-joint speed.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchPath {
    dt_s: f64,
    /// Sample k is the target k dt into the search.
    samples: Vec<JointVector>,
    /// Per sample: how far back in the recorded history it is, s.
    history_age_s: Vec<f64>,
}

impl SearchPath {
    /// From `q_start` (where the arm is) back through `history`, newest
    /// sample first, as straight joint-space segments each run at the
    /// fastest speed with every joint r within `qd_rad_s[r]`; sampled every
    /// `dt_s` and cut after `max_duration_s`. `None` for a non-positive
    /// `dt_s` or a speed that is not positive.
    pub fn retrace(
        history: &JointHistory,
        q_start: &JointVector,
        qd_rad_s: &JointVector,
        dt_s: f64,
        max_duration_s: f64,
    ) -> Option<SearchPath> {
        let speeds_ok = qd_rad_s.iter().all(|v| *v > 0.0 && v.is_finite());
        if !(dt_s > 0.0 && dt_s.is_finite() && speeds_ok) {
            return None;
        }
        let newest_ns = history.samples.back().map_or(0, |s| s.0);
        let mut vertices = vec![(*q_start, 0.0)];
        vertices.extend(
            history
                .samples
                .iter()
                .rev()
                .map(|(t, q)| (*q, (newest_ns - t) as f64 * 1e-9)),
        );
        let mut samples = vec![*q_start];
        let mut history_age_s = vec![0.0];
        // The budget in samples; the path can never be longer.
        let max_samples = 1 + (max_duration_s.max(0.0) / dt_s).floor() as usize;
        // Time left over from the last sample to the current vertex, s.
        let mut carried_s = 0.0;
        for pair in vertices.windows(2) {
            let ((a, age_a), (b, age_b)) = (pair[0], pair[1]);
            let seg_s = (0..6)
                .map(|r| (b[r] - a[r]).abs() / qd_rad_s[r])
                .fold(0.0_f64, f64::max);
            if seg_s == 0.0 {
                continue;
            }
            // Samples inside this segment at carried + dt, carried + 2 dt, ...
            let mut t = dt_s - carried_s;
            while t <= seg_s {
                if samples.len() >= max_samples {
                    return Some(SearchPath {
                        dt_s,
                        samples,
                        history_age_s,
                    });
                }
                let f = t / seg_s;
                samples.push(core::array::from_fn(|r| a[r] + f * (b[r] - a[r])));
                history_age_s.push(age_a + f * (age_b - age_a));
                t += dt_s;
            }
            carried_s = seg_s - (t - dt_s);
        }
        // The oldest state itself ends the path (less than dt after the last sample).
        let (last, age) = vertices[vertices.len() - 1];
        if carried_s > 0.0 && samples.len() < max_samples {
            samples.push(last);
            history_age_s.push(age);
        }
        Some(SearchPath {
            dt_s,
            samples,
            history_age_s,
        })
    }

    /// The samples, one per `dt_s`, the first at the start.
    pub fn samples(&self) -> &[JointVector] {
        &self.samples
    }

    /// Time to run the whole path, s.
    pub fn duration_s(&self) -> f64 {
        (self.samples.len() - 1) as f64 * self.dt_s
    }

    /// The target `t_s` into the search (linear between samples, the end
    /// after it).
    pub fn at(&self, t_s: f64) -> JointVector {
        let (k, f) = self.locate(t_s);
        match self.samples.get(k + 1) {
            Some(b) => {
                let a = &self.samples[k];
                core::array::from_fn(|r| a[r] + f * (b[r] - a[r]))
            }
            None => self.samples[k],
        }
    }

    /// How far back in the recorded history the path is at `t_s`, s.
    pub fn history_age_s(&self, t_s: f64) -> f64 {
        let (k, f) = self.locate(t_s);
        match self.history_age_s.get(k + 1) {
            Some(b) => self.history_age_s[k] + f * (b - self.history_age_s[k]),
            None => self.history_age_s[k],
        }
    }

    /// True once `t_s` reaches the end of the path.
    pub fn is_done(&self, t_s: f64) -> bool {
        t_s >= self.duration_s()
    }

    /// Sample index and fraction to the next one at `t_s`.
    fn locate(&self, t_s: f64) -> (usize, f64) {
        let s = (t_s.max(0.0) / self.dt_s).min((self.samples.len() - 1) as f64);
        let k = s.floor() as usize;
        (k, s - k as f64)
    }
}

#[cfg(test)]
#[path = "search_path_tests.rs"]
mod tests;

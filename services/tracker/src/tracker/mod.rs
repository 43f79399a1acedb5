//! The feature tracker: adaptive windows and thresholds per feature (thesis
//! 6.9.1), started from the first frame by detection plus correspondence.
//!
//! Per frame only the windows are scanned: the followed features first
//! (window on their constant-velocity prediction, sized by blob size and
//! speed), then the lost ones (window on the reference pattern carried by
//! the tracked features, growing per lost frame, accepted only when
//! unambiguous). A feature is valid when its blob was measured whole; cut
//! by the frame edge it is followed but invalid.

mod start;

use common::config::TrackerConfig;

use crate::image::ImageView;
use crate::measure::Rules;
use crate::occlusion::AreaScreen;
use crate::predict::{carried, follow_half_px, search_half_px, updated_velocity};
use crate::search::{Outcome, Request, Search};

/// One model point's feature in the current frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedFeature {
    /// Index of the model point (thesis Table 6.4 order, from 0).
    pub model_index: usize,
    /// Sub-pixel centroid when valid; otherwise the best guess of where it
    /// is (cut centroid, or search centre), and (0, 0) if there is none.
    pub uv_px: [f64; 2],
    /// Measured whole in this frame.
    pub valid: bool,
    /// Coverage area of the last whole measurement, px^2.
    pub area_px: f64,
    /// Consecutive frames not valid (0 when valid).
    pub frames_lost: u32,
}

/// What the tracker remembers of a feature besides what it reports.
#[derive(Debug, Clone)]
struct Track {
    /// Image velocity, px per frame.
    velocity_px: [f64; 2],
    /// Measured at least once.
    located: bool,
    /// Consecutive frames without any blob (cut ones count as found).
    missing: u32,
    /// The caller's prediction of the previous frame.
    caller_uv_px: Option<[f64; 2]>,
    /// Positions of all features in the last frame this one was found: the
    /// constellation its prediction is carried from while it is lost.
    snapshot: Vec<Option<[f64; 2]>>,
    /// Got a blob in this frame (and whether it was whole).
    served: Option<bool>,
    /// Expected whole area before this frame's common scale, px^2 (0 = not
    /// yet measured): the partial-occlusion test (`occlusion`).
    reference_area_px: f64,
    /// This frame's search centre while it has no blob: reported as its
    /// position if none is found (the previous position stays until then,
    /// for the velocity).
    guess_uv_px: Option<[f64; 2]>,
}

/// Tracks the features of one object model.
#[derive(Debug)]
pub struct Tracker {
    config: TrackerConfig,
    rules: Rules,
    features: Vec<TrackedFeature>,
    tracks: Vec<Track>,
    search: Search,
    /// Positions of the features found in the previous frame.
    seen: Vec<Option<[f64; 2]>>,
    requests: Vec<Request>,
    outcomes: Vec<(usize, Outcome)>,
    /// Valid -> invalid transitions of any feature since the start, and the
    /// validity before this frame (reused buffer).
    loss_events: u64,
    was_valid: Vec<bool>,
    /// The partial-occlusion test's common area scale.
    areas: AreaScreen,
}

impl Tracker {
    /// The features of the last frame, one per model point.
    pub fn features(&self) -> &[TrackedFeature] {
        &self.features
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// How many times a feature went from valid to invalid since the
    /// tracker started (the same count as the summary's
    /// `features_lost_by_tracker` takes from `vision/features`).
    pub fn loss_events(&self) -> u64 {
        self.loss_events
    }

    /// Tracks the features into `view`. `predictions` (index = model point,
    /// may be shorter or empty) are the caller's model projections for this
    /// frame: the best guess for lost features, and with
    /// `prediction = "caller"` the motion of followed ones.
    pub fn track(
        &mut self,
        view: &ImageView<'_>,
        predictions: &[Option<[f64; 2]>],
    ) -> &[TrackedFeature] {
        let caller = |i: usize| {
            predictions
                .get(i)
                .copied()
                .flatten()
                .filter(|p| p[0].is_finite() && p[1].is_finite())
        };
        let mut was_valid = std::mem::take(&mut self.was_valid);
        was_valid.clear();
        was_valid.extend(self.features.iter().map(|f| f.valid));
        self.search.begin_frame();
        for t in &mut self.tracks {
            (t.served, t.guess_uv_px) = (None, None);
        }
        for i in 0..self.features.len() {
            if self.tracks[i].missing == 0 {
                let centre = self.followed_prediction(i, caller(i));
                let half = self.follow_half(i);
                let mut request = self.request(i, centre, half, Some(self.features[i].area_px));
                // Beyond this a followed feature has jumped: not its blob
                // (its own is hidden) unless the stricter search agrees.
                request.gate_px = Some(self.radius(i).max(0.5 * self.config.min_window_px));
                self.requests.push(request);
            }
        }
        self.settle(view, None);
        let tracks = &self.tracks;
        self.areas
            .begin_frame(&self.outcomes, |i| tracks[i].reference_area_px);
        self.apply_outcomes();
        for i in 0..self.features.len() {
            if self.tracks[i].served.is_none() {
                self.request_lost(i, caller(i), &caller);
            }
        }
        self.settle(view, Some(self.config.ambiguity_ratio));
        self.apply_outcomes();
        for i in 0..self.features.len() {
            self.finish_frame(i, caller(i));
        }
        let lost = self.features.iter().zip(&was_valid);
        self.loss_events += lost.filter(|(f, was)| **was && !f.valid).count() as u64;
        self.was_valid = was_valid;
        self.seen.clear();
        let found = self.tracks.iter().zip(&self.features);
        self.seen
            .extend(found.map(|(t, f)| t.served.map(|_| f.uv_px)));
        &self.features
    }

    fn request(
        &self,
        feature: usize,
        centre_uv_px: [f64; 2],
        half_px: f64,
        area_px: Option<f64>,
    ) -> Request {
        Request {
            feature,
            centre_uv_px,
            half_px,
            max_half_px: 0.5 * self.config.max_window_px,
            growth: self.config.search_growth,
            area_px: area_px.filter(|a| *a > 0.0),
            area_ratio: self.config.max_area_ratio,
            gate_px: None,
        }
    }

    fn radius(&self, i: usize) -> f64 {
        (self.features[i].area_px / std::f64::consts::PI).sqrt()
    }

    fn follow_half(&self, i: usize) -> f64 {
        follow_half_px(&self.config, self.radius(i), self.tracks[i].velocity_px)
    }

    /// Previous position plus the image velocity, or plus the change of the
    /// caller's prediction (its camera self-motion) when so configured.
    fn followed_prediction(&self, i: usize, caller_now: Option<[f64; 2]>) -> [f64; 2] {
        let [u, v] = self.features[i].uv_px;
        let step = match (
            self.config.prediction.as_str(),
            caller_now,
            self.tracks[i].caller_uv_px,
        ) {
            ("caller", Some(now), Some(before)) => [now[0] - before[0], now[1] - before[1]],
            _ => self.tracks[i].velocity_px,
        };
        [u + step[0], v + step[1]]
    }

    /// Search request of a feature without a blob so far in this frame.
    fn request_lost(
        &mut self,
        i: usize,
        caller_now: Option<[f64; 2]>,
        caller: &dyn Fn(usize) -> Option<[f64; 2]>,
    ) {
        let Some((centre, carriers)) = self.lost_prediction(i, caller_now, caller) else {
            return;
        };
        self.tracks[i].guess_uv_px = Some(centre);
        let t = &self.tracks[i];
        let half = search_half_px(&self.config, self.follow_half(i), t.missing + 1, t.located);
        let area = t.located.then_some(self.features[i].area_px);
        let mut request = self.request(i, centre, half, area);
        request.area_ratio = self.config.max_area_ratio.powi(2);
        // Carried by enough tracked features, the prediction is as good as
        // the first frame's fitted model: the same gate applies.
        if carriers >= 3 {
            request.gate_px = Some(self.config.correspondence_gate_px);
        }
        self.requests.push(request);
    }

    /// The caller's prediction, else the constellation of the last frame it
    /// was found in, each carried by the features valid now; else its own
    /// extrapolated motion; `None` for a feature never seen nor predicted.
    /// Also returns the number of tracked features it was carried by.
    fn lost_prediction(
        &self,
        i: usize,
        caller_now: Option<[f64; 2]>,
        caller: &dyn Fn(usize) -> Option<[f64; 2]>,
    ) -> Option<([f64; 2], usize)> {
        let t = &self.tracks[i];
        let reference = |j: usize| match caller_now {
            Some(_) => caller(j),
            None if t.missing == 0 => self.seen.get(j).copied().flatten(),
            None => t.snapshot.get(j).copied().flatten(),
        };
        let own = caller_now.or(reference(i));
        let (mut from, mut to) = (Vec::new(), Vec::new());
        for j in 0..self.features.len() {
            let valid_now = j != i && self.tracks[j].served == Some(true);
            if let (true, Some(p)) = (valid_now, reference(j)) {
                from.push(p);
                to.push(self.features[j].uv_px);
            }
        }
        match own {
            Some(own) if caller_now.is_some() || !from.is_empty() => {
                Some((carried(own, &from, &to), from.len()))
            }
            _ if t.located => {
                let [u, v] = self.features[i].uv_px;
                Some(([u + t.velocity_px[0], v + t.velocity_px[1]], 0))
            }
            _ => None,
        }
    }

    fn settle(&mut self, view: &ImageView<'_>, ambiguity_ratio: Option<f64>) {
        for request in &self.requests {
            self.search.look(view, &self.rules, request);
        }
        self.requests.clear();
        if ambiguity_ratio.is_none() {
            self.search.apply_common_motion();
        }
        let outcomes = &mut self.outcomes;
        self.search
            .settle(view, &self.rules, ambiguity_ratio, |f, o| {
                outcomes.push((f, o))
            });
    }

    fn apply_outcomes(&mut self) {
        let tracks = &self.tracks;
        self.areas
            .screen(&mut self.outcomes, |i| tracks[i].reference_area_px);
        let gain = self.config.velocity_gain;
        for (i, outcome) in self.outcomes.drain(..) {
            let (f, t) = (&mut self.features[i], &mut self.tracks[i]);
            let followed = t.missing == 0;
            let uv = match outcome {
                Outcome::Measured(r) => {
                    (f.valid, f.area_px, f.frames_lost) = (true, r.area_px, 0);
                    r.uv_px
                }
                Outcome::Clipped { uv_px } => {
                    f.valid = false;
                    uv_px
                }
            };
            let step = [uv[0] - f.uv_px[0], uv[1] - f.uv_px[1]];
            t.velocity_px = if followed {
                updated_velocity(t.velocity_px, step, gain)
            } else {
                [0.0, 0.0]
            };
            f.uv_px = uv;
            t.served = Some(f.valid);
            t.located |= f.valid;
        }
    }

    /// Bookkeeping at the end of a frame: counters, and the constellation
    /// of a feature that has just been lost.
    fn finish_frame(&mut self, i: usize, caller_now: Option<[f64; 2]>) {
        let t = &mut self.tracks[i];
        let f = &mut self.features[i];
        let whole = (t.served == Some(true)).then_some(f.area_px);
        t.reference_area_px = self.areas.next_reference(t.reference_area_px, whole);
        match t.served {
            Some(whole) => {
                t.missing = 0;
                if !whole {
                    f.frames_lost = f.frames_lost.saturating_add(1);
                }
            }
            None => {
                if t.missing == 0 {
                    t.snapshot.clone_from(&self.seen);
                }
                if let Some(guess) = t.guess_uv_px {
                    f.uv_px = guess;
                }
                f.valid = false;
                f.frames_lost = f.frames_lost.saturating_add(1);
                t.missing = t.missing.saturating_add(1);
                if t.missing > self.config.max_frames_lost {
                    t.velocity_px = [0.0, 0.0];
                }
            }
        }
        t.caller_uv_px = caller_now;
    }
}

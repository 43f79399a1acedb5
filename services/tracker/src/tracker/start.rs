//! Starting the tracker on the first frame (or the teach step's single
//! reference image): detection plus correspondence to the 3-D model at its
//! rough pose (or, for callers without a camera model, to 2-D predictions),
//! or hand-placed positions.

use common::config::TrackerConfig;
use common::msg::MAX_FEATURES;

use super::{Track, TrackedFeature, Tracker};
use crate::correspond::correspond;
use crate::detect::{Detection, detect};
use crate::error::CorrespondenceError;
use crate::image::ImageView;
use crate::measure::Rules;
use crate::model_correspondence::correspond_to_model;
use crate::occlusion::AreaScreen;
use crate::rough_view::RoughView;
use crate::search::Search;

impl Tracker {
    /// From the explicit correspondence of `config` when it has one, else by
    /// detection and correspondence to the model of `rough`.
    pub fn start_from_model(
        view: &ImageView<'_>,
        config: &TrackerConfig,
        rough: &RoughView,
    ) -> Result<Tracker, CorrespondenceError> {
        if config.explicit_correspondence.is_empty() {
            return Tracker::initialise_from_model(view, config, rough);
        }
        let points = rough.object_points_m.len();
        Tracker::from_correspondence(view, config, points, &explicit(config))
    }

    /// Detects the blobs of `view` and matches them to the model points of
    /// `rough` ([`crate::model_correspondence`]). Model points left
    /// unmatched start lost, searched for around their fitted projection.
    pub fn initialise_from_model(
        view: &ImageView<'_>,
        config: &TrackerConfig,
        rough: &RoughView,
    ) -> Result<Tracker, CorrespondenceError> {
        let detections = detect(view, config);
        let positions: Vec<[f64; 2]> = detections.iter().map(|d| d.uv_px).collect();
        let c = correspond_to_model(&positions, rough, config)?;
        Ok(Tracker::matched(
            config,
            &detections,
            &c.matches,
            &c.fitted_px,
            &rough.predictions(),
        ))
    }

    /// From the explicit correspondence of `config` when it has one, else by
    /// detection and correspondence to `predictions` (index = model point)
    /// by a 2-D similarity ([`crate::correspond()`]): for callers without a
    /// camera model. The services use [`Tracker::start_from_model`].
    pub fn start(
        view: &ImageView<'_>,
        config: &TrackerConfig,
        predictions: &[Option<[f64; 2]>],
    ) -> Result<Tracker, CorrespondenceError> {
        if config.explicit_correspondence.is_empty() {
            return Tracker::initialise(view, config, predictions);
        }
        Tracker::from_correspondence(view, config, predictions.len(), &explicit(config))
    }

    /// Detects the blobs of `view` and matches them to the model points
    /// whose image positions `predictions` gives (projected with the rough
    /// model pose; `None` for points not expected in view). Model points
    /// left unmatched start lost and are searched for in later frames.
    pub fn initialise(
        view: &ImageView<'_>,
        config: &TrackerConfig,
        predictions: &[Option<[f64; 2]>],
    ) -> Result<Tracker, CorrespondenceError> {
        let detections = detect(view, config);
        let positions: Vec<[f64; 2]> = detections.iter().map(|d| d.uv_px).collect();
        let c = correspond(&positions, predictions, config)?;
        let guesses: Vec<Option<[f64; 2]>> = predictions
            .iter()
            .map(|p| p.map(|p| c.transform.apply(p)))
            .collect();
        Ok(Tracker::matched(
            config,
            &detections,
            &c.matches,
            &guesses,
            predictions,
        ))
    }

    /// The tracker on `detections` matched per model point by `matches`;
    /// an unmatched point starts lost at its `guesses` entry (the model's
    /// fitted prediction). `predictions` are the caller's for this frame.
    fn matched(
        config: &TrackerConfig,
        detections: &[Detection],
        matches: &[Option<usize>],
        guesses: &[Option<[f64; 2]>],
        predictions: &[Option<[f64; 2]>],
    ) -> Tracker {
        let mut tracker = Tracker::empty(config, matches.len());
        let mut areas: Vec<f64> = matches
            .iter()
            .flatten()
            .map(|&j| detections[j].area_px)
            .collect();
        areas.sort_by(f64::total_cmp);
        let typical_area = areas.get(areas.len() / 2).copied().unwrap_or(0.0);
        for (i, m) in matches.iter().enumerate() {
            let f = &mut tracker.features[i];
            match m {
                Some(j) => {
                    (f.uv_px, f.area_px, f.valid, f.frames_lost) =
                        (detections[*j].uv_px, detections[*j].area_px, true, 0);
                    (tracker.tracks[i].located, tracker.tracks[i].missing) = (true, 0);
                }
                None => {
                    let guess = guesses.get(i).copied().flatten();
                    (f.uv_px, f.area_px) = (guess.unwrap_or([0.0, 0.0]), typical_area);
                }
            }
        }
        let seen: Vec<Option<[f64; 2]>> = tracker
            .features
            .iter()
            .map(|f| f.valid.then_some(f.uv_px))
            .collect();
        for (i, t) in tracker.tracks.iter_mut().enumerate() {
            t.caller_uv_px = predictions.get(i).copied().flatten();
            if !tracker.features[i].valid {
                t.snapshot = seen.clone();
                let guess = guesses
                    .get(i)
                    .copied()
                    .flatten()
                    .map(|_| tracker.features[i].uv_px);
                t.snapshot[i] = guess;
            }
        }
        tracker.seen = seen;
        tracker
    }

    /// Starts from hand-placed positions `(model_index, uv_px)` of some of
    /// the `model_points` model points: each is looked for in the largest
    /// window around its position and taken only if unambiguous.
    pub fn from_correspondence(
        view: &ImageView<'_>,
        config: &TrackerConfig,
        model_points: usize,
        explicit: &[(usize, [f64; 2])],
    ) -> Result<Tracker, CorrespondenceError> {
        if model_points > MAX_FEATURES {
            let (count, max) = (model_points, MAX_FEATURES);
            return Err(CorrespondenceError::TooManyModelPoints { count, max });
        }
        for (k, &(model_index, _)) in explicit.iter().enumerate() {
            if model_index >= model_points {
                let count = model_points;
                return Err(CorrespondenceError::ExplicitIndexOutOfRange { model_index, count });
            }
            if explicit[..k].iter().any(|e| e.0 == model_index) {
                return Err(CorrespondenceError::ExplicitDuplicate { model_index });
            }
        }
        let mut tracker = Tracker::empty(config, model_points);
        tracker.search.begin_frame();
        for &(i, uv) in explicit {
            tracker.features[i].uv_px = uv;
            let request = tracker.request(i, uv, 0.5 * config.max_window_px, None);
            tracker.requests.push(request);
        }
        tracker.settle(view, Some(config.ambiguity_ratio));
        tracker.apply_outcomes();
        for i in 0..model_points {
            tracker.finish_frame(i, None);
        }
        tracker.seen = tracker
            .features
            .iter()
            .map(|f| f.valid.then_some(f.uv_px))
            .collect();
        // An explicit point not found is looked for where it was placed,
        // carried along by the ones that were.
        for &(i, uv) in explicit {
            if tracker.tracks[i].served.is_none() {
                tracker.tracks[i].snapshot.clone_from(&tracker.seen);
                tracker.tracks[i].snapshot[i] = Some(uv);
            }
        }
        let found = tracker.features.iter().filter(|f| f.valid).count();
        if found < config.min_features {
            let (listed, needed) = (explicit.len(), config.min_features);
            return Err(CorrespondenceError::ExplicitNotFound {
                found,
                listed,
                needed,
            });
        }
        Ok(tracker)
    }

    fn empty(config: &TrackerConfig, model_points: usize) -> Tracker {
        let feature = |model_index| TrackedFeature {
            model_index,
            uv_px: [0.0, 0.0],
            valid: false,
            area_px: 0.0,
            frames_lost: 1,
        };
        let track = Track {
            velocity_px: [0.0, 0.0],
            located: false,
            missing: 1,
            caller_uv_px: None,
            snapshot: vec![None; model_points],
            served: None,
            reference_area_px: 0.0,
            guess_uv_px: None,
        };
        Tracker {
            config: config.clone(),
            rules: Rules::from_config(config),
            features: (0..model_points).map(feature).collect(),
            tracks: vec![track; model_points],
            search: Search::default(),
            seen: vec![None; model_points],
            requests: Vec::new(),
            outcomes: Vec::new(),
            loss_events: 0,
            was_valid: Vec::with_capacity(model_points),
            areas: AreaScreen::default(),
        }
    }
}

/// The hand-placed positions of `config`: (model index, uv px).
fn explicit(config: &TrackerConfig) -> Vec<(usize, [f64; 2])> {
    config
        .explicit_correspondence
        .iter()
        .map(|e| (e.model_index, [e.u_px, e.v_px]))
        .collect()
}

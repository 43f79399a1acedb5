//! Frame-to-frame tracking: motion, leaving and re-entering the frame,
//! distractors.

use std::path::Path;

use common::config::{TrackerConfig, parse_toml};

use super::support::*;
use crate::image::ImageView;
use crate::synthetic::Disc;
use crate::tracker::Tracker;

const RADIUS_PX: f64 = 10.0;

/// The tracker started on the first pattern, with predictions `offset` off.
fn started_with(first: &[[f64; 2]], config: &TrackerConfig, offset: [f64; 2]) -> Tracker {
    let pixels = frame(&discs_at(first, RADIUS_PX), &sensor(2.0, 0.0), 100);
    let view = ImageView::new(W, H, &pixels).expect("view");
    let predictions: Vec<_> = first
        .iter()
        .map(|p| Some([p[0] + offset[0], p[1] + offset[1]]))
        .collect();
    Tracker::initialise(&view, config, &predictions).unwrap_or_else(|e| panic!("{e}"))
}

fn started(first: &[[f64; 2]], config: &TrackerConfig) -> Tracker {
    started_with(first, config, [0.0, 0.0])
}

fn step(tracker: &mut Tracker, discs: &[Disc], predictions: &[Option<[f64; 2]>], seed: u64) {
    let pixels = frame(discs, &sensor(2.0, 0.0), seed);
    let view = ImageView::new(W, H, &pixels).expect("view");
    tracker.track(&view, predictions);
}

/// Pattern of frame k: from rest, accelerating to `speed` px/frame within
/// 5 frames, turning 1 deg per frame.
fn moving(k: usize, speed: f64) -> Vec<[f64; 2]> {
    let ramp = |k: f64| {
        if k < 5.0 {
            0.5 * speed * k * k / 5.0
        } else {
            speed * (k - 2.5)
        }
    };
    let s = ramp(k as f64);
    let centre = [250.0 + 0.8 * s, 250.0 + 0.5 * s];
    conrod(centre, START_PX_PER_M, (k as f64).to_radians())
}

#[test]
fn a_moving_pattern_is_tracked_at_twenty_pixels_per_frame() {
    let config = TrackerConfig::default();
    let mut tracker = started(&moving(0, 20.0), &config);
    let mut worst: f64 = 0.0;
    for k in 1..25 {
        let truth = moving(k, 20.0);
        step(&mut tracker, &discs_at(&truth, RADIUS_PX), &[], k as u64);
        for (f, t) in tracker.features().iter().zip(&truth) {
            assert!(f.valid, "frame {k}: {f:?}");
            worst = worst.max(distance(f.uv_px, *t));
        }
    }
    eprintln!("20 px/frame, sigma 2: worst error {worst:.3} px");
    assert!(worst < 0.3, "{worst}");
}

#[test]
fn the_caller_motion_model_follows_camera_self_motion() {
    // `prediction = "caller"` (parsed: the enum is not re-exported by
    // `common::config`).
    let text = "prediction = \"caller\"\n";
    let config: TrackerConfig = parse_toml(Path::new("test.toml"), text).expect("valid");
    let mut tracker = started_with(&moving(0, 25.0), &config, [20.0, -20.0]);
    for k in 1..20 {
        let truth = moving(k, 25.0);
        // The caller knows the motion (camera self-motion from the joint
        // states) but its rough model is 20 px off.
        let predictions: Vec<_> = truth
            .iter()
            .map(|p| Some([p[0] + 20.0, p[1] - 20.0]))
            .collect();
        step(
            &mut tracker,
            &discs_at(&truth, RADIUS_PX),
            &predictions,
            200 + k as u64,
        );
        for (f, t) in tracker.features().iter().zip(&truth) {
            assert!(f.valid && distance(f.uv_px, *t) < 0.3, "frame {k}: {f:?}");
        }
    }
}

/// Pattern panning right so that model point 0 (the rightmost) leaves the
/// frame, then back (a smooth camera pan: up to 12 px/frame); frame k.
fn sliding(k: usize) -> Vec<[f64; 2]> {
    let shift = 250.0 * (std::f64::consts::PI * k as f64 / 40.0).sin();
    conrod([700.0 + shift, 300.0], START_PX_PER_M, 0.0)
}

fn leave_and_return(with_predictions: bool) {
    let config = TrackerConfig::default();
    let mut tracker = started(&sliding(0), &config);
    let mut inside_since: Option<usize> = None;
    let mut was_out = false;
    let mut latency = None;
    for k in 1..=40 {
        let truth = sliding(k);
        let predictions: Vec<_> = if with_predictions {
            truth
                .iter()
                .map(|p| Some([p[0] - 15.0, p[1] + 10.0]))
                .collect()
        } else {
            Vec::new()
        };
        step(
            &mut tracker,
            &discs_at(&truth, RADIUS_PX),
            &predictions,
            300 + k as u64,
        );
        let f = tracker.features()[0];
        let right_edge = truth[0][0] + RADIUS_PX;
        if right_edge > W as f64 + 0.5 {
            assert!(
                !f.valid,
                "frame {k}: disc cut by the frame edge reported valid {f:?}"
            );
            was_out = true;
            inside_since = None;
        } else if right_edge < W as f64 - 2.0 {
            let since = *inside_since.get_or_insert(k);
            if was_out && k >= since + 3 {
                assert!(
                    f.valid,
                    "frame {k}: back in view since frame {since}, still lost"
                );
            }
            if was_out && f.valid && latency.is_none() {
                latency = Some(k - since);
            }
            if f.valid {
                assert!(distance(f.uv_px, truth[0]) < 0.3, "frame {k}: {f:?}");
            }
        }
        for (g, t) in tracker.features()[1..].iter().zip(&truth[1..]) {
            if t[0] + RADIUS_PX < W as f64 - 2.0 {
                assert!(g.valid && distance(g.uv_px, *t) < 0.3, "frame {k}: {g:?}");
            }
        }
    }
    assert!(was_out, "the test must take the disc out of the frame");
    eprintln!("predictions {with_predictions}: valid {latency:?} frames after fully re-entering");
    assert!(tracker.features()[0].valid);
}

#[test]
fn a_disc_leaving_the_frame_is_invalid_and_back_within_three_frames() {
    leave_and_return(true);
}

#[test]
fn a_disc_leaving_the_frame_comes_back_without_caller_predictions() {
    leave_and_return(false);
}

#[test]
fn an_abrupt_reversal_next_to_the_frame_edge_keeps_every_identity() {
    // 10 px/frame to the right, then at once 10 px/frame back: every
    // constant-velocity prediction is 20 px off, and model point 1's lands
    // next to the cut blob of model point 0.
    let at = |k: usize| {
        let shift = if k <= 12 {
            10.0 * k as f64
        } else {
            10.0 * (24 - k) as f64
        };
        conrod([830.0 + shift, 400.0], START_PX_PER_M, 0.0)
    };
    let mut tracker = started(&at(0), &TrackerConfig::default());
    for k in 1..=24 {
        let truth = at(k);
        step(
            &mut tracker,
            &discs_at(&truth, RADIUS_PX),
            &[],
            600 + k as u64,
        );
        for (f, t) in tracker.features().iter().zip(&truth) {
            if t[0] + RADIUS_PX < W as f64 - 2.0 && f.valid {
                assert!(distance(f.uv_px, *t) < 0.3, "frame {k}: {f:?} vs {t:?}");
            }
            if t[0] + RADIUS_PX < W as f64 - 2.0 && f.model_index > 0 {
                assert!(f.valid, "frame {k}: {f:?}");
            }
        }
    }
    assert!(tracker.features().iter().all(|f| f.valid));
}

#[test]
fn a_spurious_blob_near_a_feature_does_not_steal_it() {
    let config = TrackerConfig::default();
    let mut tracker = started(&moving(0, 8.0), &config);
    for k in 1..20 {
        let truth = moving(k, 8.0);
        let mut discs = discs_at(&truth, RADIUS_PX);
        if k >= 5 {
            // Brighter and larger, 2.5 radii from the small end (model point 9).
            discs.push(Disc {
                centre_uv_px: [truth[9][0] - 25.0, truth[9][1] + 4.0],
                radius_px: 1.2 * RADIUS_PX,
                grey: 250.0,
            });
        }
        step(&mut tracker, &discs, &[], 400 + k as u64);
        for (f, t) in tracker.features().iter().zip(&truth) {
            assert!(f.valid && distance(f.uv_px, *t) < 0.3, "frame {k}: {f:?}");
        }
    }
}

#[test]
fn a_feature_hidden_at_the_start_is_picked_up_when_it_appears() {
    let config = TrackerConfig::default();
    let truth = conrod([500.0, 380.0], START_PX_PER_M, 0.4);
    let mut shown = discs_at(&truth, RADIUS_PX);
    shown.remove(7);
    let pixels = frame(&shown, &sensor(2.0, 0.0), 500);
    let view = ImageView::new(W, H, &pixels).expect("view");
    // The rough model: 40 px and 20 deg off.
    let rough = conrod([540.0, 360.0], START_PX_PER_M, 0.05);
    let predictions: Vec<_> = rough.iter().copied().map(Some).collect();
    let mut tracker =
        Tracker::initialise(&view, &config, &predictions).unwrap_or_else(|e| panic!("{e}"));
    assert!(!tracker.features()[7].valid);
    step(
        &mut tracker,
        &discs_at(&truth, RADIUS_PX),
        &predictions,
        501,
    );
    let f = tracker.features()[7];
    assert!(f.valid && distance(f.uv_px, truth[7]) < 0.3, "{f:?}");
}

#[test]
fn a_hidden_feature_is_not_replaced_by_a_blob_nearby() {
    let config = TrackerConfig::default();
    let mut tracker = started(&moving(0, 6.0), &config);
    for k in 1..24 {
        let truth = moving(k, 6.0);
        let mut discs = discs_at(&truth, RADIUS_PX);
        let hidden = (6..14).contains(&k);
        if hidden {
            discs.remove(9);
        }
        // A blob 30 px from model point 9 (as far as its neighbours), from
        // frame 5 on.
        let spurious = [truth[9][0] - 28.0, truth[9][1] + 11.0];
        if k >= 5 {
            discs.push(disc(spurious, RADIUS_PX));
        }
        step(&mut tracker, &discs, &[], 700 + k as u64);
        let f = tracker.features()[9];
        if hidden {
            assert!(!f.valid, "frame {k}: hidden, yet {f:?}");
        } else {
            assert!(
                f.valid && distance(f.uv_px, truth[9]) < 0.3,
                "frame {k}: {f:?}"
            );
        }
    }
}

#[test]
fn a_window_that_may_not_grow_still_returns() {
    // search_growth = 1 is valid: the tracker must not retry forever, and
    // with windows that cannot grow a 12 px/frame start is still followed
    // from the second frame on.
    let config = TrackerConfig {
        search_growth: 1.0,
        ..TrackerConfig::default()
    };
    let mut tracker = started(&moving(0, 12.0), &config);
    for k in 1..10 {
        let truth = moving(k, 12.0);
        step(
            &mut tracker,
            &discs_at(&truth, RADIUS_PX),
            &[],
            800 + k as u64,
        );
    }
    let truth = moving(9, 12.0);
    for (f, t) in tracker.features().iter().zip(&truth) {
        assert!(f.valid && distance(f.uv_px, *t) < 0.3, "{f:?}");
    }
}

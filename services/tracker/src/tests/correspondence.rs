//! Which blob is which model point, from the rough model's prediction.

use common::camera::CameraIntrinsics;
use common::config::TrackerConfig;
use common::geometry::{ry, rz, txyz};
use nalgebra::{Isometry3, Point3};

use super::support::*;
use crate::correspond::correspond;
use crate::detect::detect;
use crate::error::CorrespondenceError;
use crate::image::ImageView;
use crate::tracker::Tracker;

/// Projections of the conrod model points (Table 6.4, with their z) under
/// the camera-from-object pose `c_t_o`, and the disc radius of each.
fn project(c_t_o: &Isometry3<f64>) -> Vec<([f64; 2], f64)> {
    let camera = CameraIntrinsics::thesis_xc_hr70();
    let z = [
        0.0, -0.003, 0.0, 0.0, 0.0, -0.003, 0.0, -0.008, -0.008, -0.008,
    ];
    CONROD_XY_M
        .iter()
        .zip(z)
        .map(|(&[x, y], z)| {
            let p = c_t_o * Point3::new(x, y, z);
            let uv = camera.project(&p).expect("in front");
            (uv, 0.004 * camera.focal_m * camera.ku_px_per_m / p.z)
        })
        .collect()
}

fn start(
    image: &[[f64; 2]],
    radius_px: f64,
    predictions: &[Option<[f64; 2]>],
    seed: u64,
) -> Tracker {
    let pixels = frame(&discs_at(image, radius_px), &sensor(2.0, 0.0), seed);
    let view = ImageView::new(W, H, &pixels).expect("view");
    Tracker::initialise(&view, &TrackerConfig::default(), predictions)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn assert_every_index_right(tracker: &Tracker, truth: &[[f64; 2]]) {
    for (f, t) in tracker.features().iter().zip(truth) {
        assert!(f.valid, "{f:?}");
        assert!(
            distance(f.uv_px, *t) < 0.2,
            "model point {}: {f:?} vs {t:?}",
            f.model_index
        );
    }
}

#[test]
fn a_translated_rotated_and_scaled_pattern_gets_every_index_right() {
    let predicted = conrod([480.0, 400.0], START_PX_PER_M, 0.0);
    let truth = conrod([560.0, 330.0], 1.15 * START_PX_PER_M, 45f64.to_radians());
    let predictions: Vec<_> = predicted.into_iter().map(Some).collect();
    let tracker = start(&truth, 11.0, &predictions, 1);
    assert_every_index_right(&tracker, &truth);
    // ... and the other way round.
    let truth = conrod([430.0, 420.0], 0.9 * START_PX_PER_M, -45f64.to_radians());
    let tracker = start(&truth, 9.0, &predictions, 2);
    assert_every_index_right(&tracker, &truth);
}

#[test]
fn the_thesis_rough_pose_error_with_tilt_and_perspective_is_absorbed() {
    // Rough: the pattern 2-5 cm off, 45 deg about the optical axis, no tilt;
    // truth tilted 10 deg about its y axis (one end resting on something).
    let rough = txyz(-0.02, 0.03, 0.40) * rz(0.0);
    let truth = txyz(0.01, -0.02, 0.42) * rz(45f64.to_radians()) * ry(10f64.to_radians());
    let predictions: Vec<_> = project(&rough)
        .into_iter()
        .map(|(uv, _)| Some(uv))
        .collect();
    let image = project(&truth);
    let discs: Vec<_> = image.iter().map(|&(uv, r)| disc(uv, r)).collect();
    let pixels = frame(&discs, &sensor(2.0, 0.5), 3);
    let view = ImageView::new(W, H, &pixels).expect("view");
    let config = TrackerConfig::default();
    let found: Vec<_> = detect(&view, &config).iter().map(|d| d.uv_px).collect();
    let c = correspond(&found, &predictions, &config).unwrap_or_else(|e| panic!("{e}"));
    let deg = c.transform.rotation_rad.to_degrees();
    eprintln!(
        "rough pose: fitted rotation {deg:.1} deg, scale {:.3}, residual {:.2} px RMS, ambiguity ratio {:.0}",
        c.transform.scale, c.rms_residual_px, c.ambiguity_ratio
    );
    let tracker =
        Tracker::initialise(&view, &config, &predictions).unwrap_or_else(|e| panic!("{e}"));
    let centres: Vec<_> = image.iter().map(|&(uv, _)| uv).collect();
    assert_every_index_right(&tracker, &centres);
}

#[test]
fn a_missing_feature_and_a_spurious_blob_do_not_break_the_match() {
    let predicted = conrod([500.0, 380.0], START_PX_PER_M, 0.2);
    let truth = conrod([540.0, 350.0], START_PX_PER_M, 0.7);
    let mut shown: Vec<_> = truth.clone();
    shown.remove(4);
    shown.push([700.0, 600.0]);
    shown.push([truth[9][0] - 30.0, truth[9][1] + 5.0]);
    let predictions: Vec<_> = predicted.into_iter().map(Some).collect();
    let tracker = start(&shown, 10.0, &predictions, 4);
    for (i, f) in tracker.features().iter().enumerate() {
        if i == 4 {
            assert!(!f.valid, "{f:?}");
            assert!(distance(f.uv_px, truth[4]) < 10.0, "best guess {f:?}");
        } else {
            assert!(f.valid && distance(f.uv_px, truth[i]) < 0.2, "{i}: {f:?}");
        }
    }
}

#[test]
fn a_blob_next_to_a_prediction_makes_the_assignment_ambiguous() {
    let truth = conrod([500.0, 380.0], START_PX_PER_M, 0.3);
    let predictions: Vec<_> = truth.iter().copied().map(Some).collect();
    let mut detections = truth.clone();
    detections.push([truth[3][0] + 2.0, truth[3][1]]);
    let e =
        correspond(&detections, &predictions, &TrackerConfig::default()).expect_err("ambiguous");
    assert!(matches!(e, CorrespondenceError::Ambiguous { .. }), "{e}");
    let line = e.to_string();
    assert!(
        line.contains("second-best assignment") && !line.contains('\n'),
        "{line}"
    );
    // Farther away, the same extra blob is told apart.
    detections.pop();
    detections.push([truth[3][0] + 15.0, truth[3][1]]);
    let c = correspond(&detections, &predictions, &TrackerConfig::default()).expect("clear");
    assert_eq!(c.matches[3], Some(3));
}

#[test]
fn a_symmetric_pattern_under_an_open_rotation_range_is_ambiguous() {
    let square = [
        [400.0, 300.0],
        [500.0, 300.0],
        [500.0, 400.0],
        [400.0, 400.0],
    ];
    let predictions: Vec<_> = square.iter().copied().map(Some).collect();
    let open = TrackerConfig {
        max_rotation_deg: 180.0,
        ..TrackerConfig::default()
    };
    let e = correspond(&square, &predictions, &open).expect_err("four-fold symmetric");
    assert!(e.to_string().contains("another pattern pose"), "{e}");
    // The default range (the rough pose is good to 60 deg) resolves it.
    let c = correspond(&square, &predictions, &TrackerConfig::default()).expect("resolved");
    assert_eq!(c.matches, vec![Some(0), Some(1), Some(2), Some(3)]);
}

#[test]
fn too_few_blobs_and_a_wrong_model_are_reported() {
    let predictions: Vec<_> = conrod([500.0, 380.0], START_PX_PER_M, 0.0)
        .into_iter()
        .map(Some)
        .collect();
    let pixels = frame(&[], &sensor(2.0, 0.0), 5);
    let view = ImageView::new(W, H, &pixels).expect("view");
    let e = Tracker::initialise(&view, &TrackerConfig::default(), &predictions).expect_err("empty");
    assert_eq!(
        e,
        CorrespondenceError::TooFewDetections {
            detected: 0,
            needed: 4
        }
    );
    // A straight row of blobs is not the conrod.
    let row: Vec<[f64; 2]> = (0..10).map(|k| [300.0 + 40.0 * k as f64, 380.0]).collect();
    let e = correspond(&row, &predictions, &TrackerConfig::default()).expect_err("not the model");
    assert!(
        matches!(
            e,
            CorrespondenceError::ResidualTooLarge { .. }
                | CorrespondenceError::TooFewMatches { .. }
        ),
        "{e}"
    );
}

#[test]
fn an_explicit_correspondence_starts_tracking_without_a_model_pose() {
    let truth = conrod([520.0, 360.0], START_PX_PER_M, 2.0);
    let pixels = frame(&discs_at(&truth, 10.0), &sensor(2.0, 0.0), 6);
    let view = ImageView::new(W, H, &pixels).expect("view");
    // Clicked by hand: a few pixels off.
    let clicked: Vec<(usize, [f64; 2])> = truth
        .iter()
        .enumerate()
        .map(|(i, p)| (i, [p[0] + 3.0, p[1] - 2.0]))
        .collect();
    let tracker = Tracker::from_correspondence(&view, &TrackerConfig::default(), 10, &clicked)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_every_index_right(&tracker, &truth);
    let twice = [(1, truth[1]), (1, truth[2])];
    let e = Tracker::from_correspondence(&view, &TrackerConfig::default(), 10, &twice)
        .expect_err("dup");
    assert_eq!(e, CorrespondenceError::ExplicitDuplicate { model_index: 1 });
    let e = Tracker::from_correspondence(&view, &TrackerConfig::default(), 3, &clicked)
        .expect_err("range");
    assert!(
        matches!(e, CorrespondenceError::ExplicitIndexOutOfRange { .. }),
        "{e}"
    );
}

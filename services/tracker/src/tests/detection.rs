//! Detection and sub-pixel centroids on the textured table.

use rand::Rng;

use super::support::*;
use crate::detect::{Detection, detect};
use crate::image::ImageView;
use common::config::TrackerConfig;

/// Random discs on a grid (one per 128 px cell, so that they never touch),
/// with random sub-pixel centres and radii in `radius_px`.
fn scattered(seed: u64, radius_px: std::ops::Range<f64>) -> Vec<[f64; 3]> {
    let mut rng = rng(seed);
    let mut out = Vec::new();
    for row in 0..6 {
        for col in 0..8 {
            let r = rng.random_range(radius_px.clone());
            let u = 64.0 + 128.0 * col as f64 + rng.random_range(-20.0..20.0);
            let v = 64.0 + 128.0 * row as f64 + rng.random_range(-20.0..20.0);
            out.push([u, v, r]);
        }
    }
    out
}

/// Errors (px) of the detection nearest to each true centre; panics if a
/// disc is not detected.
fn errors(truth: &[[f64; 3]], noise: f64, blur: f64, seed: u64) -> Vec<f64> {
    let discs: Vec<_> = truth.iter().map(|t| disc([t[0], t[1]], t[2])).collect();
    let pixels = frame(&discs, &sensor(noise, blur), seed);
    let view = ImageView::new(W, H, &pixels).expect("view");
    let found = detect(&view, &TrackerConfig::default());
    assert_eq!(found.len(), truth.len(), "one detection per disc");
    truth
        .iter()
        .map(|t| nearest(&found, [t[0], t[1]]))
        .collect()
}

fn nearest(found: &[Detection], uv: [f64; 2]) -> f64 {
    found
        .iter()
        .map(|d| distance(d.uv_px, uv))
        .fold(f64::INFINITY, f64::min)
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

fn max(e: &[f64]) -> f64 {
    e.iter().copied().fold(0.0, f64::max)
}

#[test]
fn clean_disc_centroids_are_within_five_hundredths_of_a_pixel() {
    let truth = scattered(1, 4.0..34.0);
    let e = errors(&truth, 0.0, 0.0, 0);
    eprintln!("clean: max {:.4} px, rms {:.4} px", max(&e), rms(&e));
    assert!(max(&e) < 0.05, "max error {:.4} px", max(&e));
}

#[test]
fn noisy_disc_centroids_stay_below_three_tenths_rms() {
    let truth = scattered(2, 8.0..30.0);
    let e = errors(&truth, 2.0, 0.0, 2);
    eprintln!("sigma 2: max {:.4} px, rms {:.4} px", max(&e), rms(&e));
    assert!(rms(&e) < 0.3, "rms {:.4} px", rms(&e));
}

#[test]
fn blur_and_strong_noise_keep_the_centroids_sub_pixel() {
    let truth = scattered(3, 8.0..30.0);
    let e = errors(&truth, 3.0, 1.0, 3);
    eprintln!(
        "sigma 3, blur 1 px: max {:.4} px, rms {:.4} px",
        max(&e),
        rms(&e)
    );
    assert!(
        rms(&e) < 0.1 && max(&e) < 0.3,
        "rms {:.4}, max {:.4}",
        rms(&e),
        max(&e)
    );
}

#[test]
fn the_textured_table_alone_has_no_features() {
    let pixels = frame(&[], &sensor(3.0, 0.0), 4);
    let view = ImageView::new(W, H, &pixels).expect("view");
    assert_eq!(detect(&view, &TrackerConfig::default()), vec![]);
}

#[test]
fn close_views_are_detected_whole() {
    // The goal view: big discs cover ~3.5 % of the image.
    let points = conrod([512.0, 384.0], GOAL_PX_PER_M, 0.3);
    let pixels = frame(&discs_at(&points, 29.5), &sensor(2.0, 0.0), 5);
    let view = ImageView::new(W, H, &pixels).expect("view");
    let found = detect(&view, &TrackerConfig::default());
    assert_eq!(found.len(), 10);
    for p in &points {
        assert!(nearest(&found, *p) < 0.1, "{p:?}");
    }
}

#[test]
fn discs_cut_by_the_frame_edge_are_not_reported() {
    let discs = [
        disc([5.0, 300.0], 12.0),
        disc([500.0, 763.0], 12.0),
        disc([500.0, 300.0], 12.0),
    ];
    let pixels = frame(&discs, &sensor(1.0, 0.0), 6);
    let view = ImageView::new(W, H, &pixels).expect("view");
    let found = detect(&view, &TrackerConfig::default());
    assert_eq!(found.len(), 1);
    assert!(distance(found[0].uv_px, [500.0, 300.0]) < 0.1);
}

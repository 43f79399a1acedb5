//! First-frame detection over the whole image: a global threshold finds the
//! candidate blobs, then each is measured again by the same local adaptive
//! threshold and sub-pixel centroid the tracker uses, so that detections
//! and tracked positions agree to the same sub-pixel accuracy.

use common::config::TrackerConfig;

use crate::components::{Blob, Labeller};
use crate::image::ImageView;
use crate::measure::{Found, Rules, Scanner};
use crate::threshold::{Policy, histogram, level};

/// At most this many detections are kept (the brightest-contrast ones): the
/// correspondence is quadratic in their number.
pub const MAX_DETECTIONS: usize = 256;

/// A feature-like blob of the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Sub-pixel centroid, px.
    pub uv_px: [f64; 2],
    /// Coverage area, px^2.
    pub area_px: f64,
    /// Plateau minus local background, grey levels.
    pub contrast_grey: f64,
}

/// Every feature-like blob of `view` that is not cut by the frame edge, in
/// raster order of the centroids.
pub fn detect(view: &ImageView<'_>, config: &TrackerConfig) -> Vec<Detection> {
    let rules = Rules::from_config(config);
    let policy = Policy::from_config(config.threshold_policy.as_str(), config.threshold_k_sigma);
    let global = level(&histogram(view), policy, config.min_contrast_grey);
    let mut blobs = Vec::new();
    Labeller::default().label(view, view.full(), global, &mut blobs);
    // The global level is above the half-contrast one, so blobs look smaller
    // here than after the local measurement: filter loosely.
    blobs.retain(|b| {
        !b.touches_frame && b.area_px >= 0.25 * rules.min_area_px && b.area_px <= rules.max_area_px
    });
    blobs.sort_by(|a, b| b.area_px.total_cmp(&a.area_px));
    blobs.truncate(4 * MAX_DETECTIONS);

    let mut scanner = Scanner::default();
    let mut found = Vec::new();
    let mut out: Vec<Detection> = Vec::new();
    for blob in &blobs {
        let Some(d) = remeasure(view, config, &rules, &mut scanner, &mut found, blob) else {
            continue;
        };
        let radius = (d.area_px / std::f64::consts::PI).sqrt();
        let duplicate = out
            .iter()
            .any(|o| distance(o.uv_px, d.uv_px) < 0.5 * radius.max(1.0));
        if !duplicate {
            out.push(d);
        }
    }
    out.sort_by(|a, b| b.contrast_grey.total_cmp(&a.contrast_grey));
    out.truncate(MAX_DETECTIONS);
    out.sort_by(|a, b| {
        let row = a.uv_px[1].total_cmp(&b.uv_px[1]);
        row.then(a.uv_px[0].total_cmp(&b.uv_px[0]))
    });
    out
}

/// Local measurement around one globally found blob, in a window grown until
/// the blob is not cut by it.
fn remeasure(
    view: &ImageView<'_>,
    config: &TrackerConfig,
    rules: &Rules,
    scanner: &mut Scanner,
    found: &mut Vec<Found>,
    blob: &Blob,
) -> Option<Detection> {
    let extent = blob.bbox.width().max(blob.bbox.height()) as f64;
    let mut half = (config.window_margin * 0.5 * extent + config.centroid_rim_px + 2.0)
        .max(0.5 * config.min_window_px);
    for _ in 0..3 {
        let window = view.window(blob.centroid_uv_px, half)?;
        found.clear();
        scanner.scan(view, window, rules, found);
        let best = found
            .iter()
            .min_by(|a, b| {
                let da = distance(a.blob.centroid_uv_px, blob.centroid_uv_px);
                let db = distance(b.blob.centroid_uv_px, blob.centroid_uv_px);
                da.total_cmp(&db)
            })
            .copied()?;
        if best.blob.touches_frame {
            return None;
        }
        if best.blob.touches_window {
            half *= config.search_growth.max(1.5);
            continue;
        }
        let r = scanner.refine(view, &best, rules)?;
        return Some(Detection {
            uv_px: r.uv_px,
            area_px: r.area_px,
            contrast_grey: r.contrast_grey,
        });
    }
    None
}

pub(crate) fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

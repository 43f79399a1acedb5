//! Looking for features in their windows, and deciding which blob is whose.
//!
//! Every feature first lists the plausible blobs of its window (nearest to
//! its prediction first); then the pairings are granted in order of
//! distance, each blob to one feature only. So a feature whose own blob has
//! vanished cannot take its neighbour's blob from it, and a spurious blob
//! near a feature loses against the feature's own, nearer blob.

use crate::centroid::Refined;
use crate::detect::distance;
use crate::image::ImageView;
use crate::measure::{Found, Rules, Scanner};

/// At most this many blobs are offered per feature.
const OFFERS_PER_FEATURE: usize = 3;

/// Where and how to look for one feature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Request {
    pub feature: usize,
    pub centre_uv_px: [f64; 2],
    pub half_px: f64,
    /// Largest half-size a retry may grow to, and the growth factor.
    pub max_half_px: f64,
    pub growth: f64,
    /// Expected blob area and the allowed factor either way (`None`: any).
    pub area_px: Option<f64>,
    pub area_ratio: f64,
    /// Farthest a granted blob may be from the prediction (moved by the
    /// common motion), px; `None`: anywhere in the window.
    pub gate_px: Option<f64>,
}

/// A blob a feature could take.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Offer {
    feature: usize,
    found: Found,
    /// The window's prediction and gate.
    centre_uv_px: [f64; 2],
    gate_px: Option<f64>,
    distance_px: f64,
    /// Distance of the nearest other plausible blob of the same window
    /// (infinite if none): the ambiguity test of re-acquisition.
    next_px: f64,
}

/// What a feature got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Outcome {
    /// Fully in view and measured.
    Measured(Refined),
    /// Cut by the frame edge: followed, but its centroid is biased.
    Clipped { uv_px: [f64; 2] },
}

/// Reusable buffers of one frame's search.
#[derive(Debug, Default)]
pub(crate) struct Search {
    scanner: Scanner,
    found: Vec<Found>,
    offers: Vec<Offer>,
    /// Blobs granted this frame: binary centroid and radius, px.
    claimed: Vec<([f64; 2], f64)>,
    /// Features served by the current `settle`, and innovations (u, v).
    served: Vec<usize>,
    innovations: (Vec<f64>, Vec<f64>),
}

impl Search {
    pub fn begin_frame(&mut self) {
        self.claimed.clear();
        self.offers.clear();
    }

    /// Scans the request's window (once more, larger, when nothing is found
    /// or the nearest blob runs out of the window) and records its offers.
    pub fn look(&mut self, view: &ImageView<'_>, rules: &Rules, request: &Request) {
        let mut half = request.half_px;
        loop {
            self.found.clear();
            if let Some(window) = view.window(request.centre_uv_px, half) {
                self.scanner.scan(view, window, rules, &mut self.found);
            }
            let claimed = &self.claimed;
            self.found
                .retain(|f| plausible_area(request, f) && !is_claimed(claimed, f));
            let centre = request.centre_uv_px;
            self.found.sort_by(|a, b| {
                let da = distance(a.blob.centroid_uv_px, centre);
                da.total_cmp(&distance(b.blob.centroid_uv_px, centre))
            });
            let cut = self.found.first().is_none_or(|f| f.blob.touches_window);
            if !cut || half >= request.max_half_px {
                break;
            }
            let next = (half * request.growth).min(request.max_half_px);
            // A growth of 1 (allowed) must not retry the same window forever.
            if next <= half {
                break;
            }
            half = next;
        }
        // A blob cut by the window is not offered (its shape is unknown)
        // but still counts as a rival in the ambiguity test.
        let centre = request.centre_uv_px;
        let offered = self
            .found
            .iter()
            .enumerate()
            .filter(|(_, f)| !f.blob.touches_window);
        for (k, found) in offered.take(OFFERS_PER_FEATURE) {
            // The nearest other blob (the list is sorted by distance).
            let other = if k == 0 { 1 } else { 0 };
            let next_px = self
                .found
                .get(other)
                .map_or(f64::INFINITY, |n| distance(n.blob.centroid_uv_px, centre));
            self.offers.push(Offer {
                feature: request.feature,
                found: *found,
                centre_uv_px: centre,
                gate_px: request.gate_px,
                distance_px: distance(found.blob.centroid_uv_px, centre),
                next_px,
            });
        }
    }

    /// Re-ranks the offers by their distance from the prediction moved by
    /// the features' common innovation (the median, over the features, of
    /// nearest blob minus prediction). When the whole pattern moves
    /// differently from its predictions (the camera reverses), each
    /// prediction is off by about the same step, and a neighbour's blob
    /// that happens to lie near a shifted prediction must not win against
    /// the feature's own blob one common step away. Needs three features.
    pub fn apply_common_motion(&mut self) {
        let (du, dv) = &mut self.innovations;
        du.clear();
        dv.clear();
        for (k, o) in self.offers.iter().enumerate() {
            if is_first_of_feature(&self.offers, k) {
                du.push(o.found.blob.centroid_uv_px[0] - o.centre_uv_px[0]);
                dv.push(o.found.blob.centroid_uv_px[1] - o.centre_uv_px[1]);
            }
        }
        if du.len() < 3 {
            return;
        }
        let shift = [median(du), median(dv)];
        for o in &mut self.offers {
            let centre = [o.centre_uv_px[0] + shift[0], o.centre_uv_px[1] + shift[1]];
            o.distance_px = distance(o.found.blob.centroid_uv_px, centre);
        }
    }

    /// Grants the recorded offers, nearest first, one blob per feature and
    /// one feature per blob; `ambiguity_ratio` (re-acquisition) also requires
    /// the next blob of the window to be that many times farther. Calls
    /// `grant(feature, outcome)` for each feature served.
    pub fn settle(
        &mut self,
        view: &ImageView<'_>,
        rules: &Rules,
        ambiguity_ratio: Option<f64>,
        mut grant: impl FnMut(usize, Outcome),
    ) {
        self.offers
            .sort_by(|a, b| a.distance_px.total_cmp(&b.distance_px));
        self.served.clear();
        for k in 0..self.offers.len() {
            let offer = self.offers[k];
            let beyond_gate = offer.gate_px.is_some_and(|g| offer.distance_px > g);
            if beyond_gate
                || self.served.contains(&offer.feature)
                || is_claimed(&self.claimed, &offer.found)
            {
                continue;
            }
            if let Some(ratio) = ambiguity_ratio {
                let first = offer.distance_px.max(1.0);
                // The first offer of a window decides; a later one is the
                // "next" of an earlier one and would be ambiguous anyway.
                if offer.next_px < ratio * first || !is_first_of_feature(&self.offers, k) {
                    continue;
                }
            }
            let outcome = if offer.found.blob.touches_frame {
                Outcome::Clipped {
                    uv_px: offer.found.blob.centroid_uv_px,
                }
            } else {
                match self.scanner.refine(view, &offer.found, rules) {
                    Some(r) => Outcome::Measured(r),
                    None => continue,
                }
            };
            let blob = &offer.found.blob;
            self.claimed.push((blob.centroid_uv_px, blob.radius_px()));
            self.served.push(offer.feature);
            grant(offer.feature, outcome);
        }
        self.offers.clear();
    }
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

fn is_first_of_feature(offers: &[Offer], k: usize) -> bool {
    let feature = offers[k].feature;
    offers[..k].iter().all(|o| o.feature != feature)
}

/// A blob is the one already granted when their centroids (each cut at its
/// own window's level) nearly coincide.
fn is_claimed(claimed: &[([f64; 2], f64)], found: &Found) -> bool {
    let c = found.blob.centroid_uv_px;
    let r = found.blob.radius_px();
    claimed
        .iter()
        .any(|&(uv, radius)| distance(uv, c) < (0.5 * radius.min(r)).max(1.0))
}

/// Area consistent with the feature's last one. A blob cut by the window or
/// the frame may only be smaller.
fn plausible_area(request: &Request, found: &Found) -> bool {
    let Some(expected) = request.area_px else {
        return true;
    };
    let area = found.blob.area_px;
    let cut = found.blob.touches_frame || found.blob.touches_window;
    area <= expected * request.area_ratio && (cut || area >= expected / request.area_ratio)
}

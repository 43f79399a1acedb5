//! Sub-pixel centroid of one blob: coverage-weighted over a locally modelled
//! table background.
//!
//! The camera blends a disc into the table as I = b + c (F - b), c the
//! pixel's coverage, b the table, F the disc's grey. With b fitted on a ring
//! around the blob and F the blob's plateau, w = (I - b) / (F - b) recovers c,
//! so anti-aliased edge pixels count exactly as much disc as they hold and
//! the weighted mean is the disc's area centroid. Plain intensity weighting
//! would be pulled towards the darker side of a textured table (where the
//! disc has more contrast); a constant background would be pulled towards
//! the brighter side.
//!
//! Pixels well inside the half-contrast edge are wholly covered:
//! they count with weight 1 and are summed per row in closed form, unread.
//! Only the edge band, the ring and a core sample (for F) are read, so the
//! cost grows with the blob's perimeter, and the interior adds no noise.

use crate::background::{Background, Sample};
use crate::components::Blob;
use crate::image::ImageView;
use crate::threshold::quantile;

/// The refined measurement of one blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Refined {
    pub uv_px: [f64; 2],
    /// Sum of coverages: the blob's area, px^2.
    pub area_px: f64,
    /// Plateau minus background at the centroid, grey levels.
    pub contrast_grey: f64,
    /// Mean width of the 20-80 % coverage band along the edge, px.
    pub edge_width_px: f64,
}

/// Reusable buffers.
#[derive(Debug, Default)]
pub(crate) struct Refiner {
    ring: Vec<Sample>,
    band: Vec<Sample>,
}

/// Pixel count and coordinate sums (relative to the binary centroid) of
/// the wholly covered interior.
#[derive(Debug, Clone, Copy, Default)]
struct Interior {
    n: f64,
    su: f64,
    sv: f64,
}

impl Refiner {
    /// `level`: the threshold the blob was cut at (brighter ring pixels
    /// belong to other blobs); `rim_px`: band beyond (and inside) the edge.
    pub fn refine(
        &mut self,
        view: &ImageView<'_>,
        blob: &Blob,
        level: u8,
        rim_px: f64,
    ) -> Option<Refined> {
        let shape = Shape::of(blob, rim_px)?;
        let (interior, core, core_count) = self.gather(view, blob, &shape, level);
        let background = Background::fit(&self.ring, shape.perimeter_px)?;
        let plateau = if core_count > 0 {
            quantile(&core, 0.5)
        } else {
            self.band
                .iter()
                .map(|s| f64::from(s.grey))
                .fold(0.0, f64::max)
        };
        let (mut sw, mut su, mut sv, mut band) = (interior.n, interior.su, interior.sv, 0.0);
        for s in &self.band {
            let (du, dv) = (f64::from(s.du), f64::from(s.dv));
            let b = background.at(du, dv, f64::from(s.s));
            let w = (f64::from(s.grey) - b) / (plateau - b).max(1.0);
            sw += w;
            su += w * du;
            sv += w * dv;
            if w > 0.2 && w < 0.8 {
                band += 1.0;
            }
        }
        // Also false for NaN.
        if sw.partial_cmp(&(0.5 * blob.area_px)) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let (mu, mv) = (su / sw, sv / sw);
        let [cu, cv] = blob.centroid_uv_px;
        Some(Refined {
            uv_px: [cu + mu, cv + mv],
            area_px: sw,
            contrast_grey: plateau - background.plane_at(mu, mv),
            edge_width_px: band / shape.perimeter_px,
        })
    }

    /// Row by row: the ring and the edge band into their sample lists, the
    /// interior into closed-form sums, the core into a histogram.
    fn gather(
        &mut self,
        view: &ImageView<'_>,
        blob: &Blob,
        shape: &Shape,
        level: u8,
    ) -> (Interior, [u32; 256], u32) {
        self.ring.clear();
        self.band.clear();
        let mut interior = Interior::default();
        let mut core = [0u32; 256];
        let mut core_count = 0;
        let [cu, cv] = blob.centroid_uv_px;
        let (w, h) = (view.width_px(), view.height_px());
        let reach_v = shape.ring1 * shape.half_extent_v;
        let y0 = (cv - reach_v).ceil().max(0.0) as usize;
        let y1 = ((cv + reach_v).floor() + 1.0).clamp(0.0, h as f64) as usize;
        for y in y0..y1 {
            let dv = y as f64 - cv;
            let row = view.row(y, 0, w);
            let span = |s: f64| shape.columns(dv, s, cu, w);
            let (outer, hole) = (span(shape.ring1), span(shape.ring0));
            let (inner, whole, centre) = (span(shape.inner), span(shape.interior), span(0.5));
            let push = |list: &mut Vec<Sample>, x: usize, grey: u8| {
                let du = x as f64 - cu;
                list.push(Sample {
                    du: du as f32,
                    dv: dv as f32,
                    s: shape.normalised_radius2(du, dv).sqrt() as f32,
                    grey: f32::from(grey),
                });
            };
            for part in around(outer, hole) {
                for (x, &p) in row.iter().enumerate().take(part.end).skip(part.start) {
                    if p < level {
                        push(&mut self.ring, x, p);
                    }
                }
            }
            for part in around(inner, whole) {
                for (x, &p) in row.iter().enumerate().take(part.end).skip(part.start) {
                    push(&mut self.band, x, p);
                }
            }
            if whole.1 > whole.0 {
                let (a, b) = (whole.0 as f64, whole.1 as f64 - 1.0);
                let n = b - a + 1.0;
                interior.n += n;
                interior.su += n * (0.5 * (a + b) - cu);
                interior.sv += n * dv;
            }
            for &p in &row[centre.0..centre.1] {
                core[usize::from(p)] += 1;
                core_count += 1;
            }
        }
        (interior, core, core_count)
    }
}

/// The columns of `outer` that are not in `hole` (both [x0, x1) spans of
/// one row, `hole` inside `outer` or empty): a left and a right part.
fn around(outer: (usize, usize), hole: (usize, usize)) -> [std::ops::Range<usize>; 2] {
    let (a, b) = outer;
    [a..hole.0.clamp(a, b), hole.1.clamp(a, b)..b]
}

/// The blob's second-moment ellipse, scaled so that s = 1 on its edge
/// (a uniform disc of radius r has variance r^2 / 4 along every axis).
#[derive(Debug, Clone, Copy)]
struct Shape {
    /// Inverse covariance / 4: s^2 = d^T inv d.
    inv: [f64; 3],
    /// s bounds: wholly covered interior, weighted region, background ring.
    interior: f64,
    inner: f64,
    ring0: f64,
    ring1: f64,
    /// Half extent of the s = 1 ellipse along v, px.
    half_extent_v: f64,
    perimeter_px: f64,
}

/// Width of the background ring, px: close to the edge (texture curvature
/// matters farther out), wide enough for a few hundred pixels.
const RING_PX: f64 = 4.0;

impl Shape {
    fn of(blob: &Blob, rim_px: f64) -> Option<Shape> {
        let [a, b, c] = blob.covariance_px2;
        let det = a * c - b * b;
        if det.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let (l1, l2) = blob.principal_variances_px2();
        let (major, minor) = (2.0 * l1.sqrt(), 2.0 * l2.sqrt());
        // Ramanujan's ellipse perimeter.
        let perimeter_px = std::f64::consts::PI
            * (3.0 * (major + minor) - ((3.0 * major + minor) * (major + 3.0 * minor)).sqrt());
        Some(Shape {
            inv: [c / det / 4.0, -b / det / 4.0, a / det / 4.0],
            // Coverage is 1 from here in: beyond anti-aliasing (0.7 px) and,
            // to within 7 %, a blur of 1 px (the shortfall is symmetric
            // about the disc, so it does not move the centroid).
            interior: 1.0 - (rim_px - 1.0).max(1.0) / minor,
            inner: 1.0 + rim_px / minor,
            ring0: 1.0 + (rim_px + 0.5) / minor,
            ring1: 1.0 + (rim_px + 0.5 + RING_PX) / minor,
            // Extent of d^T inv d <= 1 along v: sqrt((inv^-1)_vv) = 2 sqrt(c).
            half_extent_v: 2.0 * c.sqrt(),
            perimeter_px,
        })
    }

    fn normalised_radius2(&self, du: f64, dv: f64) -> f64 {
        let [p, q, r] = self.inv;
        p * du * du + 2.0 * q * du * dv + r * dv * dv
    }

    /// Columns [x0, x1) of row offset `dv` with s <= `s_max`, inside [0, w).
    fn columns(&self, dv: f64, s_max: f64, cu: f64, w: usize) -> (usize, usize) {
        let [p, q, r] = self.inv;
        // p du^2 + 2 q dv du + (r dv^2 - s^2) <= 0.
        if s_max <= 0.0 {
            return (0, 0);
        }
        let disc = q * q * dv * dv - p * (r * dv * dv - s_max * s_max);
        if disc < 0.0 {
            return (0, 0);
        }
        let root = disc.sqrt();
        let lo = cu + (-q * dv - root) / p;
        let hi = cu + (-q * dv + root) / p;
        let x0 = lo.ceil().clamp(0.0, w as f64) as usize;
        let x1 = (hi.floor() + 1.0).clamp(0.0, w as f64) as usize;
        (x0, x1.max(x0))
    }
}

//! Anti-aliased drawing of a disc: the fraction of each pixel's area whose
//! viewing rays hit the disc, blended over the background.
//!
//! Coverage is computed on the disc's own plane, so it is exact perspective:
//! each sub-sample ray is intersected with the plane and tested against the
//! radius. The intensity centroid of the drawn blob is therefore the
//! centroid of the disc's true perspective image: an ellipse whose centre is
//! offset from the projected disc centre by about f R^2 sin(2 tilt) / (2 Z^2)
//! px (tilt between the disc normal and the optical axis). For 4 mm discs
//! that is 0.18 px at 0.2 m and 30 deg, 0.03 px at 0.5 m: a real camera's
//! blob centroids carry the same bias.

use nalgebra::Vector3;

use super::disc::{DiscView, PixelBox};
use super::rays::PixelRays;

/// A disc pixel is hidden by a solid whose depth there is nearer than the
/// disc's by more than this, m: a disc lying on a face (a distractor, a
/// feature on the object's body) is never hidden by its own face, while a
/// millimetre of hidden disc behind an edge is a fraction of a pixel at the
/// working distances.
pub(crate) const OCCLUSION_TOLERANCE_M: f64 = 1e-3;

/// The image being drawn: grey levels (row-major, `width` px per row) and
/// the depth of the nearest solid per pixel (`None`: no solids).
pub(crate) struct Canvas<'a> {
    pub(crate) radiance: &'a mut [f32],
    pub(crate) width: usize,
    pub(crate) solid_depth_m: Option<&'a [f32]>,
}

/// Reusable per-frame memory: two rows of pixel-corner hits.
#[derive(Debug, Clone)]
pub(crate) struct CoverageScratch {
    upper: Vec<Vector3<f64>>,
    lower: Vec<Vector3<f64>>,
    /// Sub-sample offsets from a pixel centre along one axis, px.
    offsets_px: Vec<f64>,
}

impl CoverageScratch {
    /// For images up to `width` px wide, `supersampling` sub-samples per axis.
    pub(crate) fn new(width: usize, supersampling: usize) -> Self {
        let n = supersampling.max(1);
        CoverageScratch {
            upper: vec![Vector3::zeros(); width + 1],
            lower: vec![Vector3::zeros(); width + 1],
            offsets_px: (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect(),
        }
    }
}

/// Blends `disc_grey` over the canvas with each pixel's coverage inside
/// `pixels`, except where a solid is nearer than the disc along the pixel's
/// centre ray; returns whether any pixel was touched.
///
/// A pixel's corners are intersected with the disc's plane first (shared
/// between neighbours). The image of the pixel on the plane is the convex
/// quadrilateral of those four points, so if all four lie within R the pixel
/// is fully covered, and if the quadrilateral's bounding circle lies outside
/// R it is empty; only pixels on the rim are super-sampled.
pub(crate) fn draw_disc(
    disc: &DiscView,
    rays: &PixelRays,
    pixels: &PixelBox,
    disc_grey: f32,
    canvas: &mut Canvas<'_>,
    scratch: &mut CoverageScratch,
) -> bool {
    let r_m = disc.radius_m();
    let corners = pixels.col_max - pixels.col_min + 2;
    let corner_hit = |col: usize, v_px: f64| {
        let ray = rays.camera_ray(col as f64 - 0.5, v_px);
        disc.offset_on_plane(&ray)
            .unwrap_or(Vector3::repeat(f64::INFINITY))
    };
    let fill_corners = |row: &mut [Vector3<f64>], v_px: f64| {
        for (k, hit) in row.iter_mut().take(corners).enumerate() {
            *hit = corner_hit(pixels.col_min + k, v_px);
        }
    };
    let CoverageScratch {
        upper,
        lower,
        offsets_px,
    } = scratch;
    fill_corners(upper, pixels.row_min as f64 - 0.5);
    let sub_weight = 1.0 / (offsets_px.len() * offsets_px.len()) as f32;
    let mut touched = false;
    for row in pixels.row_min..=pixels.row_max {
        fill_corners(lower, row as f64 + 0.5);
        let first = row * canvas.width + pixels.col_min;
        let line = &mut canvas.radiance[first..=row * canvas.width + pixels.col_max];
        for (k, pixel) in line.iter_mut().enumerate() {
            let col = pixels.col_min + k;
            if let Some(depth) = canvas.solid_depth_m {
                let solid_m = f64::from(depth[first + k]);
                let ray = rays.camera_ray(col as f64, row as f64);
                if solid_m.is_finite() && disc.depth_along(&ray) > solid_m + OCCLUSION_TOLERANCE_M {
                    continue;
                }
            }
            let quad = [upper[k], upper[k + 1], lower[k], lower[k + 1]];
            let coverage = match classify(&quad, r_m) {
                Class::Inside => 1.0,
                Class::Outside => continue,
                Class::Rim => {
                    let mut hits = 0u32;
                    for dv in offsets_px.iter() {
                        for du in offsets_px.iter() {
                            let ray = rays.camera_ray(col as f64 + du, row as f64 + dv);
                            hits += u32::from(disc.contains_ray(&ray));
                        }
                    }
                    if hits == 0 {
                        continue;
                    }
                    hits as f32 * sub_weight
                }
            };
            *pixel += coverage * (disc_grey - *pixel);
            touched = true;
        }
        std::mem::swap(upper, lower);
    }
    touched
}

enum Class {
    Inside,
    Outside,
    Rim,
}

/// Coverage class of a pixel from its corners on the disc plane (offsets
/// from the centre; infinite where a corner ray misses the plane).
#[inline]
fn classify(quad: &[Vector3<f64>; 4], r_m: f64) -> Class {
    let r2 = r_m * r_m;
    if quad.iter().all(|p| p.norm_squared() <= r2) {
        return Class::Inside;
    }
    // Rays hitting the plane ahead form a convex set of directions: a pixel
    // whose corners all miss it misses it everywhere.
    let missing = quad.iter().filter(|p| !p.x.is_finite()).count();
    match missing {
        0 => {}
        4 => return Class::Outside,
        _ => return Class::Rim,
    }
    let mid = (quad[0] + quad[1] + quad[2] + quad[3]) * 0.25;
    let spread2 = quad
        .iter()
        .map(|p| (p - mid).norm_squared())
        .fold(0.0, f64::max);
    let reach = r_m + spread2.sqrt();
    if mid.norm_squared() > reach * reach {
        Class::Outside
    } else {
        Class::Rim
    }
}

//! Opaque boxes in the image: flat per-face Lambert shading and a per-pixel
//! depth buffer, so that the nearest surface along each pixel's centre ray
//! wins and the features behind a box are hidden.
//!
//! A box is convex, so the first surface a ray meets on it is one of its
//! front faces (outward normal toward the camera), and its front faces do
//! not overlap in the image. Each front face is rasterised in the pixel box
//! of its projected corners: per pixel, the ray's hit with the face's plane
//! (its depth is a ratio of two functions affine in (u, v), one division)
//! and the hit's two in-face coordinates. The table plane hides the parts of
//! a box below it. Edges are not anti-aliased: the cost stays one ray per
//! pixel, and a feature cut by an edge is one the tracker should drop, not
//! measure.

use common::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Point3, Vector3};

use super::disc::{PixelBox, index_range};
use super::rays::{AffineScalar, PixelRays};
use super::scene::SolidBox;
use super::table::MAX_TABLE_DEPTH_M;

/// Direction toward the light in the base frame (unnormalised): from above,
/// a little toward -x and +y, so the four side faces of an axis-aligned box
/// get four different greys.
pub const LIGHT_TOWARD_B: [f64; 3] = [-0.3, 0.45, 1.0];
/// Fraction of a face's grey it keeps facing away from the light.
pub const AMBIENT_FRACTION: f64 = 0.35;
/// Face corners nearer than this to the camera plane make the face's pixel
/// box the whole image (its projection is unbounded), m.
const MIN_CORNER_DEPTH_M: f64 = 1e-3;
/// |n . d| below this (ray along the face's plane) is no hit.
const MIN_RAY_COS: f64 = 1e-12;

/// One front face in camera coordinates.
#[derive(Debug, Clone, Copy)]
struct FaceView {
    /// n . p = offset_m (n outward, offset < 0: the camera is outside).
    normal_c: Vector3<f64>,
    offset_m: f64,
    /// In-face unit axes, the centre's coordinate along each, half sizes.
    axes_c: [Vector3<f64>; 2],
    centre_along_m: [f64; 2],
    half_m: [f64; 2],
    grey: f32,
    pixels: PixelBox,
    /// Every corner above the table plane: the table cannot hide it.
    above_table: bool,
}

impl FaceView {
    /// Depth of the face along the camera-frame ray `ray` (z = 1), if the
    /// ray hits the face.
    #[inline]
    fn depth_along(&self, ray: &Vector3<f64>) -> Option<f64> {
        let along = self.normal_c.dot(ray);
        if along > -MIN_RAY_COS {
            return None;
        }
        let t = self.offset_m / along;
        let inside = |k: usize| {
            (t * self.axes_c[k].dot(ray) - self.centre_along_m[k]).abs() <= self.half_m[k]
        };
        (inside(0) && inside(1)).then_some(t)
    }
}

/// The table plane in camera coordinates: n . p = offset_m.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TablePlane {
    pub(crate) normal_c: Vector3<f64>,
    pub(crate) offset_m: f64,
}

/// This frame's front faces and the depth buffer they leave.
#[derive(Debug, Clone)]
pub(crate) struct Solids {
    faces: Vec<FaceView>,
    /// Depth (optical-axis distance, m) of the solid each pixel's centre ray
    /// meets first; infinite where it meets none.
    depth_m: Vec<f32>,
    width: usize,
    height: usize,
}

impl Solids {
    pub(crate) fn new(width: usize, height: usize) -> Self {
        Solids {
            faces: Vec::new(),
            depth_m: vec![f32::INFINITY; width * height],
            width,
            height,
        }
    }

    pub(crate) fn begin_frame(&mut self) {
        self.faces.clear();
    }

    /// No solid in this frame.
    pub(crate) fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    /// The depth buffer of the last [`Solids::draw`].
    pub(crate) fn depth_m(&self) -> &[f32] {
        &self.depth_m
    }

    /// Adds the front faces of `solid` placed by `c_t_box` (box in the
    /// camera frame) and `b_r_box` (its rotation in the base frame, for the
    /// shading).
    pub(crate) fn add(
        &mut self,
        solid: &SolidBox,
        c_t_box: &Isometry3<f64>,
        b_t_box: &Isometry3<f64>,
        camera: &CameraIntrinsics,
        table_height_m: f64,
    ) {
        let b_t_c = b_t_box * c_t_box.inverse();
        let c_axes = c_t_box.rotation.to_rotation_matrix();
        let b_axes = b_t_box.rotation.to_rotation_matrix();
        let centre = c_t_box.translation.vector;
        let h = solid.half_extents_m;
        for axis in 0..3 {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for sign in [1.0, -1.0] {
                let normal_c = sign * c_axes.matrix().column(axis).into_owned();
                let face_centre = centre + normal_c * h[axis];
                let offset_m = normal_c.dot(&face_centre);
                if offset_m >= 0.0 {
                    continue;
                }
                let axes_c = [
                    c_axes.matrix().column(u).into_owned(),
                    c_axes.matrix().column(v).into_owned(),
                ];
                let half_m = [h[u], h[v]];
                let corners = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)].map(|(s, t)| {
                    face_centre + s * half_m[0] * axes_c[0] + t * half_m[1] * axes_c[1]
                });
                let Some(pixels) = self.pixel_box(&corners, camera) else {
                    continue;
                };
                let normal_b = sign * b_axes.matrix().column(axis).into_owned();
                let above_table = corners
                    .iter()
                    .all(|c| (b_t_c * Point3::from(*c)).z > table_height_m);
                self.faces.push(FaceView {
                    above_table,
                    normal_c,
                    offset_m,
                    axes_c,
                    centre_along_m: [axes_c[0].dot(&face_centre), axes_c[1].dot(&face_centre)],
                    half_m,
                    grey: shade(solid.grey, &normal_b),
                    pixels,
                });
            }
        }
    }

    /// Pixels the face with these camera-frame corners may cover; the whole
    /// image when a corner is at or behind the camera plane.
    fn pixel_box(
        &self,
        corners: &[Vector3<f64>; 4],
        camera: &CameraIntrinsics,
    ) -> Option<PixelBox> {
        let whole = PixelBox {
            col_min: 0,
            col_max: self.width - 1,
            row_min: 0,
            row_max: self.height - 1,
        };
        if corners.iter().any(|c| c.z < MIN_CORNER_DEPTH_M) {
            return Some(whole);
        }
        let (mut u_lo, mut u_hi, mut v_lo, mut v_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for c in corners {
            let [u, v] = camera.project(&Point3::from(*c))?;
            (u_lo, u_hi, v_lo, v_hi) = (u_lo.min(u), u_hi.max(u), v_lo.min(v), v_hi.max(v));
        }
        let cols = index_range(u_lo, u_hi, self.width)?;
        let rows = index_range(v_lo, v_hi, self.height)?;
        Some(PixelBox {
            col_min: cols.0,
            col_max: cols.1,
            row_min: rows.0,
            row_max: rows.1,
        })
    }

    /// Rasterises the faces over `radiance` (row-major) with the depth
    /// test; the `table` plane hides what lies beyond it. Returns the
    /// number of pixels a solid covers.
    pub(crate) fn draw(
        &mut self,
        rays: &PixelRays,
        table: &TablePlane,
        radiance: &mut [f32],
    ) -> usize {
        self.depth_m.fill(f32::INFINITY);
        let table_along = rays.dot(&table.normal_c);
        let mut covered = 0;
        for face in &self.faces {
            let along = rays.dot(&face.normal_c);
            let s = [rays.dot(&face.axes_c[0]), rays.dot(&face.axes_c[1])];
            let p = face.pixels;
            for row in p.row_min..=p.row_max {
                let v = row as f64;
                // Along the row everything is affine in u: (value at u = 0, slope).
                let line = |f: &AffineScalar| (f.at_origin + v * f.per_v, f.per_u);
                let (n, t_r) = (line(&along), line(&table_along));
                // |t s_k - c_k| <= h_k with t = offset / n and n < 0 is
                // |offset s_k - c_k n| <= -h_k n: four half-lines in u, so
                // the face's pixels on this row are one interval.
                let mut span = Span::new(p.col_min as f64, p.col_max as f64);
                span.keep(n.0 + MIN_RAY_COS, n.1);
                for ((axis, c), h) in s.iter().zip(face.centre_along_m).zip(face.half_m) {
                    let (s0, s1) = line(axis);
                    let g = (face.offset_m * s0 - c * n.0, face.offset_m * s1 - c * n.1);
                    span.keep(g.0 + h * n.0, g.1 + h * n.1);
                    span.keep(-g.0 + h * n.0, -g.1 + h * n.1);
                }
                let Some((first, last)) = span.columns() else {
                    continue;
                };
                let base = row * self.width;
                for col in first..=last {
                    let u = col as f64;
                    let n_u = n.0 + n.1 * u;
                    let t = face.offset_m / n_u;
                    let behind_table = !face.above_table && {
                        let t_table = table.offset_m / (t_r.0 + t_r.1 * u);
                        t_table > 0.0 && t_table <= MAX_TABLE_DEPTH_M && t_table < t
                    };
                    let depth = &mut self.depth_m[base + col];
                    if n_u < 0.0 && !behind_table && (t as f32) < *depth {
                        covered += usize::from(depth.is_infinite());
                        *depth = t as f32;
                        radiance[base + col] = face.grey;
                    }
                }
            }
        }
        covered
    }

    /// Depth of the nearest solid along the camera-frame ray `ray` (z = 1),
    /// exact (not the pixel grid); infinite if it meets none.
    pub(crate) fn nearest_along(&self, ray: &Vector3<f64>) -> f64 {
        self.faces
            .iter()
            .filter_map(|f| f.depth_along(ray))
            .fold(f64::INFINITY, f64::min)
    }
}

/// An interval of u cut down by constraints f0 + f1 u <= 0.
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    fn new(lo: f64, hi: f64) -> Self {
        Span { lo, hi }
    }

    #[inline]
    fn keep(&mut self, f0: f64, f1: f64) {
        if f1 > 0.0 {
            self.hi = self.hi.min(-f0 / f1);
        } else if f1 < 0.0 {
            self.lo = self.lo.max(-f0 / f1);
        } else if f0 > 0.0 || f0.is_nan() {
            self.hi = f64::NEG_INFINITY;
        }
    }

    /// The pixel columns whose centres lie in the interval.
    fn columns(&self) -> Option<(usize, usize)> {
        let (lo, hi) = (self.lo.ceil(), self.hi.floor());
        (lo <= hi).then_some((lo as usize, hi as usize))
    }
}

/// Lambert with an ambient floor, for a face whose normal makes cosine
/// `cos_light` with the light.
fn lambert(cos_light: f64) -> f64 {
    AMBIENT_FRACTION + (1.0 - AMBIENT_FRACTION) * cos_light.max(0.0)
}

/// The grey of a face with outward normal `normal_b` (base frame):
/// `grey_up` scaled so that a face facing straight up has exactly `grey_up`.
pub(crate) fn shade(grey_up: f64, normal_b: &Vector3<f64>) -> f32 {
    let light = Vector3::from(LIGHT_TOWARD_B).normalize();
    (grey_up * lambert(normal_b.dot(&light)) / lambert(light.z)).clamp(0.0, 255.0) as f32
}

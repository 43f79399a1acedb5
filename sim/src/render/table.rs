//! The table top z = table_height_m (base frame): the background of every
//! image.
//!
//! The grey of a pixel is the texture where its centre ray meets the table.
//! That is evaluated exactly on a grid of nodes every NODE_SPACING_PX pixels
//! and bilinearly in between. The texture is filtered (mip-mapped) for that
//! node spacing, so the table seen through the pinhole is smooth at the node
//! scale: with the default 8 cm cells the finest octave (1 cm) spans 20 px or
//! more at the scenario's distances and stays unfiltered, the in-between
//! error is a few hundredths of a grey level (tested), and one exact lookup
//! per 16 px makes the background a small part of the frame time (it was
//! three quarters of it per pixel). Cells touching a node whose ray misses
//! the table (the horizon) are evaluated exactly per pixel.

use nalgebra::Vector3;

use super::rays::AffineRays;
use super::texture::TableTexture;

/// Rays meeting the table deeper than this (along the optical axis) count as
/// missing it: near the horizon one pixel spans metres of table.
pub(crate) const MAX_TABLE_DEPTH_M: f64 = 20.0;
/// Spacing of the exactly evaluated nodes, px.
pub(crate) const NODE_SPACING_PX: usize = 4;

/// This frame's pixel rays in the base frame and the optical centre.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TableView {
    pub(crate) rays: AffineRays,
    pub(crate) camera_b_m: Vector3<f64>,
}

/// The textured table plane, the grey above its horizon, and the node grid.
#[derive(Debug, Clone)]
pub(crate) struct Table {
    height_m: f64,
    texture: TableTexture,
    outside_grey: f32,
    width: usize,
    nodes_u: usize,
    /// Exact grey at the nodes, row-major; NaN where the ray misses the table.
    nodes: Vec<f32>,
    /// Two node rows interpolated along u to every pixel column.
    top: Vec<f32>,
    bottom: Vec<f32>,
}

impl Table {
    pub(crate) fn new(
        height_m: f64,
        texture: TableTexture,
        outside_grey: f32,
        width: usize,
        height: usize,
    ) -> Self {
        // One node beyond the last full cell, so every pixel row has two.
        let nodes_along = |len: usize| len.div_ceil(NODE_SPACING_PX) + 1;
        let (nodes_u, nodes_v) = (nodes_along(width), nodes_along(height));
        Table {
            height_m,
            texture,
            outside_grey,
            width,
            nodes_u,
            nodes: vec![0.0; nodes_u * nodes_v],
            top: vec![0.0; width],
            bottom: vec![0.0; width],
        }
    }

    /// Grey seen along the ray through image point (u, v) px, `None` if the
    /// ray misses the table, for samples `spacing_px` apart (the texture is
    /// filtered to the larger of their two spacings on the table). The
    /// camera-frame ray has z = 1, so the ray parameter of the hit is its
    /// depth.
    #[inline]
    fn grey_through(&self, view: &TableView, u_px: f64, v_px: f64, spacing_px: f64) -> Option<f32> {
        let rays = &view.rays;
        let d = rays.origin + u_px * rays.per_u + v_px * rays.per_v;
        let depth_m = (self.height_m - view.camera_b_m.z) / d.z;
        (depth_m > 0.0 && depth_m <= MAX_TABLE_DEPTH_M).then(|| {
            let hit = view.camera_b_m + depth_m * d;
            // d(hit)/du = depth (per_u - d per_u.z / d.z), likewise for v.
            let along_u = depth_m * (rays.per_u - d * (rays.per_u.z / d.z));
            let along_v = depth_m * (rays.per_v - d * (rays.per_v.z / d.z));
            let spacing_m = spacing_px * along_u.norm_squared().max(along_v.norm_squared()).sqrt();
            self.texture.grey_at(hit.x, hit.y, spacing_m)
        })
    }

    /// Writes the background of every pixel of `radiance` (row-major);
    /// returns the number of pixels whose ray misses the table.
    pub(crate) fn fill(&mut self, view: &TableView, radiance: &mut [f32]) -> usize {
        let g = NODE_SPACING_PX;
        let nodes_u = self.nodes_u;
        let mut nodes = std::mem::take(&mut self.nodes);
        for (j, node_row) in nodes.chunks_exact_mut(nodes_u).enumerate() {
            for (i, node) in node_row.iter_mut().enumerate() {
                *node = self
                    .grey_through(view, (i * g) as f64, (j * g) as f64, g as f64)
                    .unwrap_or(f32::NAN);
            }
        }
        self.nodes = nodes;
        let mut missed = 0;
        let step = 1.0 / g as f32;
        for (cell_row, rows) in radiance.chunks_mut(g * self.width).enumerate() {
            let upper = &self.nodes[cell_row * nodes_u..(cell_row + 1) * nodes_u];
            let lower = &self.nodes[(cell_row + 1) * nodes_u..(cell_row + 2) * nodes_u];
            interpolate_nodes(upper, &mut self.top);
            interpolate_nodes(lower, &mut self.bottom);
            for (k, line) in rows.chunks_exact_mut(self.width).enumerate() {
                let f = k as f32 * step;
                for ((out, a), b) in line.iter_mut().zip(&self.top).zip(&self.bottom) {
                    *out = a + f * (b - a);
                }
            }
            for cell in 0..nodes_u - 1 {
                let corners = [upper[cell], upper[cell + 1], lower[cell], lower[cell + 1]];
                if corners.iter().all(|c| c.is_finite()) {
                    continue;
                }
                let row0 = cell_row * g;
                let cols = cell * g..((cell + 1) * g).min(self.width);
                for (k, line) in rows.chunks_exact_mut(self.width).enumerate() {
                    for col in cols.clone() {
                        let grey = self.grey_through(view, col as f64, (row0 + k) as f64, g as f64);
                        missed += usize::from(grey.is_none());
                        line[col] = grey.unwrap_or(self.outside_grey);
                    }
                }
            }
        }
        missed
    }

    /// Every pixel evaluated exactly, the texture filtered for samples
    /// `spacing_px` apart: the reference of the node grid.
    #[cfg(test)]
    pub(crate) fn fill_exact(&self, view: &TableView, spacing_px: f64, radiance: &mut [f32]) {
        for (index, out) in radiance.iter_mut().enumerate() {
            let (col, row) = ((index % self.width) as f64, (index / self.width) as f64);
            *out = self
                .grey_through(view, col, row, spacing_px)
                .unwrap_or(self.outside_grey);
        }
    }
}

/// Linear interpolation of one node row to every pixel column of `line`.
fn interpolate_nodes(nodes: &[f32], line: &mut [f32]) {
    let step = 1.0 / NODE_SPACING_PX as f32;
    for (cell, pixels) in line.chunks_mut(NODE_SPACING_PX).enumerate() {
        let (a, b) = (nodes[cell], nodes[cell + 1]);
        for (k, out) in pixels.iter_mut().enumerate() {
            *out = a + k as f32 * step * (b - a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::rays::PixelRays;
    use super::super::tests::look_at;
    use super::*;
    use common::camera::CameraIntrinsics;

    /// (RMS, max) grey difference of the node grid from exact per-pixel
    /// evaluation, and (grid, exact) pixels off the table.
    fn grid_error(eye: [f64; 3], target: [f64; 3]) -> (f64, f64, usize, usize) {
        let camera = CameraIntrinsics::thesis_xc_hr70();
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let texture = TableTexture::new(0.08, 90.0, 25.0, 7);
        let mut table = Table::new(0.10, texture, 40.0, w, h);
        let b_t_c = look_at(eye.into(), target.into(), 0.4);
        let view = TableView {
            rays: PixelRays::new(&camera).rotated(&b_t_c.rotation),
            camera_b_m: b_t_c.translation.vector,
        };
        let (mut grid, mut exact) = (vec![0.0f32; w * h], vec![0.0f32; w * h]);
        let missed = table.fill(&view, &mut grid);
        table.fill_exact(&view, NODE_SPACING_PX as f64, &mut exact);
        let exact_missed = exact
            .iter()
            .enumerate()
            .filter(|(i, _)| {
                table
                    .grey_through(&view, (i % w) as f64, (i / w) as f64, 1.0)
                    .is_none()
            })
            .count();
        let (mut sum2, mut worst) = (0.0f64, 0.0f64);
        for (a, b) in grid.iter().zip(&exact) {
            let d = f64::from(a - b).abs();
            sum2 += d * d;
            worst = worst.max(d);
        }
        (
            (sum2 / grid.len() as f64).sqrt(),
            worst,
            missed,
            exact_missed,
        )
    }

    #[test]
    fn node_grid_matches_exact_evaluation() {
        // Closest working distance, the bird's-eye start, an oblique view
        // (whose far part is filtered: lod changes inside a cell there).
        for (eye, target, rms_max, worst_max) in [
            ([0.1, 0.4, 0.22], [0.1, 0.4, 0.1], 0.01, 0.15),
            ([0.1, 0.4, 0.52], [0.12, 0.45, 0.1], 0.06, 0.6),
            ([0.1, 0.0, 0.45], [0.1, 0.5, 0.1], 0.4, 8.0),
        ] {
            let (rms, worst, missed, exact_missed) = grid_error(eye, target);
            assert!(
                rms < rms_max && worst < worst_max,
                "{eye:?}: RMS {rms}, max {worst} grey"
            );
            assert_eq!(missed, exact_missed);
        }
    }

    #[test]
    fn the_horizon_is_exact_per_pixel() {
        // Looking level: half the image above the horizon.
        let (rms, worst, missed, exact_missed) = grid_error([0.1, 0.0, 0.3], [0.1, 1.0, 0.3]);
        assert!(
            missed > 300_000 && missed == exact_missed,
            "{missed} {exact_missed}"
        );
        assert!(rms < 0.5 && worst < 20.0, "RMS {rms}, max {worst}");
    }
}

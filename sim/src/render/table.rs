//! The table top z = table_height_m (base frame): the background of every
//! image, with a texture fixed to the table so that it moves in the image
//! exactly as the table does when the camera moves.

use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::rays::AffineRays;

/// Texels per side of the periodic texture tile (a power of two: wrapping is
/// a mask).
pub(crate) const TILE_TEXELS: usize = 1024;
const TILE_MASK: i64 = TILE_TEXELS as i64 - 1;
/// Octaves of value noise; each halves the cell size and the amplitude.
const OCTAVES: u32 = 4;
/// Texels per coarsest cell: the finest octave still spans 4 texels, so
/// bilinear sampling reproduces it smoothly.
const TEXELS_PER_COARSEST_CELL: usize = 32;
/// Rays meeting the table deeper than this (along the optical axis) count as
/// missing it: near the horizon one pixel spans metres of table.
pub(crate) const MAX_TABLE_DEPTH_M: f64 = 20.0;

/// A periodic value-noise texture on the table plane, in grey levels,
/// sampled bilinearly in table (base x, y) coordinates. One tile spans
/// `32 cell_m` (1.28 m for 4 cm cells), more than the camera sees at once
/// from the working distances of the scenario.
#[derive(Debug, Clone)]
pub(crate) struct TableTexture {
    texels: Vec<f32>,
    inv_texel_m: f64,
}

impl TableTexture {
    /// Mean `mean_grey`, peak deviation exactly `contrast_grey`.
    pub(crate) fn new(cell_m: f64, mean_grey: f64, contrast_grey: f64, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut noise = vec![0.0f64; TILE_TEXELS * TILE_TEXELS];
        for octave in 0..OCTAVES {
            let cell_texels = TEXELS_PER_COARSEST_CELL >> octave;
            let lattice_n = TILE_TEXELS / cell_texels;
            let lattice: Vec<f64> = (0..lattice_n * lattice_n)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let amplitude = 0.5f64.powi(octave as i32);
            let at = |gx: usize, gy: usize| lattice[(gy % lattice_n) * lattice_n + gx % lattice_n];
            for (j, row) in noise.chunks_exact_mut(TILE_TEXELS).enumerate() {
                let (gy, fy) = (
                    j / cell_texels,
                    fade((j % cell_texels) as f64 / cell_texels as f64),
                );
                for (i, value) in row.iter_mut().enumerate() {
                    let (gx, fx) = (
                        i / cell_texels,
                        fade((i % cell_texels) as f64 / cell_texels as f64),
                    );
                    let top = lerp(at(gx, gy), at(gx + 1, gy), fx);
                    let bottom = lerp(at(gx, gy + 1), at(gx + 1, gy + 1), fx);
                    *value += amplitude * lerp(top, bottom, fy);
                }
            }
        }
        let mean = noise.iter().sum::<f64>() / noise.len() as f64;
        let peak = noise.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max);
        let scale = if peak > 0.0 {
            contrast_grey / peak
        } else {
            0.0
        };
        TableTexture {
            texels: noise
                .iter()
                .map(|v| (mean_grey + scale * (v - mean)) as f32)
                .collect(),
            inv_texel_m: TEXELS_PER_COARSEST_CELL as f64 / cell_m,
        }
    }

    /// Period of the texture along x and y, m.
    #[cfg(test)]
    pub(crate) fn tile_m(&self) -> f64 {
        TILE_TEXELS as f64 / self.inv_texel_m
    }

    /// Grey level at table point (x, y) m, bilinear between texels.
    #[inline]
    pub(crate) fn grey_at(&self, x_m: f64, y_m: f64) -> f32 {
        let (i, fx) = floor_split(x_m * self.inv_texel_m);
        let (j, fy) = floor_split(y_m * self.inv_texel_m);
        let (i0, i1) = ((i & TILE_MASK) as usize, ((i + 1) & TILE_MASK) as usize);
        let r0 = (j & TILE_MASK) as usize * TILE_TEXELS;
        let r1 = ((j + 1) & TILE_MASK) as usize * TILE_TEXELS;
        let t = &self.texels;
        let top = t[r0 + i0] + fx * (t[r0 + i1] - t[r0 + i0]);
        let bottom = t[r1 + i0] + fx * (t[r1 + i1] - t[r1 + i0]);
        top + fy * (bottom - top)
    }
}

/// (floor(s), s - floor(s)) without a libm call: truncation corrected for
/// negative values. Saturates (and returns NaN fractions) for non-finite s.
#[inline]
fn floor_split(s: f64) -> (i64, f32) {
    let truncated = s as i64;
    let floor = truncated - i64::from((truncated as f64) > s);
    (floor, (s - floor as f64) as f32)
}

/// Quintic fade 6t^5 - 15t^4 + 10t^3: the noise is C2 across cell borders.
fn fade(t: f64) -> f64 {
    t * t * t * (t * (6.0 * t - 15.0) + 10.0)
}

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + t * (b - a)
}

/// The textured table plane and the grey of everything above its horizon.
#[derive(Debug, Clone)]
pub(crate) struct Table {
    pub(crate) height_m: f64,
    pub(crate) texture: TableTexture,
    pub(crate) outside_grey: f32,
}

impl Table {
    /// Writes the background of every pixel: the texture where the pixel's
    /// centre ray meets the table, `outside_grey` elsewhere. `rays` are the
    /// pixel rays in the base frame (z component of the camera-frame ray = 1,
    /// so the ray parameter is the depth), `camera_b_m` the optical centre.
    /// Returns the number of pixels that miss the table.
    pub(crate) fn fill(
        &self,
        rays: &AffineRays,
        camera_b_m: &Vector3<f64>,
        width: usize,
        radiance: &mut [f32],
    ) -> usize {
        let rise_m = self.height_m - camera_b_m.z;
        let mut missed = 0;
        for (row, line) in radiance.chunks_exact_mut(width).enumerate() {
            let start = rays.origin + row as f64 * rays.per_v;
            for (col, value) in line.iter_mut().enumerate() {
                let d = start + col as f64 * rays.per_u;
                let depth_m = rise_m / d.z;
                *value = if depth_m > 0.0 && depth_m <= MAX_TABLE_DEPTH_M {
                    self.texture
                        .grey_at(camera_b_m.x + depth_m * d.x, camera_b_m.y + depth_m * d.y)
                } else {
                    missed += 1;
                    self.outside_grey
                };
            }
        }
        missed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_is_periodic_bounded_and_seeded() {
        let texture = TableTexture::new(0.04, 90.0, 25.0, 7);
        let tile = texture.tile_m();
        assert!((tile - 1.28).abs() < 1e-12);
        let (mut lo, mut hi, mut sum, mut n) = (f32::MAX, f32::MIN, 0.0f64, 0);
        for k in 0..20_000 {
            let (x, y) = (k as f64 * 0.000_731 - 3.0, (k % 97) as f64 * 0.013 - 0.6);
            let g = texture.grey_at(x, y);
            assert!((g - texture.grey_at(x + tile, y - 2.0 * tile)).abs() < 1e-3);
            lo = lo.min(g);
            hi = hi.max(g);
            sum += f64::from(g);
            n += 1;
        }
        assert!(
            lo >= 90.0 - 25.0 - 1e-3 && hi <= 90.0 + 25.0 + 1e-3,
            "{lo} {hi}"
        );
        // A real texture, not a flat plane: it uses most of its range.
        assert!(hi - lo > 20.0, "{lo} {hi}");
        assert!((sum / n as f64 - 90.0).abs() < 4.0);
        let same = TableTexture::new(0.04, 90.0, 25.0, 7);
        let other = TableTexture::new(0.04, 90.0, 25.0, 8);
        assert_eq!(same.grey_at(0.1, 0.2), texture.grey_at(0.1, 0.2));
        assert!((other.grey_at(0.1, 0.2) - texture.grey_at(0.1, 0.2)).abs() > 1e-3);
        let flat = TableTexture::new(0.04, 90.0, 0.0, 7);
        assert_eq!(flat.grey_at(0.123, -0.456), 90.0);
    }

    #[test]
    fn texture_is_continuous_across_texels_and_tiles() {
        let texture = TableTexture::new(0.04, 128.0, 100.0, 3);
        let step_m = 1e-5;
        let mut x = -0.01;
        while x < 0.01 {
            let jump = (texture.grey_at(x + step_m, 0.64) - texture.grey_at(x, 0.64)).abs();
            assert!(jump < 0.5, "{x}: {jump}");
            x += step_m;
        }
    }

    #[test]
    fn floor_split_matches_floor() {
        for s in [-2.5, -2.0, -0.25, 0.0, 0.75, 3.0, 1e6 + 0.5] {
            let (i, f) = floor_split(s);
            assert_eq!(i as f64, s.floor(), "{s}");
            assert!((f64::from(f) - (s - s.floor())).abs() < 1e-6, "{s}");
        }
    }
}

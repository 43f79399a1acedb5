//! The table's texture: periodic value noise in table coordinates (base x,
//! y, m), so that it is part of the scene and moves in the image exactly as
//! the table does when the camera moves. A mip pyramid (box-filtered halves)
//! pre-filters it where the camera sees it minified (far, grazing), so that
//! sampling at a coarser spacing than the texels does not alias.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Texels per side of the periodic texture tile at level 0 (a power of
/// two: wrapping is a mask).
const TILE_TEXELS: usize = 1024;
/// Mip levels 0..LEVELS: 1024 texels per side down to 1 (the tile mean).
const LEVELS: usize = 11;
/// Octaves of value noise; each halves the cell size and the amplitude.
const OCTAVES: u32 = 4;
/// Texels per coarsest cell: the finest octave still spans 4 texels, so
/// bilinear sampling reproduces it smoothly.
const TEXELS_PER_COARSEST_CELL: usize = 32;

/// A periodic value-noise texture on the table plane, in grey levels, with
/// its mip pyramid. One tile spans `32 cell_m` (2.56 m for 8 cm cells).
#[derive(Debug, Clone)]
pub(crate) struct TableTexture {
    /// levels[l]: (TILE_TEXELS >> l)^2 texels, row-major.
    levels: Vec<Vec<f32>>,
    /// Texels per metre at level 0.
    inv_texel_m: f64,
}

impl TableTexture {
    /// Mean `mean_grey`, peak deviation exactly `contrast_grey`.
    pub(crate) fn new(cell_m: f64, mean_grey: f64, contrast_grey: f64, seed: u64) -> Self {
        let noise = value_noise(seed);
        let mean = noise.iter().sum::<f64>() / noise.len() as f64;
        let peak = noise.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max);
        let scale = if peak > 0.0 {
            contrast_grey / peak
        } else {
            0.0
        };
        let mut levels = vec![
            noise
                .iter()
                .map(|v| (mean_grey + scale * (v - mean)) as f32)
                .collect::<Vec<f32>>(),
        ];
        for level in 1..LEVELS {
            let n = TILE_TEXELS >> level;
            let finer = &levels[level - 1];
            let coarse: Vec<f32> = (0..n * n)
                .map(|k| {
                    let (i, j) = (2 * (k % n), 2 * (k / n));
                    let at = |i: usize, j: usize| finer[j * 2 * n + i];
                    0.25 * (at(i, j) + at(i + 1, j) + at(i, j + 1) + at(i + 1, j + 1))
                })
                .collect();
            levels.push(coarse);
        }
        TableTexture {
            levels,
            inv_texel_m: TEXELS_PER_COARSEST_CELL as f64 / cell_m,
        }
    }

    /// Period of the texture along x and y, m.
    #[cfg(test)]
    pub(crate) fn tile_m(&self) -> f64 {
        TILE_TEXELS as f64 / self.inv_texel_m
    }

    /// Grey level at table point (x, y) m for a sample spacing of
    /// `spacing_m` on the table: trilinear between the two mip levels whose
    /// texels bracket the spacing (level 0, plain bilinear, while the
    /// spacing is at most one texel).
    #[inline]
    pub(crate) fn grey_at(&self, x_m: f64, y_m: f64, spacing_m: f64) -> f32 {
        let texels = spacing_m * self.inv_texel_m;
        // NaN (a degenerate footprint) also takes level 0.
        if texels.is_nan() || texels <= 1.0 {
            return self.bilinear(0, x_m, y_m);
        }
        let lod = texels.log2().min((LEVELS - 1) as f64);
        let level = lod as usize;
        let fine = self.bilinear(level, x_m, y_m);
        if level + 1 >= LEVELS {
            return fine;
        }
        let coarse = self.bilinear(level + 1, x_m, y_m);
        fine + (lod - level as f64) as f32 * (coarse - fine)
    }

    /// Bilinear between the texels of one level. Texel (i, j) of level l
    /// covers [i, i + 1) x [j, j + 1) in units of its size; its value sits at
    /// the centre, so every level is aligned with level 0.
    #[inline]
    fn bilinear(&self, level: usize, x_m: f64, y_m: f64) -> f32 {
        let n = TILE_TEXELS >> level;
        let mask = n as i64 - 1;
        let per_m = self.inv_texel_m / (1u64 << level) as f64;
        let (i, fx) = floor_split(x_m * per_m - 0.5);
        let (j, fy) = floor_split(y_m * per_m - 0.5);
        let (i0, i1) = ((i & mask) as usize, ((i + 1) & mask) as usize);
        let (r0, r1) = ((j & mask) as usize * n, ((j + 1) & mask) as usize * n);
        let t = &self.levels[level];
        let top = t[r0 + i0] + fx * (t[r0 + i1] - t[r0 + i0]);
        let bottom = t[r1 + i0] + fx * (t[r1 + i1] - t[r1 + i0]);
        top + fy * (bottom - top)
    }
}

/// Sum of OCTAVES periodic value-noise octaves on the level-0 texel grid:
/// random lattice values in [-1, 1], quintic interpolation, cell size and
/// amplitude halving per octave.
fn value_noise(seed: u64) -> Vec<f64> {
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
        let split = |k: usize| {
            (
                k / cell_texels,
                fade((k % cell_texels) as f64 / cell_texels as f64),
            )
        };
        for (j, row) in noise.chunks_exact_mut(TILE_TEXELS).enumerate() {
            let (gy, fy) = split(j);
            for (i, value) in row.iter_mut().enumerate() {
                let (gx, fx) = split(i);
                let top = lerp(at(gx, gy), at(gx + 1, gy), fx);
                let bottom = lerp(at(gx, gy + 1), at(gx + 1, gy + 1), fx);
                *value += amplitude * lerp(top, bottom, fy);
            }
        }
    }
    noise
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_is_periodic_bounded_and_seeded() {
        let texture = TableTexture::new(0.08, 90.0, 25.0, 7);
        let tile = texture.tile_m();
        assert!((tile - 2.56).abs() < 1e-12);
        let (mut lo, mut hi, mut sum, mut n) = (f32::MAX, f32::MIN, 0.0f64, 0);
        for k in 0..20_000 {
            let (x, y) = (k as f64 * 0.001_31 - 3.0, (k % 97) as f64 * 0.023 - 0.6);
            let g = texture.grey_at(x, y, 0.0);
            assert!((g - texture.grey_at(x + tile, y - 2.0 * tile, 0.0)).abs() < 1e-3);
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
        let same = TableTexture::new(0.08, 90.0, 25.0, 7);
        let other = TableTexture::new(0.08, 90.0, 25.0, 8);
        assert_eq!(same.grey_at(0.1, 0.2, 0.0), texture.grey_at(0.1, 0.2, 0.0));
        assert!((other.grey_at(0.1, 0.2, 0.0) - texture.grey_at(0.1, 0.2, 0.0)).abs() > 1e-3);
        let flat = TableTexture::new(0.08, 90.0, 0.0, 7);
        assert_eq!(flat.grey_at(0.123, -0.456, 0.5), 90.0);
    }

    #[test]
    fn texture_is_continuous_across_texels_and_tiles() {
        let texture = TableTexture::new(0.04, 128.0, 100.0, 3);
        let step_m = 1e-5;
        let mut x = -0.01;
        while x < 0.01 {
            let jump =
                (texture.grey_at(x + step_m, 0.64, 0.0) - texture.grey_at(x, 0.64, 0.0)).abs();
            assert!(jump < 0.5, "{x}: {jump}");
            x += step_m;
        }
    }

    #[test]
    fn coarser_spacing_filters_the_texture_toward_its_mean_without_jumps() {
        let texture = TableTexture::new(0.08, 90.0, 25.0, 7);
        let spread = |spacing_m: f64| {
            let samples: Vec<f64> = (0..4000)
                .map(|k| {
                    f64::from(texture.grey_at(
                        k as f64 * 0.000_77,
                        0.3 + k as f64 * 0.000_31,
                        spacing_m,
                    ))
                })
                .collect();
            let mean = samples.iter().sum::<f64>() / samples.len() as f64;
            (samples.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / samples.len() as f64).sqrt()
        };
        let (sharp, blurred, flat) = (spread(0.0), spread(0.04), spread(10.0));
        assert!(
            blurred < 0.8 * sharp && flat < 0.2,
            "{sharp} {blurred} {flat}"
        );
        // The level of detail changes continuously with the spacing.
        let mut previous = texture.grey_at(0.2, 0.3, 0.001);
        for k in 1..2000 {
            let g = texture.grey_at(0.2, 0.3, 0.001 * 1.003f64.powi(k));
            assert!((g - previous).abs() < 0.3, "{k}: {previous} -> {g}");
            previous = g;
        }
        // Mean preserved at every level.
        let level_mean = |l: usize| {
            texture.levels[l].iter().map(|v| f64::from(*v)).sum::<f64>()
                / texture.levels[l].len() as f64
        };
        for l in 1..LEVELS {
            assert!((level_mean(l) - level_mean(0)).abs() < 1e-3, "{l}");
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

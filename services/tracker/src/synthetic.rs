//! Synthetic frames for the tracker's tests and benchmarks (and for clients
//! that want to exercise it without the simulator): anti-aliased bright
//! discs on a smooth textured table, optional blur, Gaussian pixel noise.
//!
//! The discs are blended as the simulated camera does, grey = b + c (F - b)
//! with c the exact pixel coverage (super-sampled along the edge), so the
//! true blob centroid is the disc centre. Pixel (c, r) is centred on (c, r).

/// A bright disc in the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    pub centre_uv_px: [f64; 2],
    pub radius_px: f64,
    pub grey: f64,
}

/// A smooth table texture: `mean_grey` +- `contrast_grey`, made of a few
/// oblique sinusoids of `wavelength_px` and shorter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    pub mean_grey: f64,
    pub contrast_grey: f64,
    pub wavelength_px: f64,
    /// Shifts the pattern (radians), so that tests can vary the texture.
    pub phase_rad: f64,
}

impl Default for Table {
    /// Grey 60..140 with structure from ~35 to ~200 px (the brief's table).
    fn default() -> Self {
        Table {
            mean_grey: 100.0,
            contrast_grey: 40.0,
            wavelength_px: 200.0,
            phase_rad: 0.0,
        }
    }
}

impl Table {
    /// The noise-free table grey at (u, v).
    pub fn grey_at(&self, u: f64, v: f64) -> f64 {
        let k = std::f64::consts::TAU / self.wavelength_px;
        let p = self.phase_rad;
        let t = 0.45 * (k * u + p).sin() * (0.8 * k * v + 0.5 * p).cos()
            + 0.3 * (1.7 * k * (u + 0.6 * v) + 1.0 + p).sin()
            + 0.15 * (3.1 * k * (0.8 * u - v) + 2.0).sin()
            + 0.1 * (5.7 * k * (u + 0.3 * v) + 0.5 * p).cos();
        self.mean_grey + self.contrast_grey * t
    }

    /// The whole table, row-major.
    pub fn render(&self, width_px: usize, height_px: usize) -> Vec<f32> {
        (0..width_px * height_px)
            .map(|i| self.grey_at((i % width_px) as f64, (i / width_px) as f64) as f32)
            .collect()
    }
}

/// The sensor part of the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// Gaussian blur of the optics, px (0: none).
    pub blur_sigma_px: f64,
    /// Additive Gaussian noise, grey levels (0: none).
    pub noise_sigma_grey: f64,
    /// Sub-samples per axis of an edge pixel.
    pub supersampling: u32,
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor {
            blur_sigma_px: 0.0,
            noise_sigma_grey: 0.0,
            supersampling: 16,
        }
    }
}

/// Renders `discs` over `table` (as made by [`Table::render`] for the same
/// size). `normal` yields standard normal samples for the pixel noise (the
/// caller owns the random source, so frames are reproducible by seed).
pub fn render(
    width_px: usize,
    height_px: usize,
    table: &[f32],
    discs: &[Disc],
    sensor: &Sensor,
    normal: &mut dyn FnMut() -> f64,
) -> Vec<u8> {
    let mut image: Vec<f32> = table.to_vec();
    image.resize(width_px * height_px, 0.0);
    for disc in discs {
        blend_disc(
            &mut image,
            width_px,
            height_px,
            disc,
            sensor.supersampling.max(1),
        );
    }
    if sensor.blur_sigma_px > 0.0 {
        blur(&mut image, width_px, height_px, sensor.blur_sigma_px);
    }
    image
        .iter()
        .map(|&g| {
            let noisy = f64::from(g) + sensor.noise_sigma_grey * normal();
            noisy.round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

fn blend_disc(image: &mut [f32], w: usize, h: usize, disc: &Disc, n: u32) {
    let [cu, cv] = disc.centre_uv_px;
    let r = disc.radius_px;
    let span = |c: f64, size: usize| {
        let lo = (c - r - 1.0).floor().max(0.0) as usize;
        let hi = ((c + r + 2.0).ceil().max(0.0) as usize).min(size);
        lo..hi
    };
    let half_diag = std::f64::consts::FRAC_1_SQRT_2;
    for y in span(cv, h) {
        for x in span(cu, w) {
            let (du, dv) = (x as f64 - cu, y as f64 - cv);
            let d = (du * du + dv * dv).sqrt();
            let coverage = if d <= r - half_diag {
                1.0
            } else if d >= r + half_diag {
                0.0
            } else {
                edge_coverage(du, dv, r, n)
            };
            let g = &mut image[y * w + x];
            *g = (f64::from(*g) + coverage * (disc.grey - f64::from(*g))) as f32;
        }
    }
}

/// Fraction of the n x n sub-sample centres of the pixel at offset (du, dv)
/// from the disc centre that lie inside the disc.
fn edge_coverage(du: f64, dv: f64, r: f64, n: u32) -> f64 {
    let step = 1.0 / f64::from(n);
    let mut inside = 0u32;
    for i in 0..n {
        let sv = dv - 0.5 + (f64::from(i) + 0.5) * step;
        for j in 0..n {
            let su = du - 0.5 + (f64::from(j) + 0.5) * step;
            if su * su + sv * sv < r * r {
                inside += 1;
            }
        }
    }
    f64::from(inside) / f64::from(n * n)
}

/// Separable Gaussian, 3 sigma each side, edges clamped.
fn blur(image: &mut [f32], w: usize, h: usize, sigma: f64) {
    let reach = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-reach..=reach)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp() as f32)
        .collect();
    let total: f32 = kernel.iter().sum();
    let mut tmp = vec![0.0f32; image.len()];
    let pass = |src: &[f32], dst: &mut [f32], horizontal: bool| {
        for y in 0..h as isize {
            for x in 0..w as isize {
                let mut acc = 0.0;
                for (k, weight) in kernel.iter().enumerate() {
                    let o = k as isize - reach;
                    let (sx, sy) = if horizontal { (x + o, y) } else { (x, y + o) };
                    let (sx, sy) = (sx.clamp(0, w as isize - 1), sy.clamp(0, h as isize - 1));
                    acc += weight * src[sy as usize * w + sx as usize];
                }
                dst[y as usize * w + x as usize] = acc / total;
            }
        }
    };
    pass(image, &mut tmp, true);
    pass(&tmp, image, false);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_stays_in_its_grey_range_and_discs_are_anti_aliased() {
        let table = Table::default();
        let (w, h) = (200, 150);
        let background = table.render(w, h);
        let lo = background.iter().copied().fold(f32::MAX, f32::min);
        let hi = background.iter().copied().fold(f32::MIN, f32::max);
        assert!(lo >= 60.0 && hi <= 140.0, "{lo}..{hi}");
        let disc = Disc {
            centre_uv_px: [100.3, 70.8],
            radius_px: 10.0,
            grey: 230.0,
        };
        let img = render(w, h, &background, &[disc], &Sensor::default(), &mut || 0.0);
        assert_eq!(img[71 * w + 100], 230);
        let edge = img[71 * w + 110];
        assert!(edge > 100 && edge < 230, "edge pixel {edge}");
    }
}

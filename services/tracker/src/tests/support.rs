//! Frames and patterns shared by the tests.

use std::sync::OnceLock;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::synthetic::{Disc, Sensor, Table, render};

pub const W: usize = 1024;
pub const H: usize = 768;
/// Disc grey of the brief (and of the simulated camera).
pub const DISC_GREY: f64 = 230.0;

/// The textured table (grey 60..140) of every test frame.
pub fn table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| Table::default().render(W, H))
}

/// Standard normal samples (Box-Muller) from a seeded generator.
pub fn normal(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = StdRng::seed_from_u64(seed);
    move || {
        let u1: f64 = rng.random_range(f64::EPSILON..1.0);
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

pub fn sensor(noise_sigma_grey: f64, blur_sigma_px: f64) -> Sensor {
    Sensor {
        noise_sigma_grey,
        blur_sigma_px,
        ..Sensor::default()
    }
}

pub fn disc(uv: [f64; 2], radius_px: f64) -> Disc {
    Disc {
        centre_uv_px: uv,
        radius_px,
        grey: DISC_GREY,
    }
}

/// A 1024x768 frame of `discs` on the table.
pub fn frame(discs: &[Disc], sensor: &Sensor, seed: u64) -> Vec<u8> {
    render(W, H, table(), discs, sensor, &mut normal(seed))
}

/// Object x-y of the conrod model points, m (thesis Table 6.4).
pub const CONROD_XY_M: [[f64; 2]; 10] = [
    [0.076, 0.031],
    [0.064, 0.031],
    [0.058, 0.015],
    [0.054, 0.0],
    [0.058, -0.015],
    [0.064, -0.031],
    [0.076, -0.031],
    [0.037, 0.0],
    [0.019, 0.0],
    [0.0, 0.0],
];

/// Image scale of the conrod at the bird's-eye start (0.42 m: 4.8 mm lens,
/// 4.65 um pixels) and disc radius there (4 mm discs).
pub const START_PX_PER_M: f64 = 0.0048 / 0.42 / 4.65e-6;
/// ... and at the goal (0.14 m).
pub const GOAL_PX_PER_M: f64 = 0.0048 / 0.14 / 4.65e-6;

/// The conrod pattern in the image: scaled, rotated about its middle, and
/// centred on `centre_uv_px`.
pub fn conrod(centre_uv_px: [f64; 2], px_per_m: f64, rotation_rad: f64) -> Vec<[f64; 2]> {
    let (s, c) = rotation_rad.sin_cos();
    CONROD_XY_M
        .iter()
        .map(|&[x, y]| {
            let (x, y) = ((x - 0.038) * px_per_m, y * px_per_m);
            [
                centre_uv_px[0] + c * x - s * y,
                centre_uv_px[1] + s * x + c * y,
            ]
        })
        .collect()
}

pub fn discs_at(points: &[[f64; 2]], radius_px: f64) -> Vec<Disc> {
    points.iter().map(|&p| disc(p, radius_px)).collect()
}

pub fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

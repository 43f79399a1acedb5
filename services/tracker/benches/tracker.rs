//! Timing of the tracker on synthetic 1024x768 frames with the 10 conrod
//! discs (textured table, noise sigma 2): `track` per frame (the target is
//! <= 1 ms in release) and the first-frame start (detection over the whole
//! frame + correspondence), at the bird's-eye start scale (0.42 m, discs of
//! ~10 px radius) and at the goal scale (0.14 m, ~30 px).
//! Run: `cargo bench -p tracker --bench tracker`.

use std::hint::black_box;
use std::time::Instant;

use common::config::TrackerConfig;
use common::timing::Summary;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use tracker::synthetic::{Disc, Sensor, Table, render};
use tracker::{ImageView, Tracker, detect};

const ITERATIONS: usize = 500;
const W: usize = 1024;
const H: usize = 768;
/// Pre-rendered frames of one period of the motion, played in a loop.
const FRAMES: usize = 40;
const CONROD_XY_M: [[f64; 2]; 10] = [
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

struct Scale {
    name: &'static str,
    distance_m: f64,
}

/// The conrod at `distance_m` (4.8 mm lens, 4.65 um pixels, 4 mm discs),
/// panning +-60 px and turning +-10 deg over the period.
fn pattern(frame: usize, distance_m: f64) -> (Vec<[f64; 2]>, f64) {
    let px_per_m = 0.0048 / distance_m / 4.65e-6;
    let phase = std::f64::consts::TAU * frame as f64 / FRAMES as f64;
    let (s, c) = (0.17 * phase.sin()).sin_cos();
    let centre = [512.0 + 60.0 * phase.sin(), 384.0 + 40.0 * phase.cos()];
    let points = CONROD_XY_M
        .iter()
        .map(|&[x, y]| {
            let (x, y) = ((x - 0.038) * px_per_m, y * px_per_m);
            [centre[0] + c * x - s * y, centre[1] + s * x + c * y]
        })
        .collect();
    (points, 0.004 * px_per_m)
}

fn frames(distance_m: f64) -> Vec<Vec<u8>> {
    let table = Table::default().render(W, H);
    let sensor = Sensor {
        noise_sigma_grey: 2.0,
        ..Sensor::default()
    };
    let mut rng = StdRng::seed_from_u64(7);
    let mut normal = move || {
        let u1: f64 = rng.random_range(f64::EPSILON..1.0);
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    (0..FRAMES)
        .map(|k| {
            let (points, radius_px) = pattern(k, distance_m);
            let discs: Vec<Disc> = points
                .iter()
                .map(|&p| Disc {
                    centre_uv_px: p,
                    radius_px,
                    grey: 230.0,
                })
                .collect();
            render(W, H, &table, &discs, &sensor, &mut normal)
        })
        .collect()
}

fn report(name: &str, samples_ns: &mut [u64]) {
    println!("{}", Summary::of(samples_ns).bench_line(name, 1e6, "ms", 3));
}

fn view(pixels: &[u8]) -> ImageView<'_> {
    match ImageView::new(W, H, pixels) {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    }
}

fn main() {
    let config = TrackerConfig::default();
    for scale in [
        Scale {
            name: "start (0.42 m)",
            distance_m: 0.42,
        },
        Scale {
            name: "goal (0.14 m)",
            distance_m: 0.14,
        },
    ] {
        let frames = frames(scale.distance_m);
        let predictions: Vec<Option<[f64; 2]>> = pattern(0, scale.distance_m)
            .0
            .into_iter()
            .map(Some)
            .collect();
        let first = view(&frames[0]);

        let mut samples = Vec::with_capacity(ITERATIONS);
        for _ in 0..ITERATIONS {
            let t0 = Instant::now();
            black_box(detect(black_box(&first), &config));
            samples.push(t0.elapsed().as_nanos() as u64);
        }
        report(
            &format!("{}: detect (whole frame)", scale.name),
            &mut samples,
        );

        samples.clear();
        let mut tracker = None;
        for _ in 0..ITERATIONS {
            let t0 = Instant::now();
            let t = Tracker::initialise(black_box(&first), &config, &predictions);
            samples.push(t0.elapsed().as_nanos() as u64);
            tracker = Some(t);
        }
        report(
            &format!("{}: initialise (detect + correspond)", scale.name),
            &mut samples,
        );

        let mut tracker = match tracker {
            Some(Ok(t)) => t,
            Some(Err(e)) => panic!("{e}"),
            None => panic!("no iterations"),
        };
        samples.clear();
        let mut lost = 0;
        for k in 0..ITERATIONS {
            let v = view(&frames[(k + 1) % FRAMES]);
            let t0 = Instant::now();
            let features = tracker.track(black_box(&v), &[]);
            samples.push(t0.elapsed().as_nanos() as u64);
            lost += features.iter().filter(|f| !f.valid).count();
        }
        report(
            &format!("{}: track (10 features)", scale.name),
            &mut samples,
        );
        println!(
            "{}: {lost} invalid features over {ITERATIONS} frames",
            scale.name
        );
    }
}

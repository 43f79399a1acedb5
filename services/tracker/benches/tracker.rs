//! Timing of the tracker on synthetic 1024x768 frames with the 10 conrod
//! discs (textured table, noise sigma 2): `track` per frame (the target is
//! <= 1 ms in release) and the first-frame start (detection over the whole
//! frame + correspondence), at the bird's-eye start scale (0.42 m, discs of
//! ~10 px radius) and at the goal scale (0.14 m, ~30 px). Then the cost
//! sweep (issue 10, item 8) at one image scale (7000 px/m, about 0.15 m
//! away): `detect` and `track` against 4, 10 and 32 features and disc radii
//! of 5, 10 and 20 px, and `correspond` (the Kuhn-Munkres matching of the
//! first frame) against the feature count, one line per size point. The 4
//! features are a subset of the conrod points, the 32 the conrod plus 22
//! synthetic points on its plane.
//! Run: `cargo bench -p tracker --bench tracker`.

use std::hint::black_box;
use std::time::Instant;

use common::config::TrackerConfig;
use common::timing::Summary;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use tracker::synthetic::{Disc, Sensor, Table, render};
use tracker::{ImageView, Tracker, correspond, detect};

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

/// Feature counts of the sweep (32 = `common::msg::MAX_FEATURES`).
const SWEEP_FEATURES: [usize; 3] = [4, 10, 32];
/// Disc radii of the sweep, px.
const SWEEP_RADII_PX: [f64; 3] = [5.0, 10.0, 20.0];
/// Image scale of the sweep, px per m of the object plane: 12 mm between
/// the closest points is 84 px, room for 20 px discs.
const SWEEP_PX_PER_M: f64 = 7000.0;
/// Frames of one period of the sweep's motion (+-40 px, +-30 px, +-8 deg).
const SWEEP_FRAMES: usize = 24;
const SWEEP_TRACKS: usize = 500;
const SWEEP_DETECTS: usize = 200;
const SWEEP_CORRESPONDS: usize = 200;
/// The conrod points kept for 4 features: the big end's two outer corners,
/// its inner tip and the small end.
const SUBSET_4: [usize; 4] = [0, 6, 3, 9];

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

/// The object-plane points (m, centred on the conrod's middle) of `n`
/// features: for 32 the conrod plus 22 points picked farthest-first from
/// a 5 mm grid over 10 x 7 cm (each the candidate farthest from all points
/// chosen so far; the closest pair stays the conrod's 12 mm).
fn sweep_points_m(n: usize) -> Vec<[f64; 2]> {
    let conrod: Vec<[f64; 2]> = CONROD_XY_M.iter().map(|&[x, y]| [x - 0.038, y]).collect();
    match n {
        4 => return SUBSET_4.iter().map(|&i| conrod[i]).collect(),
        10 => return conrod,
        _ => assert!(n > 10, "unsupported feature count"),
    }
    let d = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let mut chosen = conrod;
    let mut candidates: Vec<[f64; 2]> = (-10..=10)
        .flat_map(|i| (-7..=7).map(move |j| [0.005 * f64::from(i), 0.005 * f64::from(j)]))
        .filter(|c| chosen.iter().all(|p| d(c, p) >= 0.008))
        .collect();
    while chosen.len() < n {
        let gap = |c: &[f64; 2]| chosen.iter().map(|p| d(c, p)).fold(f64::INFINITY, f64::min);
        let k = (0..candidates.len())
            .max_by(|&a, &b| gap(&candidates[a]).total_cmp(&gap(&candidates[b])))
            .expect("enough candidate points");
        let c = candidates.swap_remove(k);
        chosen.push(c);
    }
    chosen
}

/// The sweep pattern in frame `frame`: `points_m` at [`SWEEP_PX_PER_M`],
/// panning and turning over [`SWEEP_FRAMES`].
fn sweep_pattern(frame: usize, points_m: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let phase = std::f64::consts::TAU * frame as f64 / SWEEP_FRAMES as f64;
    let (s, c) = (0.14 * phase.sin()).sin_cos();
    let centre = [512.0 + 40.0 * phase.sin(), 384.0 + 30.0 * phase.cos()];
    points_m
        .iter()
        .map(|&[x, y]| {
            let (x, y) = (x * SWEEP_PX_PER_M, y * SWEEP_PX_PER_M);
            [centre[0] + c * x - s * y, centre[1] + s * x + c * y]
        })
        .collect()
}

/// Renders one period of the sweep pattern with discs of `radius_px`.
fn sweep_frames(table: &[f32], points_m: &[[f64; 2]], radius_px: f64) -> Vec<Vec<u8>> {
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
    (0..SWEEP_FRAMES)
        .map(|k| {
            let discs: Vec<Disc> = sweep_pattern(k, points_m)
                .iter()
                .map(|&p| Disc {
                    centre_uv_px: p,
                    radius_px,
                    grey: 230.0,
                })
                .collect();
            render(W, H, table, &discs, &sensor, &mut normal)
        })
        .collect()
}

/// The cost sweep over feature count and disc radius.
fn sweep(config: &TrackerConfig) {
    let table = Table::default().render(W, H);
    for n in SWEEP_FEATURES {
        let points_m = sweep_points_m(n);
        let predictions: Vec<Option<[f64; 2]>> =
            sweep_pattern(0, &points_m).into_iter().map(Some).collect();
        for radius_px in SWEEP_RADII_PX {
            let frames = sweep_frames(&table, &points_m, radius_px);
            let first = view(&frames[0]);
            let size = format!("{n:>2} features, radius {radius_px:>2} px");

            let mut samples = Vec::with_capacity(SWEEP_TRACKS);
            let mut detected = 0;
            for _ in 0..SWEEP_DETECTS {
                let t0 = Instant::now();
                let d = detect(black_box(&first), config);
                samples.push(t0.elapsed().as_nanos() as u64);
                detected = black_box(d).len();
            }
            let line = Summary::of(&mut samples).bench_line(
                &format!("sweep detect, {size}"),
                1e6,
                "ms",
                3,
            );
            println!("{line}; {detected} blobs");

            if radius_px == 10.0 {
                let positions: Vec<[f64; 2]> =
                    detect(&first, config).iter().map(|d| d.uv_px).collect();
                samples.clear();
                for _ in 0..SWEEP_CORRESPONDS {
                    let t0 = Instant::now();
                    let c = correspond(black_box(&positions), &predictions, config);
                    samples.push(t0.elapsed().as_nanos() as u64);
                    let c = c.unwrap_or_else(|e| panic!("{size}: {e}"));
                    assert_eq!(c.matches.iter().flatten().count(), n, "{size}");
                }
                report(&format!("sweep correspond, {size}"), &mut samples);
            }

            let mut tracker = Tracker::initialise(&first, config, &predictions)
                .unwrap_or_else(|e| panic!("{size}: {e}"));
            samples.clear();
            let mut lost = 0;
            for k in 0..SWEEP_TRACKS {
                let v = view(&frames[(k + 1) % SWEEP_FRAMES]);
                let t0 = Instant::now();
                let features = tracker.track(black_box(&v), &[]);
                samples.push(t0.elapsed().as_nanos() as u64);
                lost += features.iter().filter(|f| !f.valid).count();
            }
            let line =
                Summary::of(&mut samples).bench_line(&format!("sweep track, {size}"), 1e6, "ms", 3);
            println!("{line}; {lost} invalid of {}", n * SWEEP_TRACKS);
        }
    }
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
    sweep(&config);
}

//! Timing of the observer: one EKF update (predict + correct with the 10
//! conrod features) and one PnP (re-)initialisation solve. Then the cost
//! sweep (issue 10, item 8): the EKF update against 4, 10 and 32 features
//! (4: a subset of the conrod points; 32: the conrod plus 22 synthetic
//! points on the plane z = 0 of the object), one line per size point.
//! Run: `cargo bench -p observer --bench ekf` (target: update <= 50 us).

use std::hint::black_box;
use std::time::Instant;

use common::camera::CameraIntrinsics;
use common::config::{DlsConfig, ObserverConfig};
use common::geometry::{rotation_from_zyx, rz};
use common::timing::Summary;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Vector6};
use observer::pnp::{PnpModel, PnpSettings, solve};
use observer::{Outcome, PoseObserver};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

const UPDATES: usize = 10_000;
const PNP_SOLVES: usize = 1_000;
const CONROD_M: [[f64; 3]; 10] = common::thesis::CONROD_POINTS_M;
/// Feature counts of the sweep (32 = `common::msg::MAX_FEATURES`).
const SWEEP_FEATURES: [usize; 3] = [4, 10, 32];
/// The conrod points kept for 4 features: the big end's two outer corners,
/// its inner tip and the small end.
const SUBSET_4: [usize; 4] = [0, 6, 3, 9];

/// The model points of `n` features: for 32 the conrod plus 22 points on
/// z = 0 picked farthest-first from a 5 mm grid over 10 x 7 cm around it
/// (each the candidate farthest from all points chosen so far).
fn sweep_points_m(n: usize) -> Vec<[f64; 3]> {
    match n {
        4 => return SUBSET_4.iter().map(|&i| CONROD_M[i]).collect(),
        10 => return CONROD_M.to_vec(),
        _ => assert!(n > 10, "unsupported feature count"),
    }
    let d = |a: &[f64; 3], b: &[f64; 3]| (Point3::from(*a) - Point3::from(*b)).norm();
    let mut chosen = CONROD_M.to_vec();
    let mut candidates: Vec<[f64; 3]> = (-10..=10)
        .flat_map(|i| {
            (-7..=7).map(move |j| [0.038 + 0.005 * f64::from(i), 0.005 * f64::from(j), 0.0])
        })
        .filter(|c| chosen.iter().all(|p| d(c, p) >= 0.008))
        .collect();
    while chosen.len() < n {
        let gap = |c: &[f64; 3]| chosen.iter().map(|p| d(c, p)).fold(f64::INFINITY, f64::min);
        let k = (0..candidates.len())
            .max_by(|&a, &b| gap(&candidates[a]).total_cmp(&gap(&candidates[b])))
            .expect("enough candidate points");
        let c = candidates.swap_remove(k);
        chosen.push(c);
    }
    chosen
}

/// Noisy (2 px) conrod features at `c_t_o`, one frame per entry.
fn frames(
    c_t_o: &Isometry3<f64>,
    camera: &CameraIntrinsics,
    count: usize,
) -> Vec<Vec<Option<[f64; 2]>>> {
    frames_of(&CONROD_M, c_t_o, camera, count)
}

/// Noisy (2 px) features of `points` at `c_t_o`, one frame per entry.
fn frames_of(
    points: &[[f64; 3]],
    c_t_o: &Isometry3<f64>,
    camera: &CameraIntrinsics,
    count: usize,
) -> Vec<Vec<Option<[f64; 2]>>> {
    let mut rng = StdRng::seed_from_u64(1);
    let noise = Normal::new(0.0, 2.0).expect("sigma");
    (0..count)
        .map(|_| {
            points
                .iter()
                .map(|p| {
                    let uv = camera.project(&(c_t_o * Point3::from(*p)))?;
                    Some([
                        uv[0] + noise.sample(&mut rng),
                        uv[1] + noise.sample(&mut rng),
                    ])
                })
                .collect()
        })
        .collect()
}

fn report(name: &str, samples_ns: &mut [u64]) {
    println!("{}", Summary::of(samples_ns).bench_line(name, 1e3, "us", 1));
}

fn main() {
    let camera = CameraIntrinsics::thesis_xc_hr70();
    let dls = DlsConfig {
        kappa_max: 0.02,
        eps: 0.04,
    };
    let c_t_o = Isometry3::from_parts(
        Translation3::new(-0.03, 0.01, 0.32),
        rotation_from_zyx([0.6, 0.5, 3.0]),
    );
    let data = frames(&c_t_o, &camera, 100);
    let mut obs = PoseObserver::new(ObserverConfig::default(), dls, &CONROD_M, camera)
        .expect("valid observer");
    let b_r_c = Rotation3::from_euler_angles(3.0, 0.2, 0.1);
    obs.update(0.0, Vector6::zeros(), b_r_c, &data[0])
        .expect("initialised");
    // A non-zero twist exercises every term of the prediction; it is small
    // enough that the static features stay consistent (no re-initialisation).
    let twist = Vector6::new(1e-5, -2e-5, 5e-6, 2e-5, -1e-5, 3e-5);
    let mut samples = Vec::with_capacity(UPDATES);
    let mut not_updated = 0;
    for k in 0..UPDATES {
        let features = &data[k % data.len()];
        let start = Instant::now();
        let result = obs.update(black_box(1.0 / 30.0), twist, b_r_c, black_box(features));
        samples.push(start.elapsed().as_nanos() as u64);
        if black_box(result.expect("valid input")).outcome != Outcome::Updated {
            not_updated += 1;
        }
    }
    println!("updates that were not plain predict + correct: {not_updated}");
    report("EKF update (predict + 10 features)", &mut samples);

    let model = PnpModel::new(CONROD_M.iter().map(|p| Point3::from(*p)).collect());
    let settings = PnpSettings {
        max_iterations: 50,
        step_tolerance: 1e-10,
    };
    let guess = c_t_o * rz(45f64.to_radians());
    let mut samples = Vec::with_capacity(PNP_SOLVES);
    for k in 0..PNP_SOLVES {
        let features = &data[k % data.len()];
        let start = Instant::now();
        let solution = solve(&model, black_box(features), &camera, &[guess], &settings);
        samples.push(start.elapsed().as_nanos() as u64);
        black_box(solution.expect("solved"));
    }
    report("PnP solve (10 features, guess 45 deg off)", &mut samples);

    for n in SWEEP_FEATURES {
        let points = sweep_points_m(n);
        let data = frames_of(&points, &c_t_o, &camera, 100);
        let config = ObserverConfig {
            min_features_pnp: ObserverConfig::default().min_features_pnp.min(n as u32),
            ..ObserverConfig::default()
        };
        let mut obs = PoseObserver::new(config, dls, &points, camera).expect("valid observer");
        // The truth as prior: picks the right one of the planar PnP poses.
        obs.set_prior(c_t_o);
        obs.update(0.0, Vector6::zeros(), b_r_c, &data[0])
            .expect("initialised");
        let mut samples = Vec::with_capacity(UPDATES);
        let mut not_updated = 0;
        for k in 0..UPDATES {
            let features = &data[k % data.len()];
            let start = Instant::now();
            let result = obs.update(black_box(1.0 / 30.0), twist, b_r_c, black_box(features));
            samples.push(start.elapsed().as_nanos() as u64);
            if black_box(result.expect("valid input")).outcome != Outcome::Updated {
                not_updated += 1;
            }
        }
        let line = Summary::of(&mut samples).bench_line(
            &format!(
                "EKF update, {n:>2} features ({:>2} measurement rows)",
                2 * n
            ),
            1e3,
            "us",
            1,
        );
        println!("{line}; {not_updated} not plain predict + correct");
    }
}

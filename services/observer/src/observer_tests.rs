//! Closed-loop acceptance tests of the observer on simulated image streams
//! (thesis 4.5.5 and docs/DESIGN.md §12 (errata)).

use common::camera::CameraIntrinsics;
use common::config::{DlsConfig, ObserverConfig};
use common::geometry::{rx, ry, rz, txyz};
use nalgebra::{Isometry3, Point3, Vector3, Vector6};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

use crate::tests_support::{CONROD_M, pose_error};
use crate::{Outcome, PoseObserver, mean_camera_twist};

const RATE_HZ: f64 = 30.0;
const SIGMA_PX: f64 = 2.0;
/// 4.5.5: the target moves at 0.1 m/s along base x.
const TARGET_SPEED_M_S: f64 = 0.1;

fn dls() -> DlsConfig {
    DlsConfig {
        kappa_max: 0.02,
        eps: 0.04,
    }
}

/// One simulated run: truth as functions of time, which features are lost.
struct Run<'a> {
    points: &'a [[f64; 3]],
    b_t_o: &'a dyn Fn(f64) -> Isometry3<f64>,
    b_t_c: &'a dyn Fn(f64) -> Isometry3<f64>,
    lost: &'a dyn Fn(f64, usize) -> bool,
    /// Prior given to the observer: the true bTo perturbed.
    prior_b_t_o: Isometry3<f64>,
    duration_s: f64,
    seed: u64,
    config: ObserverConfig,
}

struct Sample {
    t_s: f64,
    position_m: f64,
    angle_rad: f64,
    /// Estimated minus true object velocity, m/s (base frame).
    velocity_m_s: Vector3<f64>,
    outcome: Outcome,
    nis_per_dof: Option<f64>,
}

fn simulate(run: &Run) -> Vec<Sample> {
    let camera = CameraIntrinsics::thesis_xc_hr70();
    let mut observer =
        PoseObserver::new(run.config.clone(), dls(), run.points, camera).expect("valid");
    let mut rng = StdRng::seed_from_u64(run.seed);
    let noise = Normal::new(0.0, SIGMA_PX).expect("sigma");
    let frames = (run.duration_s * RATE_HZ).round() as usize;
    let mut samples = Vec::with_capacity(frames + 1);
    for k in 0..=frames {
        let t = k as f64 / RATE_HZ;
        let (b_t_c, b_t_o) = ((run.b_t_c)(t), (run.b_t_o)(t));
        let c_t_o = b_t_c.inverse() * b_t_o;
        let features: Vec<Option<[f64; 2]>> = run
            .points
            .iter()
            .enumerate()
            .map(|(j, p)| {
                let uv = camera.project(&(c_t_o * Point3::from(*p)))?;
                let noisy = [
                    uv[0] + noise.sample(&mut rng),
                    uv[1] + noise.sample(&mut rng),
                ];
                (camera.visible(noisy, 0.0) && !(run.lost)(t, j)).then_some(noisy)
            })
            .collect();
        let dt = if k == 0 { 0.0 } else { 1.0 / RATE_HZ };
        if !observer.initialised() {
            observer.set_prior(b_t_c.inverse() * run.prior_b_t_o);
        }
        // The mean twist over the step, as the service computes it from the
        // model camera poses at the two exposures.
        let twist = (run.b_t_c)(t - dt);
        let twist = mean_camera_twist(&twist, &b_t_c, dt).unwrap_or_else(Vector6::zeros);
        let report = observer
            .update(dt, twist, b_t_c.rotation.to_rotation_matrix(), &features)
            .expect("valid input");
        let (position_m, angle_rad) = pose_error(&observer.c_t_o(), &c_t_o);
        // Forward difference: never straddles the instant of a forced jump.
        let h = 1e-6;
        let v_true = ((run.b_t_o)(t + h).translation.vector - b_t_o.translation.vector) / h;
        let v_est = observer.object_twist_base().fixed_rows::<3>(0).into_owned();
        samples.push(Sample {
            t_s: t,
            position_m,
            angle_rad,
            velocity_m_s: v_est - v_true,
            outcome: report.outcome,
            nis_per_dof: report.innovation.map(|i| i.nis / i.dof as f64),
        });
    }
    samples
}

fn print_curve(title: &str, samples: &[Sample]) {
    println!("{title}");
    println!("   t s   pos mm   angle deg   vx err m/s   |v err| m/s   outcome");
    for s in samples
        .iter()
        .filter(|s| (s.t_s * 2.0 - (s.t_s * 2.0).round()).abs() < 1e-9)
    {
        println!(
            "{:6.1} {:8.2} {:11.3} {:12.4} {:13.4}   {:?}",
            s.t_s,
            s.position_m * 1e3,
            s.angle_rad.to_degrees(),
            s.velocity_m_s.x,
            s.velocity_m_s.norm(),
            s.outcome
        );
    }
}

/// Worst (position m, angle rad, |vx error| m/s) over t in [from, to].
fn worst(samples: &[Sample], from_s: f64, to_s: f64) -> (f64, f64, f64) {
    samples
        .iter()
        .filter(|s| s.t_s >= from_s - 1e-9 && s.t_s <= to_s + 1e-9)
        .fold((0.0, 0.0, 0.0), |(p, a, v), s| {
            (
                p.max(s.position_m),
                a.max(s.angle_rad),
                v.max(s.velocity_m_s.x.abs()),
            )
        })
}

/// The target of 4.5.5: the conrod resting tilted, moving along base x.
fn target(t: f64) -> Isometry3<f64> {
    txyz(-0.05 + TARGET_SPEED_M_S * t, 0.45, 0.15) * rz(30f64.to_radians()) * ry(8f64.to_radians())
}

/// A camera 0.3 m from the conrod's centre, looking at it 40 deg off the
/// vertical (an oblique view: a frontal view of the nearly planar conrod
/// leaves its out-of-plane rotation poorly observable), following it like a
/// P controller (lag tau = 1 s, so the object drifts 10 cm across the
/// image) and swaying about its optical axis (+-11 deg) and its y axis
/// (+-4.6 deg).
fn following_camera(t: f64) -> Isometry3<f64> {
    camera_at(t, 0.30, 40f64.to_radians())
}

fn camera_at(t: f64, distance_m: f64, view: f64) -> Isometry3<f64> {
    let tau = 1.0;
    let lagged_x = TARGET_SPEED_M_S * (t - tau * (1.0 - (-t / tau).exp()));
    let sway_z = 0.2 * (2.0 * std::f64::consts::PI * t / 3.0).sin();
    let sway_y = 0.08 * (std::f64::consts::PI * t).sin();
    let centre = target(0.0) * Point3::new(0.04, 0.0, -0.004);
    let offset = Vector3::new(
        0.05 + lagged_x,
        -distance_m * view.sin(),
        distance_m * view.cos(),
    );
    let origin = centre.coords + offset;
    txyz(origin.x, origin.y, origin.z) * rx(std::f64::consts::PI + view) * rz(sway_z) * ry(sway_y)
}

/// The user's rough pose: 45 deg off about z and a few cm away.
fn rough_prior() -> Isometry3<f64> {
    txyz(0.03, -0.02, 0.01) * target(0.0) * rz(45f64.to_radians())
}

fn thesis_run<'a>(
    lost: &'a dyn Fn(f64, usize) -> bool,
    b_t_o: &'a dyn Fn(f64) -> Isometry3<f64>,
) -> Run<'a> {
    Run {
        points: &CONROD_M,
        b_t_o,
        b_t_c: &following_camera,
        lost,
        prior_b_t_o: rough_prior(),
        duration_s: 5.0,
        seed: 455,
        config: ObserverConfig::default(),
    }
}

#[test]
fn thesis_4_5_5_tracking_of_a_moving_target() {
    let none = |_: f64, _: usize| false;
    let samples = simulate(&thesis_run(&none, &target));
    print_curve(
        "4.5.5: conrod at 0.1 m/s, 2 px noise, P0 = I, 30 Hz",
        &samples,
    );
    assert_eq!(samples[0].outcome, Outcome::Initialised);
    assert!(
        samples
            .iter()
            .skip(1)
            .all(|s| s.outcome == Outcome::Updated),
        "no re-initialisation"
    );
    let (p, a, v) = worst(&samples, 3.0, 5.0);
    println!(
        "worst over 3-5 s: {:.2} mm, {:.3} deg, vx {:.4} m/s",
        p * 1e3,
        a.to_degrees(),
        v
    );
    assert!(
        p <= 0.005 && a <= 1f64.to_radians() && v <= 0.01,
        "{p} m, {a} rad, {v} m/s"
    );
}

#[test]
fn three_features_lost_for_a_second_stay_within_twice_the_bounds() {
    let lost = |t: f64, j: usize| (3.0..4.0).contains(&t) && [1, 4, 8].contains(&j);
    let samples = simulate(&thesis_run(&lost, &target));
    print_curve("4.5.5 with features 1, 4, 8 lost from 3 s to 4 s", &samples);
    assert!(
        samples
            .iter()
            .skip(1)
            .all(|s| s.outcome == Outcome::Updated)
    );
    let (p, a, v) = worst(&samples, 3.0, 4.0);
    println!(
        "worst over the drop: {:.2} mm, {:.3} deg, vx {:.4} m/s",
        p * 1e3,
        a.to_degrees(),
        v
    );
    assert!(
        p <= 0.010 && a <= 2f64.to_radians() && v <= 0.02,
        "{p} m, {a} rad, {v} m/s"
    );
    let (p, a, v) = worst(&samples, 4.0, 5.0);
    assert!(
        p <= 0.005 && a <= 1f64.to_radians() && v <= 0.01,
        "after: {p} m, {a} rad, {v} m/s"
    );
}

#[test]
fn vision_gone_for_half_a_second_predicts_and_recovers_without_reinitialising() {
    let lost = |t: f64, _: usize| (2.5..3.0).contains(&t);
    let samples = simulate(&thesis_run(&lost, &target));
    print_curve("all features lost from 2.5 s to 3 s", &samples);
    let predicted = samples
        .iter()
        .filter(|s| s.outcome == Outcome::Predicted)
        .count();
    assert_eq!(predicted, 15);
    assert!(samples.iter().all(|s| s.outcome != Outcome::Reinitialised));
    // Prediction with the estimated velocity keeps the pose through the gap.
    let (p, a, _) = worst(&samples, 2.5, 3.0);
    assert!(p <= 0.010 && a <= 2f64.to_radians(), "{p} m, {a} rad");
    let (p, a, v) = worst(&samples, 4.0, 5.0);
    assert!(
        p <= 0.005 && a <= 1f64.to_radians() && v <= 0.01,
        "{p} m, {a} rad, {v} m/s"
    );
}

#[test]
fn a_jump_of_the_true_pose_triggers_reinitialisation_and_recovery() {
    let jumped = |t: f64| {
        let jump = if t >= 2.0 {
            txyz(0.0, 0.05, 0.0)
        } else {
            Isometry3::identity()
        };
        jump * target(t)
    };
    let none = |_: f64, _: usize| false;
    let samples = simulate(&thesis_run(&none, &jumped));
    print_curve("object moved 5 cm along base y at 2 s", &samples);
    for s in samples.iter().filter(|s| s.t_s > 1.95 && s.t_s < 2.2) {
        let nis = s.nis_per_dof.unwrap_or(f64::NAN);
        println!(
            "{:.3} s: {:?}, {:.1} mm, NIS/dof {nis:.1}",
            s.t_s,
            s.outcome,
            s.position_m * 1e3
        );
    }
    let reinit: Vec<f64> = samples
        .iter()
        .filter(|s| s.outcome == Outcome::Reinitialised)
        .map(|s| s.t_s)
        .collect();
    println!("re-initialised at {reinit:?} s");
    assert_eq!(reinit.len(), 1, "{reinit:?}");
    assert!(
        reinit[0] >= 2.0 && reinit[0] <= 2.0 + 4.0 / RATE_HZ,
        "{reinit:?}"
    );
    let (p, a, _) = worst(&samples, 2.5, 5.0);
    assert!(p <= 0.005 && a <= 1f64.to_radians(), "{p} m, {a} rad");
    let (_, _, v) = worst(&samples, 4.5, 5.0);
    assert!(v <= 0.01, "{v} m/s");
}

/// A cube-like 3-D target spun so that the pitch of cRo passes ±90 deg
/// (4.3.5): the damped rate inverse and the angle canonicalisation keep the
/// filter finite and on track.
#[test]
fn tracks_through_gimbal_lock() {
    let cube: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [
                0.06 * f64::from(i & 1),
                0.06 * f64::from((i >> 1) & 1),
                0.06 * f64::from(i >> 2),
            ]
        })
        .collect();
    let camera_pose = txyz(0.0, 0.0, 0.4) * rx(std::f64::consts::PI);
    let static_camera = move |_: f64| camera_pose;
    // Spin about base y at 0.6 rad/s: the object x axis sweeps through the
    // optical axis, where alpha = ±90 deg.
    let spinning =
        |t: f64| Isometry3::rotation(Vector3::y() * (0.6 * t + 0.6)) * txyz(-0.03, -0.03, -0.03);
    let none = |_: f64, _: usize| false;
    let run = Run {
        points: &cube,
        b_t_o: &spinning,
        b_t_c: &static_camera,
        lost: &none,
        prior_b_t_o: spinning(0.0),
        duration_s: 4.0,
        seed: 7,
        config: ObserverConfig::default(),
    };
    let samples = simulate(&run);
    print_curve("cube spinning through gimbal lock", &samples);
    let (p, a, _) = worst(&samples, 1.0, 4.0);
    assert!(p <= 0.005 && a <= 2f64.to_radians(), "{p} m, {a} rad");
    let pitch_at_lock = (0..=120).any(|k| {
        let t = f64::from(k) / RATE_HZ;
        let c_t_o = camera_pose.inverse() * spinning(t);
        common::geometry::zyx_from_rotation(c_t_o.rotation)[1].abs() > 1.5
    });
    assert!(
        pitch_at_lock,
        "the run must pass within 4 deg of gimbal lock"
    );
}

/// Looking straight down at the nearly planar conrod its out-of-plane
/// rotation is weakly observable (PnP per frame: about 5 deg); the filter
/// still converges, to looser bounds. Documents the geometry dependence.
#[test]
fn frontal_view_converges_to_looser_bounds() {
    let frontal = |t: f64| camera_at(t, 0.35, 0.0);
    let none = |_: f64, _: usize| false;
    let mut run = thesis_run(&none, &target);
    run.b_t_c = &frontal;
    let samples = simulate(&run);
    print_curve("4.5.5 seen frontally from 0.35 m", &samples);
    let (p, a, v) = worst(&samples, 3.0, 5.0);
    println!(
        "worst over 3-5 s: {:.2} mm, {:.3} deg, vx {:.4} m/s",
        p * 1e3,
        a.to_degrees(),
        v
    );
    assert!(
        p <= 0.008 && a <= 4f64.to_radians() && v <= 0.01,
        "{p} m, {a} rad, {v} m/s"
    );
}

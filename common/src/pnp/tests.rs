use super::*;
use crate::geometry::{rotation_from_zyx, theta_r_from_rotation};
use crate::thesis::CONROD_POINTS_M;
use nalgebra::{Translation3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Conrod feature points, object frame, m (thesis Table 6.4).
fn conrod_points() -> Vec<Point3<f64>> {
    CONROD_POINTS_M.iter().map(|p| Point3::from(*p)).collect()
}

/// A standard normal sample (Box-Muller).
fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Projections of the conrod at `c_t_o` with Gaussian pixel noise of
/// `sigma_px`; a point out of the image or behind the camera is lost.
fn observe(
    c_t_o: &Isometry3<f64>,
    camera: &CameraIntrinsics,
    sigma_px: f64,
    rng: &mut impl Rng,
) -> Vec<Option<[f64; 2]>> {
    conrod_points()
        .iter()
        .map(|o_p| {
            let uv = camera.project(&(c_t_o * o_p))?;
            let noisy = [
                uv[0] + sigma_px * standard_normal(rng),
                uv[1] + sigma_px * standard_normal(rng),
            ];
            camera.visible(noisy, 0.0).then_some(noisy)
        })
        .collect()
}

/// Translation error, m, and rotation angle of the error, rad.
fn pose_error(estimate: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    let dp = (estimate.translation.vector - truth.translation.vector).norm();
    let angle = theta_r_from_rotation(estimate.rotation.inverse() * truth.rotation).norm();
    (dp, angle)
}

fn settings() -> PnpSettings {
    PnpSettings {
        max_iterations: 50,
        step_tolerance: 1e-10,
    }
}

/// The conrod 0.3-0.4 m in front of the camera, tilted up to 35 deg, any
/// turn about its normal, anywhere in the middle of the image.
fn random_truth(rng: &mut StdRng) -> Isometry3<f64> {
    let z = rng.random_range(0.3..0.4);
    Isometry3::from_parts(
        Translation3::new(
            rng.random_range(-0.06..0.02),
            rng.random_range(-0.04..0.04),
            z,
        ),
        rotation_from_zyx([
            rng.random_range(-3.1..3.1),
            rng.random_range(-0.6..0.6),
            std::f64::consts::PI + rng.random_range(-0.6..0.6),
        ]),
    )
}

/// The truth turned 45 deg about the optical axis (through the camera
/// origin, so the position is off too) plus a few cm.
fn off_guess(truth: &Isometry3<f64>, sign: f64) -> Isometry3<f64> {
    let turn = Isometry3::rotation(Vector3::z() * sign * 45f64.to_radians());
    Isometry3::translation(0.02, -0.03, 0.04) * turn * truth
}

#[test]
fn exact_projections_give_the_pose_from_a_45_degree_off_guess() {
    let cam = CameraIntrinsics::thesis_xc_hr70();
    let model = PnpModel::new(conrod_points());
    let mut rng = StdRng::seed_from_u64(81);
    let (mut worst_m, mut worst_rad): (f64, f64) = (0.0, 0.0);
    for trial in 0..50 {
        let truth = random_truth(&mut rng);
        let features = observe(&truth, &cam, 0.0, &mut rng);
        assert!(features.iter().all(|f| f.is_some()), "all in view");
        let guess = off_guess(&truth, if trial % 2 == 0 { 1.0 } else { -1.0 });
        let solution = solve(&model, &features, &cam, &[guess], &settings()).expect("solved");
        let (dp, da) = pose_error(&solution.c_t_o, &truth);
        worst_m = worst_m.max(dp);
        worst_rad = worst_rad.max(da);
        assert!(
            solution.rms_px < 1e-6,
            "trial {trial}: {} px",
            solution.rms_px
        );
    }
    println!("exact PnP: worst {worst_m:.2e} m, {worst_rad:.2e} rad");
    assert!(
        worst_m < 1e-6 && worst_rad < 1e-6,
        "{worst_m} m, {worst_rad} rad"
    );
}

#[test]
fn refine_alone_converges_from_45_degrees_about_the_line_of_sight() {
    let cam = CameraIntrinsics::thesis_xc_hr70();
    let points = conrod_points();
    let mut rng = StdRng::seed_from_u64(82);
    for _ in 0..20 {
        let truth = random_truth(&mut rng);
        let features = observe(&truth, &cam, 0.0, &mut rng);
        let centroid = PnpModel::new(points.clone()).centroid();
        let guess = turn_about_sight(&truth, &centroid, 45f64.to_radians());
        let s = refine(&guess, &points, &features, &cam, &settings()).expect("refined");
        let (dp, _) = pose_error(&s.c_t_o, &truth);
        assert!(dp < 1e-6, "{dp} m after {} iterations", s.iterations);
    }
}

#[test]
fn homography_start_alone_needs_no_prior() {
    let cam = CameraIntrinsics::thesis_xc_hr70();
    let model = PnpModel::new(conrod_points());
    let mut rng = StdRng::seed_from_u64(83);
    for _ in 0..20 {
        let truth = random_truth(&mut rng);
        let features = observe(&truth, &cam, 0.0, &mut rng);
        let start = homography_start(
            model.plane.as_ref().expect("plane"),
            &model.points,
            &features,
            &cam,
        )
        .expect("start");
        let (dp_start, _) = pose_error(&start, &truth);
        // The homography ignores the model's 8 mm out-of-plane offsets: a
        // few cm off at steep tilts (up to 5.7 cm in these 20), LM absorbs it.
        assert!(dp_start < 0.08, "near-planar start {dp_start} m off");
        let s = solve(&model, &features, &cam, &[], &settings()).expect("solved");
        let (dp, da) = pose_error(&s.c_t_o, &truth);
        assert!(dp < 1e-6 && da < 1e-6, "{dp} m, {da} rad");
    }
}

/// With 2 px noise PnP must find the reprojection-error minimum next to the
/// truth (the maximum-likelihood pose: refinement started at the truth),
/// not the other planar solution, and that pose is a few mm off.
#[test]
fn two_pixel_noise_gives_millimetres() {
    let cam = CameraIntrinsics::thesis_xc_hr70();
    let model = PnpModel::new(conrod_points());
    let mut rng = StdRng::seed_from_u64(84);
    let trials = 200;
    let mut errors_m = Vec::with_capacity(trials);
    let mut worst_deg: f64 = 0.0;
    let mut worst_gap = (0.0f64, 0.0f64);
    for trial in 0..trials {
        let truth = random_truth(&mut rng);
        let features = observe(&truth, &cam, 2.0, &mut rng);
        let guess = off_guess(&truth, 1.0);
        let s = solve(&model, &features, &cam, &[guess], &settings()).expect("solved");
        let mle = refine(&truth, &model.points, &features, &cam, &settings()).expect("refined");
        let (gap_m, gap_rad) = pose_error(&s.c_t_o, &mle.c_t_o);
        // Same minimum up to the linear Gauss-Newton tail in the flat
        // valley; the other planar minimum lies at least 2 x tilt away.
        worst_gap = (worst_gap.0.max(gap_m), worst_gap.1.max(gap_rad));
        assert!(
            gap_m < 5e-4 && gap_rad < 0.2f64.to_radians(),
            "trial {trial}: other minimum, {gap_m} m, {gap_rad} rad away"
        );
        let (dp, da) = pose_error(&s.c_t_o, &truth);
        errors_m.push(dp);
        worst_deg = worst_deg.max(da.to_degrees());
    }
    errors_m.sort_by(f64::total_cmp);
    let mean_m = errors_m.iter().sum::<f64>() / trials as f64;
    let (median_m, worst_m) = (errors_m[trials / 2], errors_m[trials - 1]);
    println!(
        "PnP, 2 px noise, {trials} poses: position mean {:.2} mm, median {:.2} mm, max {:.2} mm; angle max {worst_deg:.2} deg",
        mean_m * 1e3,
        median_m * 1e3,
        worst_m * 1e3
    );
    println!(
        "largest distance to the minimum next to the truth: {:.4} mm, {:.4} deg",
        worst_gap.0 * 1e3,
        worst_gap.1.to_degrees()
    );
    assert!(
        median_m < 0.003 && mean_m < 0.004,
        "{median_m} m median, {mean_m} m mean"
    );
}

#[test]
fn too_few_points_or_points_behind_give_none() {
    let cam = CameraIntrinsics::thesis_xc_hr70();
    let model = PnpModel::new(conrod_points());
    let truth = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.35),
        rotation_from_zyx([0.3, 0.1, 3.0]),
    );
    let mut rng = StdRng::seed_from_u64(85);
    let mut features = observe(&truth, &cam, 0.0, &mut rng);
    for f in features.iter_mut().skip(2) {
        *f = None;
    }
    assert!(solve(&model, &features, &cam, &[truth], &settings()).is_none());
    let behind = Isometry3::translation(0.0, 0.0, -0.3);
    let all = observe(&truth, &cam, 0.0, &mut rng);
    assert!(refine(&behind, &model.points, &all, &cam, &settings()).is_none());
}

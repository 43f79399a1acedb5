//! The property the tracker relies on: every visible disc's intensity
//! centroid is its feature's image position, to a small fraction of a pixel.

use super::tests::{conrod, quiet_config, random_view, true_camera};
use super::*;
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// The exact perspective image of a disc: the ellipse of the dual conic
/// C* = H diag(R^2, R^2, -1) H^T, H = K [a1 a2 c] (a1, a2 the disc axes,
/// c its centre, camera frame). Returns its centre (px) and area (px^2).
fn ellipse_of_disc(
    camera: &CameraIntrinsics,
    c_t_o: &Isometry3<f64>,
    p_o: &Point3<f64>,
    r_m: f64,
) -> ([f64; 2], f64) {
    let a1 = c_t_o.rotation * Vector3::x();
    let a2 = c_t_o.rotation * Vector3::y();
    let c = (c_t_o * p_o).coords;
    let h = camera.matrix() * Matrix3::from_columns(&[a1, a2, c]);
    let dual =
        h * Matrix3::from_diagonal(&Vector3::new(r_m * r_m, r_m * r_m, -1.0)) * h.transpose();
    let centre = [dual[(0, 2)] / dual[(2, 2)], dual[(1, 2)] / dual[(2, 2)]];
    let conic = dual.try_inverse().expect("non-degenerate ellipse");
    let upper = conic.fixed_view::<2, 2>(0, 0).determinant();
    (
        centre,
        std::f64::consts::PI * conic.determinant().abs() / upper.powf(1.5),
    )
}

/// Window half-size around a disc on its own plane, in disc radii: wide
/// enough for the anti-aliased rim, narrower than the gap to the nearest
/// conrod neighbour (12.6 mm apart, 3.1 mm lower) seen up to 30 deg off
/// its normal.
const WINDOW_RADII: f64 = 1.5;

/// Coverage-weighted centroid and area of the blob of the disc at `p_o`:
/// weights (frame - background) / (disc grey - background) over the pixels
/// whose centre ray meets the disc's plane within WINDOW_RADII radii.
fn measured_blob(
    camera: &CameraIntrinsics,
    frame: &[u8],
    background: &[u8],
    disc_grey: f64,
    c_t_o: &Isometry3<f64>,
    p_o: &Point3<f64>,
    r_m: f64,
) -> ([f64; 2], f64) {
    let centre = (c_t_o * p_o).coords;
    let normal = c_t_o.rotation * Vector3::z();
    let reach_m = WINDOW_RADII * r_m;
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for (s1, s2) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let corner = c_t_o * (p_o + Vector3::new(s1 * reach_m, s2 * reach_m, 0.0));
        let uv = camera.project(&corner).expect("in front");
        for k in 0..2 {
            lo[k] = lo[k].min(uv[k] - 1.0).max(0.0);
            hi[k] = hi[k].max(uv[k] + 1.0);
        }
    }
    let width = camera.width_px as usize;
    let (mut sum, mut su, mut sv) = (0.0, 0.0, 0.0);
    for row in lo[1].ceil() as usize..=hi[1].floor() as usize {
        for col in lo[0].ceil() as usize..=hi[0].floor() as usize {
            let [x, y] = camera.normalized_from_pixel([col as f64, row as f64]);
            let ray = Vector3::new(x, y, 1.0);
            let on_plane = ray * (normal.dot(&centre) / normal.dot(&ray)) - centre;
            if on_plane.norm() > reach_m {
                continue;
            }
            let i = row * width + col;
            let bg = f64::from(background[i]);
            let w = (f64::from(frame[i]) - bg) / (disc_grey - bg);
            sum += w;
            su += w * col as f64;
            sv += w * row as f64;
        }
    }
    ([su / sum, sv / sum], sum)
}

struct Errors {
    /// Centroid minus camera.project of the feature, px.
    to_projection: Vec<f64>,
    /// Centroid minus the exact ellipse centre, px.
    to_ellipse: Vec<f64>,
    /// |area / exact area - 1|.
    area: Vec<f64>,
}

/// Renders `poses` random views of the conrod's discs `which` (indices) and
/// measures every blob.
fn measure(
    config: &RenderConfig,
    which: &[usize],
    poses: usize,
    max_tilt_rad: f64,
    seed: u64,
) -> Errors {
    let camera = true_camera();
    let (b_t_o, all) = conrod();
    let points: Vec<Point3<f64>> = which.iter().map(|&i| all[i]).collect();
    let mut renderer = Renderer::new(&camera, config).expect("valid");
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut frame, mut background) = (
        vec![0u8; renderer.frame_len_px()],
        vec![0u8; renderer.frame_len_px()],
    );
    let mut errors = Errors {
        to_projection: vec![],
        to_ellipse: vec![],
        area: vec![],
    };
    let r_m = config.disc_radius_m;
    for _ in 0..poses {
        let b_t_c = random_view(&mut rng, &camera, &b_t_o, &points, max_tilt_rad, r_m);
        let stats = renderer
            .render(&b_t_c, &b_t_o, &points, &mut frame)
            .expect("sized");
        assert_eq!(stats.visible_features, points.len());
        renderer
            .render(&b_t_c, &b_t_o, &[], &mut background)
            .expect("sized");
        let c_t_o = b_t_c.inverse() * b_t_o;
        for p_o in &points {
            let (uv, area) = measured_blob(
                &camera,
                &frame,
                &background,
                config.disc_grey,
                &c_t_o,
                p_o,
                r_m,
            );
            let truth = camera.project(&(c_t_o * p_o)).expect("in front");
            let (centre, exact_area) = ellipse_of_disc(&camera, &c_t_o, p_o, r_m);
            errors
                .to_projection
                .push((uv[0] - truth[0]).hypot(uv[1] - truth[1]));
            errors
                .to_ellipse
                .push((uv[0] - centre[0]).hypot(uv[1] - centre[1]));
            errors.area.push((area / exact_area - 1.0).abs());
        }
    }
    errors
}

const ALL: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9];

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

#[test]
fn blob_centroids_are_the_feature_projections_within_a_tenth_of_a_pixel() {
    let e = measure(&quiet_config(), &ALL, 100, 30f64.to_radians(), 41);
    let (rms_px, max_px) = (rms(&e.to_projection), max(&e.to_projection));
    assert!(rms_px < 0.1, "RMS {rms_px} px, max {max_px} px");
}

#[test]
fn blobs_are_the_exact_perspective_images_of_the_discs() {
    // Steeper views than the tracker sees, to exercise the perspective; two
    // far-apart discs so that neighbours cannot overlap in the image.
    let e = measure(&quiet_config(), &[0, 7], 60, 60f64.to_radians(), 42);
    let (rms_px, max_px) = (rms(&e.to_ellipse), max(&e.to_ellipse));
    assert!(
        rms_px < 0.01 && max_px < 0.04,
        "RMS {rms_px} px, max {max_px} px"
    );
    // 4 x 4 sub-samples: about 0.4 % worst case (2 x 2 gives 0.85 %).
    assert!(max(&e.area) < 0.006, "area error {}", max(&e.area));
}

#[test]
fn blur_does_not_move_the_centroids() {
    let blurred = RenderConfig {
        blur_sigma_px: 1.2,
        ..quiet_config()
    };
    let e = measure(&blurred, &ALL, 10, 30f64.to_radians(), 43);
    let max_px = max(&e.to_ellipse);
    // Blur only spreads the rim into the window margin; edge rounding remains.
    assert!(max_px < 0.05, "max {max_px} px");
}

//! Renderer tests: buffers, visibility, the table, noise, reproducibility.
//! Shared fixtures (the conrod truth, look-at poses) are used by
//! `tests_centroid` too.

use super::*;
use common::geometry::pose_from_spec;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The true XC-HR70 of the conrod scenario (not the manual's: u0, v0, f differ).
pub(super) fn true_camera() -> CameraIntrinsics {
    CameraIntrinsics {
        focal_m: 0.00487,
        u0_px: 509.3,
        v0_px: 387.1,
        ..CameraIntrinsics::thesis_xc_hr70()
    }
}

/// True conrod pose and feature points of config/conrod.toml.
pub(super) fn conrod() -> (Isometry3<f64>, Vec<Point3<f64>>) {
    let b_t_o = pose_from_spec([0.13, 0.46, 0.17], "Rz(135) Ry(10)").expect("valid spec");
    let points = [
        [0.0765, 0.0305, 0.0],
        [0.0643, 0.0312, -0.0031],
        [0.0576, 0.0151, 0.0],
        [0.0538, 0.0004, 0.0],
        [0.0583, -0.0147, 0.0],
        [0.0638, -0.0313, -0.0029],
        [0.0762, -0.0308, 0.0],
        [0.0373, 0.0002, -0.0082],
        [0.0188, -0.0003, -0.0079],
        [0.0, 0.0, -0.0080],
    ];
    (
        b_t_o,
        points
            .iter()
            .map(|p| Point3::new(p[0], p[1], p[2]))
            .collect(),
    )
}

pub(super) fn quiet_config() -> RenderConfig {
    RenderConfig {
        noise_sigma_grey: 0.0,
        ..RenderConfig::default()
    }
}

/// Camera at `eye_b` looking at `target_b`, turned by `roll_rad` about its
/// optical axis.
pub(super) fn look_at(
    eye_b: Vector3<f64>,
    target_b: Vector3<f64>,
    roll_rad: f64,
) -> Isometry3<f64> {
    let z = (target_b - eye_b).normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = helper.cross(&z).normalize();
    let y = z.cross(&x);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let rotation = UnitQuaternion::from_rotation_matrix(&rotation)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll_rad);
    Isometry3::from_parts(eye_b.into(), rotation)
}

/// A random camera pose 0.12-0.5 m from the conrod, within `max_tilt_rad`
/// of its normal, aimed near its middle, with every disc (plus a margin)
/// inside the image.
pub(super) fn random_view(
    rng: &mut StdRng,
    camera: &CameraIntrinsics,
    b_t_o: &Isometry3<f64>,
    points: &[Point3<f64>],
    max_tilt_rad: f64,
    radius_m: f64,
) -> Isometry3<f64> {
    let middle_o = Point3::new(0.04, 0.0, -0.004);
    loop {
        let distance_m = rng.random_range(0.12..0.5);
        let tilt = rng.random_range(0.0..max_tilt_rad);
        let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
        let dir_o = Vector3::new(
            tilt.sin() * azimuth.cos(),
            tilt.sin() * azimuth.sin(),
            tilt.cos(),
        );
        let aim_o: Point3<f64> = middle_o
            + 0.15
                * distance_m
                * Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    0.0,
                );
        let target_b = (b_t_o * aim_o).coords;
        let eye_b = target_b + distance_m * (b_t_o.rotation * dir_o);
        let b_t_c = look_at(eye_b, target_b, rng.random_range(-3.1..3.1));
        let c_t_o = b_t_c.inverse() * b_t_o;
        let in_frame = points.iter().all(|p| {
            let p_c = c_t_o * p;
            let margin_px =
                camera.focal_m * camera.ku_px_per_m * radius_m / p_c.z.max(1e-3) * 1.5 + 3.0;
            camera
                .project(&p_c)
                .is_some_and(|uv| camera.visible(uv, margin_px))
        });
        if in_frame {
            return b_t_c;
        }
    }
}

fn straight_down(height_m: f64) -> Isometry3<f64> {
    look_at(
        Vector3::new(0.1, 0.4, height_m),
        Vector3::new(0.1, 0.4, 0.0),
        0.3,
    )
}

fn frame(renderer: &Renderer) -> Vec<u8> {
    vec![0; renderer.frame_len_px()]
}

#[test]
fn every_pixel_is_written_and_stats_count_what_is_seen() {
    let (b_t_o, points) = conrod();
    let mut renderer = Renderer::new(&true_camera(), &quiet_config()).expect("valid");
    // Sentinel: nothing in a noise-free frame of this scene is 255.
    let mut out = vec![255u8; renderer.frame_len_px()];
    let b_t_c = look_at(
        Vector3::new(0.1, 0.4, 0.6),
        (b_t_o * Point3::new(0.04, 0.0, 0.0)).coords,
        0.0,
    );
    let stats = renderer
        .render(&b_t_c, &b_t_o, &points, &mut out)
        .expect("sized");
    assert_eq!(out.iter().filter(|&&g| g == 255).count(), 0);
    assert_eq!((stats.visible_features, stats.drawn_discs), (10, 10));
    assert!(out.iter().any(|&g| g >= 225), "discs are bright");
    // Looking up: every ray misses the table.
    let up = look_at(
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.0, 0.1, 2.0),
        0.0,
    );
    let stats = renderer
        .render(&up, &b_t_o, &points, &mut out)
        .expect("sized");
    assert_eq!(stats.outside_px, out.len());
    assert!(out.iter().all(|&g| g == 40));
    let mut short = vec![0u8; 100];
    let e = renderer
        .render(&b_t_c, &b_t_o, &points, &mut short)
        .expect_err("short");
    assert_eq!(
        e,
        RenderError::BufferSize {
            expected_px: 1024 * 768,
            got_px: 100
        }
    );
}

#[test]
fn features_behind_the_camera_outside_the_frame_or_seen_from_behind_draw_nothing() {
    let camera = true_camera();
    let mut renderer = Renderer::new(&camera, &quiet_config()).expect("valid");
    let b_t_c = straight_down(0.5);
    // The object's +z toward the camera, 0.3 m below it.
    let facing = b_t_c
        * Isometry3::from_parts(
            Vector3::new(0.0, 0.0, 0.3).into(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
    let mut background = frame(&renderer);
    renderer
        .render(&b_t_c, &facing, &[], &mut background)
        .expect("sized");
    let hidden = [
        Point3::new(0.0, 0.0, 0.6),   // behind the camera (object z flipped)
        Point3::new(0.5, 0.0, 0.0),   // far left of the frame
        Point3::new(0.0, -0.3, 0.05), // far above the frame
    ];
    let mut out = frame(&renderer);
    let stats = renderer
        .render(&b_t_c, &facing, &hidden, &mut out)
        .expect("sized");
    assert_eq!((stats.visible_features, stats.drawn_discs), (0, 0));
    assert!(out == background, "hidden features changed pixels");
    // Seen from behind: the same point draws when it faces the camera only.
    let centre = [Point3::origin()];
    let stats = renderer
        .render(&b_t_c, &facing, &centre, &mut out)
        .expect("sized");
    assert_eq!((stats.visible_features, stats.drawn_discs), (1, 1));
    assert!(out != background);
    let from_behind = b_t_c * Isometry3::translation(0.0, 0.0, 0.3);
    let stats = renderer
        .render(&b_t_c, &from_behind, &centre, &mut out)
        .expect("sized");
    assert_eq!((stats.visible_features, stats.drawn_discs), (0, 0));
    assert!(out == background);
    // Cut by the border: drawn, but its centre is not in the image.
    let r_px = camera.focal_m * camera.ku_px_per_m * 0.004 / 0.3;
    let x_m = (camera.width_px as f64 - camera.u0_px + 0.5 * r_px) * 0.3
        / (camera.focal_m * camera.ku_px_per_m);
    let stats = renderer
        .render(&b_t_c, &facing, &[Point3::new(x_m, 0.0, 0.0)], &mut out)
        .expect("sized");
    assert_eq!((stats.visible_features, stats.drawn_discs), (0, 1));
}

#[test]
fn the_texture_is_fixed_to_the_table() {
    let camera = true_camera();
    let mut renderer = Renderer::new(&camera, &quiet_config()).expect("valid");
    let pose_a = straight_down(0.45);
    let pose_b = look_at(
        Vector3::new(0.16, 0.35, 0.38),
        Vector3::new(0.11, 0.41, 0.1),
        1.1,
    );
    let (mut a, mut b) = (frame(&renderer), frame(&renderer));
    renderer
        .render(&pose_a, &Isometry3::identity(), &[], &mut a)
        .expect("sized");
    renderer
        .render(&pose_b, &Isometry3::identity(), &[], &mut b)
        .expect("sized");
    let mean_abs_diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
        .sum::<f64>()
        / a.len() as f64;
    assert!(
        mean_abs_diff > 3.0,
        "the views differ in the image: {mean_abs_diff}"
    );
    let sample = |img: &[u8], uv: [f64; 2]| {
        let (c, r) = (uv[0].floor() as usize, uv[1].floor() as usize);
        let (fu, fv) = (uv[0] - c as f64, uv[1] - r as f64);
        let g = |c: usize, r: usize| f64::from(img[r * 1024 + c]);
        (1.0 - fv) * ((1.0 - fu) * g(c, r) + fu * g(c + 1, r))
            + fv * ((1.0 - fu) * g(c, r + 1) + fu * g(c + 1, r + 1))
    };
    let mut rng = StdRng::seed_from_u64(5);
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for _ in 0..2000 {
        let p_b = Point3::new(rng.random_range(0.0..0.2), rng.random_range(0.3..0.5), 0.10);
        let uv_a = camera.project(&(pose_a.inverse() * p_b));
        let uv_b = camera.project(&(pose_b.inverse() * p_b));
        if let (Some(ua), Some(ub)) = (uv_a, uv_b)
            && camera.visible(ua, 2.0)
            && camera.visible(ub, 2.0)
        {
            worst = worst.max((sample(&a, ua) - sample(&b, ub)).abs());
            compared += 1;
        }
    }
    assert!(compared > 500, "{compared}");
    assert!(
        worst < 1.5,
        "{worst} grey between the views of one table point"
    );
}

#[test]
fn noise_has_the_configured_sigma() {
    // (sigma, k, P(|g - 100| >= k)) with g = round(100 + sigma n):
    // P(|n| >= (k - 0.5) / sigma), i.e. |n| >= 2.25 and >= 2.1.
    for (sigma, k, tail) in [(2.0, 5.0, 0.024449), (5.0, 11.0, 0.035729)] {
        let config = RenderConfig {
            table_texture_contrast_grey: 0.0,
            table_grey_mean: 100.0,
            noise_sigma_grey: sigma,
            ..RenderConfig::default()
        };
        let mut renderer = Renderer::new(&true_camera(), &config).expect("valid");
        let mut out = frame(&renderer);
        renderer
            .render(&straight_down(0.4), &Isometry3::identity(), &[], &mut out)
            .expect("sized");
        let n = out.len() as f64;
        let mean = out.iter().map(|&g| f64::from(g)).sum::<f64>() / n;
        let var = out
            .iter()
            .map(|&g| (f64::from(g) - mean).powi(2))
            .sum::<f64>()
            / n;
        // Rounding adds 1/12 grey^2.
        let expected = (sigma * sigma + 1.0 / 12.0).sqrt();
        assert!((mean - 100.0).abs() < 0.02, "{mean}");
        assert!(
            (var.sqrt() - expected).abs() < 0.02 * expected,
            "{} vs {expected}",
            var.sqrt()
        );
        // Gaussian, not merely of the right variance: the tails match.
        let beyond = out
            .iter()
            .filter(|&&g| (f64::from(g) - 100.0).abs() >= k)
            .count() as f64
            / n;
        assert!((beyond / tail - 1.0).abs() < 0.05, "{beyond} vs {tail}");
    }
}

#[test]
fn the_same_seed_reproduces_the_same_frames() {
    let (b_t_o, points) = conrod();
    let camera = true_camera();
    let b_t_c = random_view(
        &mut StdRng::seed_from_u64(3),
        &camera,
        &b_t_o,
        &points,
        0.5,
        0.004,
    );
    let run = |seed: u64| {
        let config = RenderConfig {
            noise_seed: seed,
            ..RenderConfig::default()
        };
        let mut renderer = Renderer::new(&camera, &config).expect("valid");
        let (mut first, mut second) = (frame(&renderer), frame(&renderer));
        renderer
            .render(&b_t_c, &b_t_o, &points, &mut first)
            .expect("sized");
        renderer
            .render(&b_t_c, &b_t_o, &points, &mut second)
            .expect("sized");
        (first, second)
    };
    let (a1, a2) = run(11);
    let (b1, b2) = run(11);
    assert!(a1 == b1 && a2 == b2);
    assert!(a1 != a2, "fresh noise every frame");
    assert!(run(12).0 != a1);
}

#[test]
fn invalid_settings_are_refused_with_the_key() {
    let bad = RenderConfig {
        supersampling: 0,
        ..RenderConfig::default()
    };
    let e = Renderer::new(&true_camera(), &bad).expect_err("bad");
    assert!(e.contains("truth.render.supersampling"), "{e}");
    let camera = CameraIntrinsics {
        focal_m: -1.0,
        ..true_camera()
    };
    assert!(Renderer::new(&camera, &RenderConfig::default()).is_err());
}

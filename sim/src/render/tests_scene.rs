//! Renderer tests of the clutter: solids and their depth test, shading, the
//! object's body, hidden features, distractors, the lighting gain, and the
//! conrod-cluttered scenario's start view (saved as a PNG when
//! `CAVS_RENDER_PNG_DIR` names a directory).

use std::path::Path;

use super::tests::{conrod, look_at, quiet_config, true_camera};
use super::*;
use common::config::{CollisionConfig, Scenario};
use common::robot::ArmModel;
use nalgebra::Vector3;

fn solid(name: &str, centre_b: [f64; 3], half_m: [f64; 3], grey: f64) -> SolidBox {
    SolidBox {
        name: name.into(),
        pose: Isometry3::translation(centre_b[0], centre_b[1], centre_b[2]),
        half_extents_m: half_m.into(),
        grey,
    }
}

fn scene_of(obstacles: Vec<SolidBox>) -> Scene {
    Scene {
        obstacles,
        distractors: Vec::new(),
    }
}

/// Grey at image point (u, v) of a frame.
fn grey_at(frame: &[u8], camera: &CameraIntrinsics, uv: [f64; 2]) -> u8 {
    let (col, row) = (uv[0].round() as usize, uv[1].round() as usize);
    frame[row * camera.width_px as usize + col]
}

fn project(camera: &CameraIntrinsics, b_t_c: &Isometry3<f64>, p_b: [f64; 3]) -> [f64; 2] {
    camera
        .project(&(b_t_c.inverse() * Point3::from(p_b)))
        .expect("in front")
}

/// Straight down from 0.3 m above the table at (0.1, 0.4).
fn overhead() -> Isometry3<f64> {
    look_at(
        Vector3::new(0.1, 0.4, 0.4),
        Vector3::new(0.1, 0.4, 0.1),
        0.0,
    )
}

#[test]
fn the_nearest_surface_wins_whatever_the_order_and_faces_are_shaded() {
    let camera = true_camera();
    let low = solid("low", [0.1, 0.4, 0.12], [0.05, 0.05, 0.02], 100.0);
    let high = solid("high", [0.12, 0.4, 0.15], [0.02, 0.02, 0.01], 200.0);
    let b_t_c = overhead();
    let (b_t_o, points) = conrod();
    let mut frames = Vec::new();
    for order in [vec![low.clone(), high.clone()], vec![high, low]] {
        let mut r =
            Renderer::with_scene(&camera, &quiet_config(), scene_of(order)).expect("renderer");
        let mut out = vec![0u8; r.frame_len_px()];
        // The conrod far off to the side: only the boxes and the table.
        let away = Isometry3::translation(2.0, 0.0, 0.0) * b_t_o;
        let stats = r.render(&b_t_c, &away, &points, &mut out).expect("render");
        assert!(stats.solid_px > 10_000, "{stats:?}");
        frames.push(out);
    }
    assert_eq!(frames[0], frames[1]);
    let frame = &frames[0];
    // Top faces take exactly their grey: the high box over the low one.
    assert_eq!(
        grey_at(frame, &camera, project(&camera, &b_t_c, [0.12, 0.4, 0.16])),
        200
    );
    assert_eq!(
        grey_at(frame, &camera, project(&camera, &b_t_c, [0.07, 0.4, 0.14])),
        100
    );
    // Beside the boxes: the textured table (mean 90 +- 25), not a box grey.
    let table = grey_at(frame, &camera, project(&camera, &b_t_c, [0.1, 0.5, 0.1]));
    assert!((60..=120).contains(&table), "{table}");
    // Lambert: a side face of the high box seen from an oblique camera is
    // darker than its top, by the documented light.
    let side_normal = Vector3::new(1.0, 0.0, 0.0);
    let light = Vector3::from(LIGHT_TOWARD_B).normalize();
    let lambert = |c: f64| AMBIENT_FRACTION + (1.0 - AMBIENT_FRACTION) * c.max(0.0);
    let want = 200.0 * lambert(side_normal.dot(&light)) / lambert(light.z);
    let oblique = look_at(
        Vector3::new(0.4, 0.4, 0.25),
        Vector3::new(0.12, 0.4, 0.15),
        0.0,
    );
    let mut r = Renderer::with_scene(
        &camera,
        &quiet_config(),
        scene_of(vec![solid(
            "high",
            [0.12, 0.4, 0.15],
            [0.02, 0.02, 0.01],
            200.0,
        )]),
    )
    .expect("renderer");
    let mut out = vec![0u8; r.frame_len_px()];
    r.render(
        &oblique,
        &Isometry3::translation(2.0, 0.0, 0.0),
        &points,
        &mut out,
    )
    .expect("render");
    let side = grey_at(&out, &camera, project(&camera, &oblique, [0.14, 0.4, 0.15]));
    assert!((f64::from(side) - want).abs() <= 0.5, "{side} vs {want}");
}

#[test]
fn a_box_over_a_feature_hides_it_and_the_table_hides_what_is_below_it() {
    let camera = true_camera();
    let (b_t_o, points) = conrod();
    let feature_b = b_t_o * points[3];
    let b_t_c = look_at(
        feature_b.coords + Vector3::new(0.0, 0.0, 0.33),
        feature_b.coords,
        0.3,
    );
    // A 16 mm plate 5 cm above feature 3 (its shadow on the conrod 19 mm
    // wide: the neighbours 15 mm away stay in view), and a box wholly under
    // the table.
    let plate = solid(
        "plate",
        [feature_b.x, feature_b.y, feature_b.z + 0.05],
        [0.008, 0.008, 0.002],
        150.0,
    );
    let buried = solid("buried", [0.0, 0.46, 0.05], [0.05, 0.05, 0.02], 250.0);
    let mut r = Renderer::with_scene(&camera, &quiet_config(), scene_of(vec![plate, buried]))
        .expect("renderer");
    let mut out = vec![0u8; r.frame_len_px()];
    let stats = r.render(&b_t_c, &b_t_o, &points, &mut out).expect("render");
    assert_eq!(
        (stats.visible_features, stats.occluded_features),
        (9, 1),
        "{stats:?}"
    );
    assert_eq!(r.visibility()[3], FeatureVisibility::Occluded);
    let uv = project(&camera, &b_t_c, feature_b.coords.into());
    assert_eq!(grey_at(&out, &camera, uv), 150);
    // The buried box never shows: no pixel of its grey.
    assert!(out.iter().all(|&g| g != 250));
    // Its neighbour, not under the plate, is drawn.
    let other = project(&camera, &b_t_c, (b_t_o * points[9]).coords.into());
    assert_eq!(grey_at(&out, &camera, other), 230);
}

/// The quiet defaults with the conrod-cluttered body (parsed: the body's
/// type is not re-exported by `common::config`).
fn body_config() -> RenderConfig {
    let text = "frame_rate_hz = 30.0\ndisc_radius_m = 0.004\ndisc_grey = 230.0\n\
        table_height_m = 0.10\ntable_grey_mean = 90.0\ntable_texture_contrast_grey = 25.0\n\
        table_texture_cell_m = 0.08\ntable_texture_seed = 7\noutside_grey = 40.0\n\
        noise_sigma_grey = 0.0\nnoise_seed = 1\nblur_sigma_px = 0.0\nsupersampling = 4\n\
        object_body = { center_m = [0.038, 0.0, -0.0115], half_extents_m = [0.046, 0.037, 0.003], grey = 60.0 }\n";
    let parsed: RenderConfig =
        common::config::parse_toml(Path::new("body.toml"), text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        RenderConfig {
            object_body: None,
            ..parsed.clone()
        },
        quiet_config()
    );
    parsed
}

#[test]
fn features_on_the_body_are_drawn_and_hidden_ones_show_the_body() {
    let camera = true_camera();
    let (b_t_o, points) = conrod();
    let b_t_c = look_at(
        Vector3::new(0.2, 0.4, 0.45),
        Vector3::new(0.13, 0.46, 0.17),
        0.3,
    );
    let mut r = Renderer::new(&camera, &body_config()).expect("renderer");
    let mut out = vec![0u8; r.frame_len_px()];
    let hidden: Vec<bool> = (0..points.len()).map(|i| i == 8).collect();
    let frame = FrameInput {
        b_t_c: &b_t_c,
        b_t_o: &b_t_o,
        object_points_o: &points,
        hidden: &hidden,
        time_s: 0.0,
    };
    let stats = r.render_frame(&frame, &mut out).expect("render");
    assert_eq!(
        (
            stats.visible_features,
            stats.hidden_features,
            stats.occluded_features
        ),
        (9, 1, 0),
        "{stats:?}"
    );
    for (i, p) in points.iter().enumerate() {
        let uv = project(&camera, &b_t_c, (b_t_o * p).coords.into());
        let g = grey_at(&out, &camera, uv);
        if i == 8 {
            // The body's top face, tilted 10 deg: close to its grey 60.
            assert!((50..=70).contains(&g), "hidden {i}: {g}");
            assert_eq!(r.visibility()[i], FeatureVisibility::Hidden);
        } else {
            assert_eq!(g, 230, "feature {i} self-occluded");
        }
    }
}

#[test]
fn the_lighting_gain_scales_the_image_before_quantisation() {
    let camera = true_camera();
    let (b_t_o, points) = conrod();
    let b_t_c = look_at(
        Vector3::new(0.2, 0.4, 0.45),
        Vector3::new(0.13, 0.46, 0.17),
        0.3,
    );
    let config = RenderConfig {
        lighting_drift_fraction: 0.3,
        lighting_drift_period_s: 8.0,
        ..body_config()
    };
    let mut r = Renderer::new(&camera, &config).expect("renderer");
    let mut frames = Vec::new();
    for time_s in [0.0, 2.0, 6.0] {
        let mut out = vec![0u8; r.frame_len_px()];
        let frame = FrameInput {
            b_t_c: &b_t_c,
            b_t_o: &b_t_o,
            object_points_o: &points,
            hidden: &[],
            time_s,
        };
        r.render_frame(&frame, &mut out).expect("render");
        frames.push(out);
    }
    for (k, gain) in [(1, 1.3), (2, 0.7)] {
        let worst = frames[0]
            .iter()
            .zip(&frames[k])
            .map(|(&a, &b)| (f64::from(a) * gain).min(255.0) - f64::from(b))
            .fold(0.0, |w: f64, d| w.max(d.abs()));
        // Rounding of both frames: at most 0.5 + 0.5 gain.
        assert!(worst <= 0.5 + 0.5 * gain + 1e-9, "gain {gain}: {worst}");
    }
    let count = |f: &[u8], g: u8| f.iter().filter(|&&p| p == g).count();
    assert!(count(&frames[1], 255) > 1000, "+30 %: the discs saturate");
    assert!(count(&frames[2], 161) > 1000, "-30 %: discs at 0.7 x 230");
}

/// The conrod-cluttered scenario at its start pose.
fn cluttered_start() -> (Scenario, Isometry3<f64>, Isometry3<f64>, Vec<Point3<f64>>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/conrod-cluttered.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let truth = &scenario.truth;
    let e_t_c = truth.e_t_c.to_isometry().expect("pose");
    let b_t_o = truth.object_pose.to_isometry().expect("pose");
    let b_t_c = ArmModel::crs_a465().camera_pose(&scenario.robot.q_start_rad, &e_t_c);
    let points = truth
        .object_points_m
        .iter()
        .map(|p| Point3::from(*p))
        .collect();
    (scenario, b_t_c, b_t_o, points)
}

#[test]
fn the_cluttered_start_view_shows_every_feature_solids_and_distractors() {
    let (scenario, b_t_c, b_t_o, points) = cluttered_start();
    let truth = &scenario.truth;
    let collision: &CollisionConfig = truth
        .collision
        .as_ref()
        .unwrap_or(&scenario.model.collision);
    let scene = Scene::from_collision(collision, &truth.render).expect("scene");
    assert_eq!(scene.obstacles.len(), 4);
    let distractors = scene.distractors.clone();
    let mut r = Renderer::with_scene(&truth.camera, &truth.render, scene).expect("renderer");
    let mut out = vec![0u8; r.frame_len_px()];
    let frame = FrameInput {
        b_t_c: &b_t_c,
        b_t_o: &b_t_o,
        object_points_o: &points,
        hidden: &[],
        time_s: 0.0,
    };
    let stats = r.render_frame(&frame, &mut out).expect("render");
    assert_eq!(stats.visible_features, points.len(), "{stats:?}");
    assert!(stats.solid_px > 50_000, "{stats:?}");
    // Distractors in the image and not hidden behind something.
    let camera = truth.camera;
    let shown = distractors
        .iter()
        .filter(|d| {
            let uv =
                camera.project(&(b_t_c.inverse() * Point3::from(d.b_t_disc.translation.vector)));
            uv.is_some_and(|uv| camera.visible(uv, 20.0) && grey_at(&out, &camera, uv) > 200)
        })
        .count();
    assert!(shown >= 3, "{shown} distractors in view");
    assert!(stats.drawn_discs >= points.len() + shown, "{stats:?}");
    if let Some(dir) = std::env::var_os("CAVS_RENDER_PNG_DIR") {
        let file = Path::new(&dir).join("conrod-cluttered-start.png");
        common::image_io::write_grey_png(&file, camera.width_px, camera.height_px, &out)
            .unwrap_or_else(|e| panic!("{e}"));
        eprintln!("wrote {}", file.display());
    }
}

//! Tests of `[truth.render]` parsing and validation.

use super::*;

/// The [truth.render] table recommended for the scenario files.
const SNIPPET: &str = "\
frame_rate_hz = 30.0
disc_radius_m = 0.004
disc_grey = 230.0
table_height_m = 0.10
table_grey_mean = 90.0
table_texture_contrast_grey = 25.0
table_texture_cell_m = 0.08
table_texture_seed = 7
outside_grey = 40.0
noise_sigma_grey = 2.0
noise_seed = 1
blur_sigma_px = 0.0
supersampling = 4
";

fn check(config: &RenderConfig) -> Result<(), ConfigError> {
    config.validate(Path::new("s.toml"), "truth.render")
}

#[test]
fn recommended_snippet_parses_to_the_default_and_validates() {
    let parsed: RenderConfig = toml::from_str(SNIPPET).expect("snippet parses");
    assert_eq!(parsed, RenderConfig::default());
    assert!(check(&parsed).is_ok());
}

#[test]
fn clutter_keys_parse_and_default_to_off() {
    let parsed: RenderConfig = toml::from_str(&format!(
        "{SNIPPET}draw_obstacles = true\nobstacle_grey = 100.0\n\
         object_body = {{ center_m = [0.04, 0.0, -0.0115], half_extents_m = [0.046, 0.037, 0.003], grey = 60.0 }}\n\
         distractors_per_obstacle = 3\nlighting_drift_fraction = 0.3\nlighting_drift_period_s = 8.0\n"
    ))
    .expect("clutter parses");
    assert!(parsed.draw_obstacles && parsed.distractors_per_obstacle == 3);
    assert_eq!(parsed.object_body.as_ref().map(|b| b.grey), Some(60.0));
    assert!(check(&parsed).is_ok());
    // g(T/4) = 1 + A, g(3T/4) = 1 - A; off: 1 at any time.
    assert!((parsed.lighting_gain(2.0) - 1.3).abs() < 1e-12);
    assert!((parsed.lighting_gain(6.0) - 0.7).abs() < 1e-12);
    assert_eq!(RenderConfig::default().lighting_gain(2.0), 1.0);
    let typo = format!(
        "{SNIPPET}object_body = {{ center_m = [0.0, 0.0, 0.0], half_extent_m = [0.1, 0.1, 0.1], grey = 9.0 }}\n"
    );
    assert!(toml::from_str::<RenderConfig>(&typo).is_err());
}

#[test]
fn out_of_range_clutter_names_the_full_key() {
    let body = |half: f64| BodyBox {
        center_m: [0.0; 3],
        half_extents_m: [0.01, half, 0.01],
        grey: 60.0,
    };
    let cases: [(&str, RenderConfig); 4] = [
        (
            "lighting_drift_fraction",
            RenderConfig {
                lighting_drift_fraction: 1.0,
                ..RenderConfig::default()
            },
        ),
        (
            "lighting_drift_period_s",
            RenderConfig {
                lighting_drift_period_s: 0.0,
                ..RenderConfig::default()
            },
        ),
        (
            "object_body.half_extents_m[1]",
            RenderConfig {
                object_body: Some(body(0.0)),
                ..RenderConfig::default()
            },
        ),
        (
            "distractors_per_obstacle",
            RenderConfig {
                distractors_per_obstacle: 1000,
                ..RenderConfig::default()
            },
        ),
    ];
    for (name, config) in cases {
        let e = check(&config).expect_err(name);
        assert_eq!(e.key, format!("truth.render.{name}"), "{e}");
        assert!(e.message.contains("expected"), "{e}");
    }
}

#[test]
fn unknown_and_missing_keys_are_errors() {
    let extra = format!("{SNIPPET}gamma = 1.0\n");
    assert!(toml::from_str::<RenderConfig>(&extra).is_err());
    let missing = SNIPPET.replace("noise_seed = 1\n", "");
    assert!(toml::from_str::<RenderConfig>(&missing).is_err());
}

#[test]
fn out_of_range_values_name_the_key_and_the_range() {
    let cases: [(&str, RenderConfig); 6] = [
        (
            "disc_radius_m",
            RenderConfig {
                disc_radius_m: 0.0,
                ..RenderConfig::default()
            },
        ),
        (
            "noise_sigma_grey",
            RenderConfig {
                noise_sigma_grey: -1.0,
                ..RenderConfig::default()
            },
        ),
        (
            "blur_sigma_px",
            RenderConfig {
                blur_sigma_px: f64::NAN,
                ..RenderConfig::default()
            },
        ),
        (
            "supersampling",
            RenderConfig {
                supersampling: 0,
                ..RenderConfig::default()
            },
        ),
        (
            "table_texture_contrast_grey",
            RenderConfig {
                table_grey_mean: 240.0,
                table_texture_contrast_grey: 20.0,
                ..RenderConfig::default()
            },
        ),
        (
            "frame_rate_hz",
            RenderConfig {
                frame_rate_hz: 0.0,
                ..RenderConfig::default()
            },
        ),
    ];
    for (name, config) in cases {
        let e = check(&config).expect_err(name);
        assert_eq!(e.key, format!("truth.render.{name}"), "{e}");
        assert!(e.message.contains("expected"), "{e}");
        assert!(!e.to_string().contains('\n'), "{e}");
    }
}

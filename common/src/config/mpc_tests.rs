//! Tests of `[model.mpc]` parsing and validation.

use super::*;

#[test]
fn default_is_valid_and_toml_round_trips() {
    let d = MpcConfig::default();
    assert!(d.validate(Path::new("x.toml"), "model.mpc").is_ok());
    let text = "horizon_np = 10\nhorizon_nc = 1\ndt_s = 0.1\nq_weight = 1.0\n\
        w_weight = 10000.0\nsqp_max_iterations = 3\nfov_margin_px = 20.0\n\
        fov_slack_penalty = 1e6\nconvergence_rms_px = 0.5\nconvergence_hold_s = 1.0\n\
        refresh_pose_from_observer = true\nvision_timeout_s = 0.5\n";
    let parsed: MpcConfig = toml::from_str(text).expect("parses");
    assert_eq!(parsed, d);
    assert!(toml::from_str::<MpcConfig>(&format!("{text}bogus = 1\n")).is_err());
    // A file written before the vision-interruption keys gets their defaults.
    assert_eq!(
        (
            parsed.vision_min_features,
            parsed.vision_coast_s,
            parsed.vision_coast_velocity_scale,
            parsed.vision_search_s,
            parsed.vision_search_velocity_scale,
            parsed.vision_search_history_s
        ),
        (1, 1.0, 0.5, 5.0, 0.25, 10.0)
    );
    let back: MpcConfig = toml::from_str(&toml::to_string(&d).expect("encodes")).expect("parses");
    assert_eq!(back, d);
}

#[test]
fn a_named_tuning_fills_the_horizon_and_weights_and_keys_refine_it() {
    let cavs: MpcConfig = toml::from_str("tuning = \"cavs\"\n").expect("parses");
    assert_eq!(
        (
            cavs.horizon_np,
            cavs.w_weight,
            cavs.dt_s,
            cavs.sqp_max_iterations
        ),
        (5, 100.0, 0.1, 2)
    );
    let refined: MpcConfig =
        toml::from_str("tuning = \"cavs\"\nw_weight = 50.0\n").expect("parses");
    assert_eq!((refined.horizon_np, refined.w_weight), (5, 50.0));
    let thesis: MpcConfig = toml::from_str("").expect("parses");
    assert_eq!(thesis, MpcConfig::default());
    assert_eq!((thesis.horizon_np, thesis.w_weight), (10, 10_000.0));
    let e = toml::from_str::<MpcConfig>("tuning = \"fast\"\n").expect_err("unknown");
    assert!(
        e.to_string().contains("expected one of cavs, thesis-6.9.1"),
        "{e}"
    );
}

#[test]
fn rejects_nc_above_np_and_bad_dt() {
    let file = Path::new("x.toml");
    let bad = MpcConfig {
        horizon_nc: 11,
        ..MpcConfig::default()
    };
    let e = bad.validate(file, "model.mpc").expect_err("nc > np");
    assert!(format!("{e}").contains("model.mpc.horizon_nc"), "{e}");
    let bad = MpcConfig {
        dt_s: 0.0,
        ..MpcConfig::default()
    };
    assert!(bad.validate(file, "model.mpc").is_err());
    let bad = MpcConfig {
        fov_slack_penalty: f64::NAN,
        ..MpcConfig::default()
    };
    assert!(bad.validate(file, "model.mpc").is_err());
}

/// A key and an edit that puts it out of range.
type BadEdit = (&'static str, fn(&mut MpcConfig));

#[test]
fn vision_interruption_keys_are_range_checked_by_full_key() {
    let file = Path::new("x.toml");
    let cases: [BadEdit; 7] = [
        ("model.mpc.vision_coast_s", |c| c.vision_coast_s = -0.1),
        ("model.mpc.vision_search_s", |c| {
            c.vision_search_s = f64::NAN
        }),
        ("model.mpc.vision_search_history_s", |c| {
            c.vision_search_history_s = f64::INFINITY
        }),
        ("model.mpc.vision_coast_velocity_scale", |c| {
            c.vision_coast_velocity_scale = 0.0
        }),
        ("model.mpc.vision_search_velocity_scale", |c| {
            c.vision_search_velocity_scale = 1.5
        }),
        ("model.mpc.vision_min_features", |c| {
            c.vision_min_features = 0
        }),
        ("model.mpc.vision_min_features", |c| {
            c.vision_min_features = 33
        }),
    ];
    for (key, spoil) in cases {
        let mut bad = MpcConfig::default();
        spoil(&mut bad);
        let e = bad.validate(file, "model.mpc").expect_err(key);
        assert!(format!("{e}").contains(key), "{key}: {e}");
    }
    // The ends of the ranges are allowed: no coast, no search, full speed.
    let edge = MpcConfig {
        vision_coast_s: 0.0,
        vision_search_s: 0.0,
        vision_coast_velocity_scale: 1.0,
        vision_search_velocity_scale: 1.0,
        ..MpcConfig::default()
    };
    assert!(edge.validate(file, "model.mpc").is_ok());
    let parsed: MpcConfig =
        toml::from_str("vision_coast_s = 0.25\nvision_search_velocity_scale = 0.1\n")
            .expect("parses");
    assert_eq!(
        (parsed.vision_coast_s, parsed.vision_search_velocity_scale),
        (0.25, 0.1)
    );
}

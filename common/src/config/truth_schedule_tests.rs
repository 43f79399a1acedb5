//! `[truth.object_motion]` and `[truth.faults]`: what parses, and that every
//! bad value is reported under its full key.

use std::path::Path;

use super::*;

fn conrod_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/conrod.toml");
    std::fs::read_to_string(path).expect("config/conrod.toml")
}

/// conrod.toml with `tables` inserted as sub-tables of `[truth]`.
fn with_tables(tables: &str) -> Result<Scenario, ConfigError> {
    let text = conrod_text();
    assert!(text.contains("[truth.camera]"), "fixture");
    let edited = text.replacen("[truth.camera]", &format!("{tables}\n[truth.camera]"), 1);
    Scenario::parse(Path::new("edited.toml"), &edited)
}

fn error(tables: &str) -> ConfigError {
    with_tables(tables).expect_err("must be rejected")
}

const TWO_SEGMENTS: &str = "[truth.object_motion]\nsegments = [\n\
    { start_s = 1.0, duration_s = 2.0, velocity_m_s = [0.01, 0.0, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.1] },\n\
    { start_s = 3.0, duration_s = 1.5, velocity_m_s = [0.0, -0.02, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.0] },\n]\n";

#[test]
fn absent_tables_mean_a_still_object_and_no_faults() {
    let s = with_tables("").expect("conrod");
    assert!(s.truth.object_motion.is_none());
    assert_eq!(s.truth.faults, FaultConfig::default());
    assert_eq!(s.truth.faults.frame_drop_probability, 0.0);
}

#[test]
fn motion_segments_parse_in_order() {
    let s = with_tables(TWO_SEGMENTS).expect("valid motion");
    let m = s.truth.object_motion.expect("present");
    assert_eq!(m.segments.len(), 2);
    assert_eq!(m.segments[0].velocity_m_s, [0.01, 0.0, 0.0]);
    assert_eq!(m.segments[0].end_s(), 3.0);
    assert!(m.segments[1].is_moving());
    assert_eq!(m.segments[1].angular_velocity_rad_s, [0.0; 3]);
}

#[test]
fn bad_motion_values_name_segment_and_key() {
    let seg = |start: &str, duration: &str, v: &str| {
        format!(
            "[truth.object_motion]\nsegments = [\n\
             {{ start_s = 0.0, duration_s = 1.0, velocity_m_s = [0.0, 0.0, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.0] }},\n\
             {{ start_s = {start}, duration_s = {duration}, velocity_m_s = {v}, angular_velocity_rad_s = [0.0, 0.0, 0.0] }},\n]\n"
        )
    };
    let e = error(&seg("2.0", "-1.0", "[0.0, 0.0, 0.0]"));
    assert_eq!(e.key, "truth.object_motion.segments[1].duration_s", "{e}");
    assert!(e.message.contains("-1"), "{e}");
    let e = error(&seg("2.0", "1.0", "[0.0, nan, 0.0]"));
    assert_eq!(
        e.key, "truth.object_motion.segments[1].velocity_m_s[1]",
        "{e}"
    );
    let e = error(&seg("2.0", "inf", "[0.0, 0.0, 0.0]"));
    assert_eq!(e.key, "truth.object_motion.segments[1].duration_s", "{e}");
    let e = error(&seg("-0.5", "1.0", "[0.0, 0.0, 0.0]"));
    assert_eq!(e.key, "truth.object_motion.segments[1].start_s", "{e}");
    // Overlap with segment 0, which ends at 1 s.
    let e = error(&seg("0.5", "1.0", "[0.0, 0.0, 0.0]"));
    assert_eq!(e.key, "truth.object_motion.segments[1].start_s", "{e}");
    assert!(e.message.contains("segments[0]"), "{e}");
    // Back to back is fine.
    with_tables(&seg("1.0", "1.0", "[0.0, 0.0, 0.0]")).expect("touching segments");
    let e = error(
        "[truth.object_motion]\nsegments = [{ start_s = 0.0, duration_s = 1.0, \
         velocity_m_s = [0.0, 0.0, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.0], spin = 1 }]\n",
    );
    assert!(e.to_string().contains("spin"), "{e}");
}

#[test]
fn faults_parse_with_every_key_optional() {
    let s = with_tables(
        "[truth.faults]\nframe_drop_probability = 0.1\nseed = 9\n\
         occlusions = [{ start_s = 2.0, duration_s = 1.0, features = [0, 9] }]\n\
         delay_spikes = [{ start_s = 1.0, duration_s = 0.5, delay_ms = 120.0 }]\n",
    )
    .expect("valid faults");
    let f = &s.truth.faults;
    assert_eq!(f.frame_drop_probability, 0.1);
    assert_eq!(f.seed, 9);
    assert!(f.frame_drop_windows.is_empty());
    assert_eq!(f.occlusions[0].features, vec![0, 9]);
    assert_eq!(f.delay_spikes[0].delay_ms, 120.0);
}

#[test]
fn bad_fault_values_name_the_key() {
    let e = error("[truth.faults]\nframe_drop_probability = 1.0\n");
    assert_eq!(e.key, "truth.faults.frame_drop_probability", "{e}");
    assert!(e.message.contains("[0, 1)"), "{e}");
    let e = error("[truth.faults]\nframe_drop_probability = nan\n");
    assert_eq!(e.key, "truth.faults.frame_drop_probability", "{e}");
    let e = error(
        "[truth.faults]\nframe_drop_windows = [{ start_s = 1.0, duration_s = 1.0 }, \
         { start_s = -2.0, duration_s = 1.0 }]\n",
    );
    assert_eq!(e.key, "truth.faults.frame_drop_windows[1].start_s", "{e}");
    let e = error("[truth.faults]\nframe_drop_windows = [{ start_s = 1.0, duration_s = 0.0 }]\n");
    assert_eq!(
        e.key, "truth.faults.frame_drop_windows[0].duration_s",
        "{e}"
    );
    // conrod has 10 truth points: index 10 does not exist.
    let e = error(
        "[truth.faults]\nocclusions = [{ start_s = 0.0, duration_s = 1.0, features = [3, 10] }]\n",
    );
    assert_eq!(e.key, "truth.faults.occlusions[0].features[1]", "{e}");
    assert!(e.message.contains("below 10"), "{e}");
    let e = error(
        "[truth.faults]\nocclusions = [{ start_s = 0.0, duration_s = 1.0, features = [] }]\n",
    );
    assert_eq!(e.key, "truth.faults.occlusions[0].features", "{e}");
    let e = error(
        "[truth.faults]\nocclusions = [{ start_s = 0.0, duration_s = 1.0, features = [-1] }]\n",
    );
    assert!(e.key.contains("truth.faults.occlusions"), "{e}");
    for delay in ["0.0", "1000.0", "-5.0", "nan"] {
        let e = error(&format!(
            "[truth.faults]\ndelay_spikes = [{{ start_s = 0.0, duration_s = 1.0, delay_ms = {delay} }}]\n"
        ));
        assert_eq!(
            e.key, "truth.faults.delay_spikes[0].delay_ms",
            "{delay}: {e}"
        );
    }
    let e = error("[truth.faults]\nframe_drop_probabilty = 0.1\n");
    assert!(e.to_string().contains("frame_drop_probabilty"), "{e}");
}

#[test]
fn motion_and_faults_survive_a_toml_round_trip() {
    let s = with_tables(&format!(
        "{TWO_SEGMENTS}[truth.faults]\nseed = 3\n\
         frame_drop_windows = [{{ start_s = 0.5, duration_s = 0.25 }}]\n"
    ))
    .expect("valid");
    let text = toml::to_string(&s).expect("encodes");
    let back = Scenario::parse(Path::new("round.toml"), &text).expect("parses back");
    assert_eq!(back.truth.object_motion, s.truth.object_motion);
    assert_eq!(back.truth.faults, s.truth.faults);
    assert_eq!(back.truth.faults.frame_drop_windows[0].duration_s, 0.25);
}

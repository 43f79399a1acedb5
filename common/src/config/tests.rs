use std::path::{Path, PathBuf};

use super::*;

fn conrod_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/conrod.toml")
}

fn conrod_text() -> String {
    std::fs::read_to_string(conrod_path()).expect("config/conrod.toml")
}

fn parse_edit(from: &str, to: &str) -> ConfigError {
    let text = conrod_text();
    assert!(
        text.contains(from),
        "fixture text `{from}` not in conrod.toml"
    );
    Scenario::parse(Path::new("edited.toml"), &text.replacen(from, to, 1)).expect_err("must fail")
}

#[test]
fn shipped_scenarios_load_and_validate() {
    for name in ["conrod.toml", "sim65.toml", "conrod-rough.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../config")
            .join(name);
        let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.model.object_points_m.len(), 10, "{name}");
    }
}

#[test]
fn conrod_carries_the_thesis_numbers() {
    let s = Scenario::parse(&conrod_path(), &conrod_text()).expect("conrod");
    assert_eq!(s.robot.q_max_rad[2], 0.4189);
    assert_eq!(s.robot.velocity_scale, 0.05);
    assert!((s.robot.scaled_qd_max_rad_s()[0] - 0.157).abs() < 1e-12);
    assert_eq!(s.model.camera.focal_m, 0.0048);
    assert_eq!(s.model.object_points_m[7], [0.037, 0.0, -0.008]);
    let rough = s.model.object_pose.to_isometry().expect("pose");
    assert!((rough.translation.vector - nalgebra::Vector3::new(0.10, 0.40, 0.15)).norm() < 1e-12);
}

#[test]
fn unknown_key_names_file_and_key_on_one_line() {
    let e = parse_edit(
        "velocity_scale = 0.05",
        "velocity_scale = 0.05\nvelocity_scael = 0.1",
    );
    let line = e.to_string();
    assert!(line.starts_with("edited.toml"), "{line}");
    assert!(line.contains("velocity_scael"), "{line}");
    assert!(line.contains("robot"), "{line}");
    assert!(!line.contains('\n'), "{line}");
}

#[test]
fn joint_limit_list_of_wrong_length_names_the_key() {
    let e = parse_edit(
        "q_min_rad = [-2.9845, 0.0, -3.5605, -3.1416, -1.8151, -3.1416]",
        "q_min_rad = [-2.9845, 0.0, -3.5605, -3.1416, -1.8151]",
    );
    assert_eq!(e.key, "robot.q_min_rad", "{e}");
    assert!(e.message.contains("length"), "{e}");
}

#[test]
fn out_of_range_values_name_key_and_range() {
    let e = parse_edit("velocity_scale = 0.05", "velocity_scale = 1.5");
    assert_eq!(e.key, "robot.velocity_scale");
    assert!(e.message.contains("(0, 1]"), "{e}");
    let e = parse_edit("q_start_rad = [1.603", "q_start_rad = [3.5");
    assert_eq!(e.key, "robot.q_start_rad[0]", "{e}");
    let e = parse_edit("rot_deg = \"Rz(90)\" }", "rot_deg = \"Rw(90)\" }");
    assert_eq!(e.key, "model.object_pose.rot_deg", "{e}");
}

#[test]
fn syntax_errors_report_the_line() {
    let e = Scenario::parse(Path::new("bad.toml"), "[scenario]\nname = \n").expect_err("bad");
    assert_eq!(e.line, Some(2), "{e}");
}

#[test]
fn cpu_affinity_must_name_a_cpu_of_this_machine_and_tuning_a_preset() {
    let e = parse_edit(
        "realtime_priority = 80",
        "realtime_priority = 80\ncpu_affinity = 4096",
    );
    assert_eq!(e.key, "joint_server.cpu_affinity", "{e}");
    assert!(e.message.contains("expected one of 0.."), "{e}");
    let e = parse_edit("tuning = \"cavs\"", "tuning = \"quick\"");
    assert!(
        e.to_string().contains("expected one of cavs, thesis-6.9.1"),
        "{e}"
    );
}

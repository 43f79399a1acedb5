//! Bad configuration gets one clear line naming file and key, and exit code 2,
//! from every binary that reads a scenario.

use std::time::Duration;

use cavs_tests::{run_to_end, scenario_variant, scratch, unique_ns};

const TIMEOUT: Duration = Duration::from_secs(20);

fn assert_config_error(binary: &str, scenario: &std::path::Path, key: &str) {
    assert_config_error_with(binary, scenario, key, &[]);
}

fn assert_config_error_with(binary: &str, scenario: &std::path::Path, key: &str, extra: &[&str]) {
    let ns = unique_ns("bad");
    let path = scenario.to_str().expect("utf8");
    let mut args = vec!["--ns", ns.as_str(), "--scenario", path];
    args.extend_from_slice(extra);
    let (status, _out, err) = run_to_end(binary, &args, TIMEOUT);
    assert_eq!(status.code(), Some(2), "{binary}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{binary}: expected one line, got:\n{err}");
    assert!(
        lines[0].contains(path),
        "{binary}: file not named: {}",
        lines[0]
    );
    assert!(
        lines[0].contains(key),
        "{binary}: key `{key}` not named: {}",
        lines[0]
    );
}

#[test]
fn unknown_key_exits_2_naming_file_and_key() {
    let dir = scratch("bad-key");
    let bad = scenario_variant(
        "conrod.toml",
        &[(
            "velocity_scale = 0.05",
            "velocity_scale = 0.05\nmax_speed = 3",
        )],
        &dir,
        "unknown_key.toml",
    );
    for binary in ["joint-server", "jog", "launcher"] {
        assert_config_error(binary, &bad, "max_speed");
    }
}

#[test]
fn joint_limit_list_of_wrong_length_exits_2_naming_file_and_key() {
    let dir = scratch("bad-len");
    let bad = scenario_variant(
        "conrod.toml",
        &[(
            "q_max_rad = [2.9845, 3.1416, 0.4189, 3.1416, 1.8151, 3.1416]",
            "q_max_rad = [2.9845, 3.1416, 0.4189, 3.1416, 1.8151]",
        )],
        &dir,
        "short_limits.toml",
    );
    for binary in ["joint-server", "jog", "launcher"] {
        assert_config_error(binary, &bad, "robot.q_max_rad");
    }
}

#[test]
fn missing_scenario_file_exits_2() {
    let (status, _out, err) = run_to_end(
        "joint-server",
        &["--scenario", "/nonexistent/s.toml"],
        TIMEOUT,
    );
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("/nonexistent/s.toml"), "{err}");
}

#[test]
fn closed_loop_processes_reject_bad_tuning_naming_file_and_key() {
    let dir = scratch("bad-mpc");
    let bad = scenario_variant(
        "conrod.toml",
        &[("tuning = \"cavs\"", "tuning = \"cavs\"\nhorizon_nc = 11")],
        &dir,
        "nc_above_np.toml",
    );
    let reference = dir.join("reference_features.toml");
    let reference = reference.to_str().expect("utf8");
    let out = dir.join("record.cavsrec");
    let out = out.to_str().expect("utf8");
    assert_config_error_with(
        "mpc",
        &bad,
        "model.mpc.horizon_nc",
        &["--reference", reference],
    );
    for controller in ["ibvs", "pbvs", "vs25d"] {
        assert_config_error_with(
            controller,
            &bad,
            "model.mpc.horizon_nc",
            &["--reference", reference],
        );
    }
    assert_config_error("dcc", &bad, "model.mpc.horizon_nc");
    assert_config_error_with("recorder", &bad, "model.mpc.horizon_nc", &["--out", out]);
}

#[test]
fn a_missing_reference_file_is_one_line_naming_it() {
    let dir = scratch("bad-ref");
    let missing = dir.join("no_such_reference.toml");
    let path = missing.to_str().expect("utf8");
    let ns = unique_ns("badref");
    let scenario = cavs_tests::config("conrod.toml");
    let args = [
        "--ns",
        ns.as_str(),
        "--scenario",
        scenario.to_str().expect("utf8"),
        "--reference",
        path,
    ];
    for controller in ["mpc", "ibvs", "pbvs", "vs25d"] {
        let (status, _out, err) = run_to_end(controller, &args, TIMEOUT);
        assert_eq!(status.code(), Some(2), "{controller}: {err}");
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(
            lines.len(),
            1,
            "{controller}: expected one line, got:\n{err}"
        );
        assert!(lines[0].contains(path), "{controller}: {}", lines[0]);
    }
}

/// conrod.toml with `tables` inserted as sub-tables of `[truth]`.
fn truth_tables_variant(tables: &str, dir: &std::path::Path, name: &str) -> std::path::PathBuf {
    scenario_variant(
        "conrod.toml",
        &[("[truth.camera]", &format!("{tables}\n[truth.camera]"))],
        dir,
        name,
    )
}

/// `[truth.object_motion]` with a good segment 0 and `second` as segment 1.
fn motion_with_second_segment(second: &str) -> String {
    format!(
        "[truth.object_motion]\nsegments = [\n\
         {{ start_s = 1.0, duration_s = 2.0, velocity_m_s = [0.01, 0.0, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.0] }},\n\
         {second},\n]\n"
    )
}

/// The sim-side readers of `[truth]` (and the launcher, which checks the
/// scenario before starting anything) reject bad motion and fault tables.
#[test]
fn bad_truth_motion_and_faults_exit_2_naming_the_key() {
    let dir = scratch("bad-truth");
    let cases = [
        (
            motion_with_second_segment(
                "{ start_s = 4.0, duration_s = 1.0, velocity_m_s = [0.0, nan, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.0] }",
            ),
            "truth.object_motion.segments[1].velocity_m_s[1]",
        ),
        (
            motion_with_second_segment(
                "{ start_s = 4.0, duration_s = -1.0, velocity_m_s = [0.0, 0.0, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.0] }",
            ),
            "truth.object_motion.segments[1].duration_s",
        ),
        (
            // Starts inside segment 0, which ends at 3 s.
            motion_with_second_segment(
                "{ start_s = 2.5, duration_s = 1.0, velocity_m_s = [0.0, 0.0, 0.0], angular_velocity_rad_s = [0.0, 0.0, 0.1] }",
            ),
            "truth.object_motion.segments[1].start_s",
        ),
        (
            "[truth.faults]\nframe_drop_windows = [{ start_s = -1.0, duration_s = 0.5 }]\n"
                .to_string(),
            "truth.faults.frame_drop_windows[0].start_s",
        ),
        (
            // conrod has 10 truth points: 0..=9.
            "[truth.faults]\nocclusions = [{ start_s = 1.0, duration_s = 0.5, features = [2, 10] }]\n"
                .to_string(),
            "truth.faults.occlusions[0].features[1]",
        ),
    ];
    for (i, (tables, key)) in cases.iter().enumerate() {
        let bad = truth_tables_variant(tables, &dir, &format!("truth_{i}.toml"));
        for binary in ["camera", "joint-server", "launcher"] {
            assert_config_error(binary, &bad, key);
        }
    }
}

#[test]
fn a_fault_window_after_the_runs_timeout_exits_2_naming_the_key() {
    let dir = scratch("bad-fault-window");
    let tables =
        "[truth.faults]\ndelay_spikes = [{ start_s = 50.0, duration_s = 20.0, delay_ms = 50.0 }]\n";
    let bad = truth_tables_variant(tables, &dir, "late_window.toml");
    // Inside the pipeline's 600 s, but not inside --timeout-s 60.
    assert_config_error_with(
        "launcher",
        &bad,
        "truth.faults.delay_spikes[0]",
        &["--timeout-s", "60", "--dry-run"],
    );
}

//! Injected faults, a cluttered image and a moving object with real
//! processes (issue 12): conrod still converges, or the controller stops
//! with a reason, and the summary counts what was injected and lost.

use std::path::PathBuf;

use cavs_tests::pipeline::{assert_converged_safely, run_experiment};
use cavs_tests::{config, scenario_variant, scratch};

/// conrod with `tables` (TOML tables of `[truth]`) added.
fn conrod_with(tables: &str, tag: &str) -> PathBuf {
    scenario_variant(
        "conrod.toml",
        &[("[truth.camera]", &format!("{tables}\n[truth.camera]"))],
        &scratch(&format!("{tag}-scenario")),
        &format!("{tag}.toml"),
    )
}

#[test]
fn a_third_of_the_features_hidden_for_a_second_and_a_delay_spike_still_converge() {
    // The servoing runs from about 0.5 s to 7 s after the processes start.
    let scenario = conrod_with(
        "[truth.faults]\n\
         occlusions = [{ start_s = 2.5, duration_s = 1.0, features = [1, 4, 8] }]\n\
         delay_spikes = [{ start_s = 4.0, duration_s = 0.3, delay_ms = 100.0 }]\n",
        "occluded",
    );
    let run = run_experiment("occluded", &scenario, &[]);
    assert_converged_safely(&run);
    let f = &run.summary.faults_injected;
    // 30 frames a second: the occlusion hides 3 features in about 30 frames.
    assert!((25..=32).contains(&f.frames_with_hidden_features), "{f:?}");
    assert_eq!(f.hidden_feature_frames, 3 * f.frames_with_hidden_features);
    // A delayed frame holds the camera up, so the 0.3 s window delays 3 or
    // 4 of its 9 exposures and skips the others (counted as overruns).
    assert!((2..=9).contains(&f.frames_delayed), "{f:?}");
    assert!(f.max_delay_ms.is_some_and(|d| d >= 100.0), "{f:?}");
    assert_eq!(f.frames_dropped, 0);
}

#[test]
fn a_fifth_of_the_frames_dropped_still_converges() {
    let scenario = conrod_with(
        "[truth.faults]\nframe_drop_probability = 0.2\nseed = 3\n",
        "dropped",
    );
    let run = run_experiment("dropped", &scenario, &[]);
    assert_converged_safely(&run);
    let dropped = run.summary.faults_injected.frames_dropped as f64;
    let published = run.summary.message_counts["camera/image"] as f64;
    let rate = dropped / (dropped + published);
    assert!((0.12..0.28).contains(&rate), "drop rate {rate}");
}

#[test]
fn with_every_feature_gone_for_two_seconds_the_controller_searches_then_recovers_or_stops_with_a_reason()
 {
    let scenario = conrod_with(
        "[truth.faults]\n\
         occlusions = [{ start_s = 2.5, duration_s = 2.0, features = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] }]\n",
        "vanished",
    );
    let run = run_experiment("vanished", &scenario, &[]);
    let s = &run.summary;
    assert!(!s.collision, "collision");
    assert!(s.limits_respected, "limits");
    assert!(
        s.converged || s.converged_reason.starts_with("stopped"),
        "neither converged nor stopped with a reason: {}\n{}",
        s.converged_reason,
        run.out
    );
    let mpc = std::fs::read_to_string(run.dir.join("mpc.log")).expect("mpc.log");
    assert!(
        mpc.contains("coasting") && mpc.contains("search"),
        "no coast and search in the log:\n{mpc}"
    );
    println!("vanished features: {}", s.converged_reason);
}

#[test]
fn conrod_with_obstacles_distractors_and_lighting_drift_converges() {
    let run = run_experiment("cluttered", &config("conrod-cluttered.toml"), &[]);
    assert_converged_safely(&run);
    println!(
        "cluttered: features lost by the tracker {}",
        run.summary.features_lost_by_tracker
    );
}

#[test]
fn a_moving_object_is_followed_and_the_arm_converges_after_it_stops() {
    let run = run_experiment("moving", &config("conrod-moving.toml"), &[]);
    assert_converged_safely(&run);
    let s = &run.summary;
    assert!(s.object_moved, "the truth did not move");
    let after = s
        .converged_after_object_still_s
        .expect("converged after the object stopped");
    assert!(after > 0.0, "{after}");
    println!("moving: converged {after:.2} s after the object stopped");
}

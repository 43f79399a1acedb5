//! d(q) against brute force, known collisions, timing.

use std::f64::consts::FRAC_PI_2;

use common::config::CollisionConfig;
use common::geometry::pose_from_spec;
use common::msg::Joints;

use super::{brute_distance, default_model, random_in_limits, rng};
use crate::{BoxResult, CollisionModel, DynamicCollisionCheck};

/// Flange poses (thesis notation) with the gripper pointing down.
fn ik(xyz_m: [f64; 3]) -> Vec<Joints> {
    let model = default_model();
    let pose = pose_from_spec(xyz_m, "Rx(180)").expect("pose parses");
    model.arm().inverse_kinematics(&pose)
}

#[test]
fn distance_matches_brute_force_on_random_configurations() {
    let model = default_model();
    let mut rng = rng(11);
    let mut checked = 0;
    while checked < 40 {
        let q = random_in_limits(&model, &mut rng);
        let d = model.distance(&q);
        if d > 0.3 {
            continue;
        }
        let brute = brute_distance(&model, &q, 60);
        // d(q) is exact; sampling overestimates by < ~2 mm here.
        assert!(d <= brute + 1e-9, "q {q:?}: d {d} > brute {brute}");
        assert!(brute - d < 3e-3, "q {q:?}: d {d} << brute {brute}");
        checked += 1;
    }
}

#[test]
fn gripper_pushed_into_the_table_is_a_collision() {
    let model = default_model();
    // Flange 5 cm above the table top: the 10 cm gripper reaches 5 cm into it.
    let solutions = ik([0.45, 0.0, 0.15]);
    assert!(!solutions.is_empty());
    for q in &solutions {
        let report = model.clearance_report(q).expect("pairs exist");
        assert_eq!(report.distance_m, 0.0, "{q:?}: {report:?}");
        assert_eq!(
            model.collision_free_box(q, &[0.0; 6]),
            BoxResult::Collision { distance_m: 0.0 }
        );
    }
    // Same pose 20 cm higher is clear of the table by about 10 cm.
    for q in &ik([0.45, 0.0, 0.35]) {
        let report = model.clearance_report(q).expect("pairs exist");
        assert!(report.distance_m > 0.05, "{report:?}");
    }
}

#[test]
fn flange_inside_textbook_1_is_a_collision() {
    let model = default_model();
    for q in &ik([-0.030, 0.570, 0.26]) {
        let report = model.clearance_report(q).expect("pairs exist");
        assert_eq!(report.distance_m, 0.0, "{report:?}");
        assert!(matches!(
            model.collision_free_box(q, q),
            BoxResult::Collision { .. }
        ));
    }
}

#[test]
fn non_finite_configuration_is_a_collision() {
    let model = default_model();
    let q = [f64::NAN, 1.0, -1.0, 0.0, 0.0, 0.0];
    assert_eq!(model.distance(&q), 0.0);
}

#[test]
fn shoulder_is_not_checked_against_the_table() {
    // A fat shoulder (r 0.3 m, down to z 0.03) would penetrate the table top.
    let mut cfg = CollisionConfig::default();
    cfg.capsules[0].radius_m = 0.3;
    cfg.obstacles.retain(|o| o.name == "table");
    let up = [0.0, FRAC_PI_2, -FRAC_PI_2, 0.0, 0.0, 0.0];
    let excluded = CollisionModel::new(&cfg).expect("builds");
    let report = excluded.clearance_report(&up).expect("pairs exist");
    assert!(report.distance_m > 0.15, "{report:?}");
    cfg.obstacles[0].excluded_parts.clear();
    let checked = CollisionModel::new(&cfg).expect("builds");
    let report = checked.clearance_report(&up).expect("pairs exist");
    assert_eq!((report.distance_m, report.part.as_str()), (0.0, "shoulder"));
}

#[test]
fn distance_never_exceeds_brute_force() {
    let model = default_model();
    let mut rng = rng(5);
    let mut worst = f64::NEG_INFINITY;
    for _ in 0..300 {
        let q = random_in_limits(&model, &mut rng);
        let d = model.distance(&q);
        if d > 0.0 && d < 0.3 {
            worst = worst.max(d - brute_distance(&model, &q, 60));
        }
    }
    eprintln!("max d(q) - brute: {worst:e} m");
    assert!(worst < 1e-9, "{worst}");
}

#[test]
#[ignore = "timing: cargo test -p dcc --lib --release -- --ignored --nocapture"]
fn distance_query_timing() {
    let model = default_model();
    let mut rng = rng(3);
    let qs: Vec<_> = (0..2000)
        .map(|_| random_in_limits(&model, &mut rng))
        .collect();
    let mut us: Vec<f64> = qs
        .iter()
        .map(|q| {
            let t = std::time::Instant::now();
            std::hint::black_box(model.distance(q));
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    us.sort_by(f64::total_cmp);
    eprintln!(
        "distance(q): median {:.1} us, p99 {:.1} us",
        us[1000], us[1980]
    );
}

//! The correspondence to the 3-D model on rendered conrod views: rough poses
//! far from the truth (turns about z, tilts, offsets), and true poses spread
//! as in thesis 6.7.4 about the scenario's, against its rough pose.

use std::time::Instant;

use nalgebra::{Isometry3, Point3};

use super::scene::{Scene, Shot, perturbed, scenario};
use crate::model_correspondence::correspond_to_model;

/// What a set of cases gave.
#[derive(Default)]
struct Tally {
    cases: usize,
    failures: Vec<String>,
    worst_rms_px: f64,
    worst_ratio: f64,
    seconds: Vec<f64>,
}

impl Tally {
    fn check(&mut self, scene: &Scene, shot: &Shot, rough_b_t_o: &Isometry3<f64>, label: &str) {
        self.cases += 1;
        let rough = scene.rough(&shot.q, rough_b_t_o);
        let config = &scene.scenario.model.tracker;
        let started = Instant::now();
        let result = correspond_to_model(&shot.detections, &rough, config);
        self.seconds.push(started.elapsed().as_secs_f64());
        match result {
            Ok(c) => {
                let wrong = shot.wrong(&c.matches);
                if !wrong.is_empty() {
                    self.failures
                        .push(format!("{label}: model points {wrong:?} wrong"));
                }
                self.worst_rms_px = self.worst_rms_px.max(c.rms_residual_px);
                self.worst_ratio = if self.cases == 1 {
                    c.ambiguity_ratio
                } else {
                    self.worst_ratio.min(c.ambiguity_ratio)
                };
            }
            Err(e) => self.failures.push(format!("{label}: {e}")),
        }
    }

    fn report(mut self, what: &str) {
        self.seconds.sort_by(f64::total_cmp);
        let median_ms = 1e3
            * self
                .seconds
                .get(self.seconds.len() / 2)
                .copied()
                .unwrap_or(0.0);
        let max_ms = 1e3 * self.seconds.last().copied().unwrap_or(0.0);
        eprintln!(
            "{what}: {} of {} cases right, worst residual {:.2} px RMS, lowest ambiguity ratio {:.1}, \
             {median_ms:.1} ms median ({max_ms:.1} ms max) per correspondence",
            self.cases - self.failures.len(),
            self.cases,
            self.worst_rms_px,
            self.worst_ratio,
        );
        assert!(self.failures.is_empty(), "{}", self.failures.join("\n"));
    }
}

/// Offsets (m, object frame) and tilts (Ry, Rx, deg) of the rough pose.
const ROUGH_ERRORS: [([f64; 3], [f64; 2]); 5] = [
    ([0.0, 0.0, 0.0], [0.0, 0.0]),
    ([0.05, -0.05, 0.05], [30.0, 0.0]),
    ([-0.05, 0.05, -0.05], [0.0, -30.0]),
    ([0.05, 0.05, -0.05], [-21.0, 21.0]),
    ([-0.05, -0.05, 0.05], [21.0, -21.0]),
];

#[test]
fn rough_poses_90_deg_30_deg_tilted_and_5_cm_off_give_the_true_indices() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let views = [
        ("start", scene.scenario.robot.q_start_rad),
        ("teach", scene.teach_q(&truth)),
    ];
    let mut tally = Tally::default();
    for (view, q) in views {
        let shot = scene.shoot(q, &truth);
        assert_eq!(shot.detections.len(), 10, "{view} view");
        for turn_deg in (-90..=90).step_by(15) {
            for (offset_m, [ry_deg, rx_deg]) in ROUGH_ERRORS {
                let rough = perturbed(&truth, offset_m, [f64::from(turn_deg), ry_deg, rx_deg]);
                let label = format!(
                    "{view} view, rough Txyz({offset_m:?}) Rz({turn_deg}) Ry({ry_deg}) Rx({rx_deg})"
                );
                tally.check(&scene, &shot, &rough, &label);
            }
        }
    }
    tally.report("rough pose sweep");
}

#[test]
fn the_pattern_tells_which_way_round_it_lies_even_half_a_turn_off() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let shot = scene.shoot(scene.scenario.robot.q_start_rad, &truth);
    let mut tally = Tally::default();
    for turn_deg in [-175.0, 120.0, 150.0, 180.0] {
        let rough = perturbed(&truth, [0.02, -0.03, 0.01], [turn_deg, 10.0, -5.0]);
        tally.check(&scene, &shot, &rough, &format!("rough Rz({turn_deg})"));
    }
    tally.report("rough pose half a turn off");
}

/// Standard normal samples (Box-Muller) of a seeded generator.
fn normal(seed: u64) -> impl FnMut() -> f64 {
    super::support::normal(seed)
}

#[test]
fn the_thesis_pose_spread_about_the_truth_gives_the_true_indices() {
    // 6.7.4: sigma = [0.025 m, 0.025 m, 0.050 m, 20 deg, 20 deg, 10 deg] / 3
    // about the true pose, Txyz Rz Ry Rx in the object frame; the rough
    // pose is the scenario's.
    let mut scene = Scene::conrod();
    let nominal = scene.true_b_t_o;
    let rough = scene.model_b_t_o();
    let mut draw = normal(674);
    let mut tally = Tally::default();
    for run in 0..12 {
        let xyz_m = [0.025, 0.025, 0.050].map(|s| s / 3.0 * draw());
        let zyx_deg = [20.0, 20.0, 10.0].map(|s| s / 3.0 * draw());
        let truth = perturbed(&nominal, xyz_m, zyx_deg);
        let views = [
            ("start", scene.scenario.robot.q_start_rad),
            ("teach", scene.teach_q(&truth)),
        ];
        for (view, q) in views {
            let shot = scene.shoot(q, &truth);
            let label =
                format!("run {run}, {view} view, truth moved {xyz_m:.3?} m {zyx_deg:.1?} deg");
            tally.check(&scene, &shot, &rough, &label);
        }
    }
    tally.report("6.7.4 spread");
}

#[test]
fn the_shipped_rough_scenario_matches_its_teach_and_start_views() {
    // config/conrod-rough.toml: the rough pose 85 deg about z from the truth.
    let mut scene = Scene::of(scenario("conrod-rough.toml"));
    let (truth, rough) = (scene.true_b_t_o, scene.model_b_t_o());
    let turn = (rough.rotation.inverse() * truth.rotation)
        .angle()
        .to_degrees();
    assert!((turn - 85.5).abs() < 0.5, "{turn} deg");
    let mut tally = Tally::default();
    for q in [scene.teach_q(&truth), scene.scenario.robot.q_start_rad] {
        let shot = scene.shoot(q, &truth);
        tally.check(&scene, &shot, &rough, &format!("q = {q:.3?}"));
    }
    tally.report("conrod-rough.toml");
}

#[test]
fn a_hidden_feature_and_spurious_discs_do_not_break_the_match() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let rough = perturbed(&truth, [0.03, -0.02, 0.02], [70.0, 15.0, -10.0]);
    for q in [scene.scenario.robot.q_start_rad, scene.teach_q(&truth)] {
        // Model point 4 hidden; two discs that are no model point, beyond
        // the big end and beside the shaft.
        let mut shown = scene.true_points.clone();
        shown.remove(4);
        shown.push(Point3::new(0.095, 0.0, 0.0));
        shown.push(Point3::new(0.025, 0.02, 0.0));
        let mut shot = scene.shoot_points(q, &truth, &shown);
        assert_eq!(shot.detections.len(), 11);
        shot.truth_px = scene.true_px(&q, &truth, &scene.true_points);
        let config = &scene.scenario.model.tracker;
        let c = correspond_to_model(&shot.detections, &scene.rough(&q, &rough), config)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.matches[4], None);
        assert_eq!(shot.wrong(&c.matches), vec![4], "{:?}", c.matches);
    }
}

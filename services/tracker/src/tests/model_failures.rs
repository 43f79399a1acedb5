//! The correspondence to the 3-D model where it must refuse, with one line
//! that says why: symmetric patterns, too few blobs, the wrong model, a
//! partly hidden reference; and the hand-placed way round it.

use common::config::{ExplicitCorrespondence, TrackerConfig};
use common::geometry::rz;
use nalgebra::Point3;

use super::scene::{Scene, perturbed};
use crate::error::CorrespondenceError;
use crate::image::ImageView;
use crate::model_correspondence::correspond_to_model;
use crate::teach::reference_features;
use crate::tracker::Tracker;

fn points(xy_m: &[[f64; 2]]) -> Vec<Point3<f64>> {
    xy_m.iter().map(|p| Point3::new(p[0], p[1], 0.0)).collect()
}

/// A 6 x 3 cm rectangle with the middles of its long sides: alike after a
/// half turn about its centre (and mirrored, which the tilt range excludes).
const TWO_FOLD_M: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [0.03, 0.0],
    [0.06, 0.0],
    [0.06, 0.03],
    [0.03, 0.03],
    [0.0, 0.03],
];

fn assert_one_line_naming_the_fix(e: &CorrespondenceError) {
    let line = e.to_string();
    eprintln!("refused: {line}");
    assert!(
        line.contains("[model.tracker] explicit_correspondence") && !line.contains('\n'),
        "{line}"
    );
}

#[test]
fn a_pattern_alike_after_a_half_turn_is_ambiguous_however_good_the_rough_pose() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let model = points(&TWO_FOLD_M);
    let q = scene.scenario.robot.q_start_rad;
    let shot = scene.shoot_points(q, &truth, &model);
    assert_eq!(shot.detections.len(), 6);
    let config = &scene.scenario.model.tracker;
    for rough in [
        truth,
        perturbed(&truth, [0.02, 0.01, 0.0], [180.0, 5.0, 0.0]),
    ] {
        let view = scene.rough_points(&q, &rough, &model);
        let e = correspond_to_model(&shot.detections, &view, config).expect_err("symmetric");
        let CorrespondenceError::AmbiguousPose {
            turn_deg, ratio, ..
        } = e
        else {
            panic!("{e}");
        };
        assert!((turn_deg.abs() - 180.0).abs() < 5.0 && ratio < 1.5, "{e}");
        assert_one_line_naming_the_fix(&e);
    }
}

#[test]
fn a_blob_next_to_a_feature_makes_the_match_ambiguous() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let q = scene.scenario.robot.q_start_rad;
    let mut shot = scene.shoot(q, &truth);
    let rough = scene.rough(&q, &scene.model_b_t_o());
    let config = &scene.scenario.model.tracker;
    let near = shot.detections[3];
    shot.detections.push([near[0] + 2.0, near[1] - 1.0]);
    let e = correspond_to_model(&shot.detections, &rough, config).expect_err("ambiguous");
    assert!(
        matches!(e, CorrespondenceError::Ambiguous { .. }) && e.to_string().contains("second-best"),
        "{e}"
    );
    assert_one_line_naming_the_fix(&e);
    // 20 px away it is told apart.
    shot.detections.pop();
    shot.detections.push([near[0] + 20.0, near[1] - 10.0]);
    let c = correspond_to_model(&shot.detections, &rough, config).unwrap_or_else(|e| panic!("{e}"));
    assert!(shot.wrong(&c.matches).is_empty(), "{:?}", c.matches);
}

#[test]
fn a_square_is_ambiguous_by_quarter_turns() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let model = points(&[[0.0, 0.0], [0.04, 0.0], [0.04, 0.04], [0.0, 0.04]]);
    let q = scene.scenario.robot.q_start_rad;
    let shot = scene.shoot_points(q, &truth, &model);
    let view = scene.rough_points(&q, &(truth * rz(0.3)), &model);
    let e = correspond_to_model(&shot.detections, &view, &scene.scenario.model.tracker)
        .expect_err("four-fold symmetric");
    assert!(
        matches!(e, CorrespondenceError::AmbiguousPose { turn_deg, .. }
            if (turn_deg.abs() - 90.0).abs() < 5.0 || (turn_deg.abs() - 180.0).abs() < 5.0),
        "{e}"
    );
}

#[test]
fn too_few_blobs_or_the_wrong_model_are_refused() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let q = scene.scenario.robot.q_start_rad;
    let config = &scene.scenario.model.tracker.clone();
    let rough = scene.rough(&q, &scene.model_b_t_o());
    let three = scene.true_points[..3].to_vec();
    let shot = scene.shoot_points(q, &truth, &three);
    let e = correspond_to_model(&shot.detections, &rough, config).expect_err("three blobs");
    assert_eq!(
        e,
        CorrespondenceError::TooFewDetections {
            detected: 3,
            needed: 6
        }
    );
    // The conrod in the image, a straight row of ten points in the model.
    let shot = scene.shoot(q, &truth);
    let row: Vec<_> = (0..10)
        .map(|k| Point3::new(0.008 * k as f64, 0.0, 0.0))
        .collect();
    let view = scene.rough_points(&q, &scene.model_b_t_o(), &row);
    let e = correspond_to_model(&shot.detections, &view, config).expect_err("not the model");
    assert!(
        matches!(
            e,
            CorrespondenceError::ResidualTooLarge { .. }
                | CorrespondenceError::TooFewMatches { .. }
        ),
        "{e}"
    );
    assert_one_line_naming_the_fix(&e);
}

#[test]
fn a_reference_view_hiding_a_feature_fails_the_teach_step() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let q = scene.teach_q(&truth);
    let mut shown = scene.true_points.clone();
    shown.remove(7);
    let shot = scene.shoot_points(q, &truth, &shown);
    let pixels = scene.last_frame().to_vec();
    let image = ImageView::new(1024, 768, &pixels).expect("view");
    let rough = scene.rough(&q, &scene.model_b_t_o());
    let config = &scene.scenario.model.tracker;
    let tracker = Tracker::start_from_model(&image, config, &rough).expect("9 of 10 match");
    assert_eq!(shot.detections.len(), 9);
    let f = tracker.features()[7];
    assert!(!f.valid, "{f:?}");
    let e = reference_features(tracker.features()).expect_err("incomplete");
    assert!(
        matches!(&e, CorrespondenceError::IncompleteReference { found: 9, count: 10, missing }
            if missing == &[7]),
        "{e}"
    );
    assert_one_line_naming_the_fix(&e);
}

#[test]
fn explicit_correspondence_needs_no_rough_pose() {
    let mut scene = Scene::conrod();
    let truth = scene.true_b_t_o;
    let q = scene.teach_q(&truth);
    let shot = scene.shoot(q, &truth);
    let pixels = scene.last_frame().to_vec();
    let image = ImageView::new(1024, 768, &pixels).expect("view");
    // Clicked by hand a few pixels off; the rough pose is half a turn off.
    let config = TrackerConfig {
        explicit_correspondence: shot
            .truth_px
            .iter()
            .enumerate()
            .map(|(model_index, uv)| {
                let [u, v] = uv.expect("in front");
                ExplicitCorrespondence {
                    model_index,
                    u_px: u + 2.0,
                    v_px: v - 3.0,
                }
            })
            .collect(),
        ..scene.scenario.model.tracker.clone()
    };
    let rough = scene.rough(&q, &(scene.model_b_t_o() * rz(3.0)));
    let tracker = Tracker::start_from_model(&image, &config, &rough).expect("explicit");
    let reference = reference_features(tracker.features()).expect("complete");
    for r in &reference {
        let [u, v] = shot.truth_px[r.model_index as usize].expect("in front");
        assert!((r.u_px - u).hypot(r.v_px - v) < 1.0, "{r:?}");
    }
}

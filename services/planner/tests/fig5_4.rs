//! Thesis Fig. 5.4 from config/fig5.4.toml: the IK solutions of the taught
//! view of the 20 cm box, classified and ranked by visibility as `planner ik`
//! does (eq. 5.9).
//!
//! The thesis finds 8 geometric solutions, 4 within the joint limits and 2
//! of those continuously visible. With the A465 model here (q5 within +-104
//! deg, the camera 12.5 deg off the flange axis) every in-limit set of 4
//! found in a search of box placements, overhead starts and 35-70 deg goal
//! views was one arm pose per shoulder branch, each with both wrists: the
//! branches are a base turn of pi apart and the wrists a roll of pi, and at
//! most one linear interpolation from the start kept the box in view. The
//! scenario gives 8 / 4 / 1.

use std::path::Path;

use common::config::Scenario;
use dcc::CollisionModel;
use planner::ik_selection::{IkClass, Roi, Scene, SelectionOptions, select_most_visible};
use planner::model_side::ModelSide;

const SCENARIO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/fig5.4.toml");

#[test]
fn fig_5_4_has_four_in_limit_solutions_and_one_visible() {
    let s = Scenario::load(Path::new(SCENARIO)).expect("config/fig5.4.toml loads");
    let m = ModelSide::from_scenario(&s).expect("the model side reads");
    let collision = CollisionModel::new(&s.model.collision).expect("the collision model builds");
    let roi = Roi::from_image(&s.model.camera, 0.0).expect("the full-image ROI");
    let scene = Scene {
        arm: &m.arm,
        camera: &m.camera,
        e_t_c: &m.e_t_c,
        b_t_o: &m.b_t_o,
        o_points_m: &m.object_points_m,
    };
    let selection = select_most_visible(
        &scene,
        &collision,
        &m.q_start_rad,
        &m.o_t_c_desired.inverse(),
        &roi,
        &SelectionOptions::default(),
    )
    .expect("the selection runs");

    assert_eq!(m.object_points_m.len(), 9, "eight corners and the centroid");
    assert_eq!(selection.geometric_solutions, 8);
    // One candidate per geometric solution: no joint has two in-limit 2 pi shifts.
    assert_eq!(selection.candidates.len(), 8);
    let in_limits: Vec<usize> = (0..selection.candidates.len())
        .filter(|&k| !matches!(selection.candidates[k].class, IkClass::OutOfLimits { .. }))
        .collect();
    assert_eq!(in_limits.len(), 4, "in-limit candidates {in_limits:?}");
    assert!(
        in_limits
            .iter()
            .all(|&k| matches!(selection.candidates[k].class, IkClass::Feasible { .. })),
        "only the table is an obstacle: every in-limit solution is collision-free"
    );
    let visible: Vec<usize> = in_limits
        .iter()
        .copied()
        .filter(|&k| {
            selection.candidates[k]
                .visibility
                .as_ref()
                .is_some_and(|v| v.continuous)
        })
        .collect();
    assert_eq!(
        visible.len(),
        1,
        "continuously visible candidates {visible:?}"
    );

    let chosen = selection.choice.expect("a solution is chosen");
    assert!(
        visible.contains(&chosen),
        "chose {chosen}, visible {visible:?}"
    );
    let margin_px = selection.candidates[chosen]
        .visibility
        .as_ref()
        .map(|v| v.margin_px)
        .expect("the chosen solution is traced");
    // The start view's margin (about 70 px) bounds it; far from the border.
    assert!(margin_px > 50.0, "chosen margin {margin_px} px");
    // The start view itself shows the whole box.
    let start_margin_px = planner::ik_selection::trace_visibility(
        &scene,
        &m.q_start_rad,
        &m.q_start_rad,
        &roi,
        &SelectionOptions::default(),
    )
    .expect("the start traces")
    .margin_px;
    assert!(start_margin_px > 50.0, "start margin {start_margin_px} px");
}

//! `planner visible`: a joint path that keeps the object in a (shrunk) ROI
//! by virtual-IBVS vertices (thesis 5.6, Figs. 5.8-5.10): the straight joint
//! interpolation to the goal, the IBVS run simulated on the model, and the
//! path with the inserted vertices, each certified (or not) by the DVC.

use std::path::PathBuf;

use common::cli::fatal;
use common::config::Scenario;
use common::geometry::{rz, txyz};
use planner::ik_selection::{Roi, Scene, SelectionOptions, trace_visibility};
use planner::model_side::ModelSide;
use planner::virtual_ibvs::{IbvsScene, PlanOptions, features_px, plan_visible_path, simulate};
use report::image_paths::{PathPanel, write_image_paths};

/// Points nearer the camera than this are not in view, m.
const NEAR_M: f64 = 0.02;

#[derive(Debug, clap::Args)]
pub struct VisibleArgs {
    /// Scenario file (TOML, see config/conrod.toml).
    #[arg(long, default_value = "config/conrod.toml", env = "CAVS_SCENARIO")]
    scenario: PathBuf,
    /// ROI: the image minus this margin on every side, px.
    #[arg(long, default_value_t = 20.0)]
    roi_margin_px: f64,
    /// Then shrink the ROI about its centre by this fraction of each side (thesis 5.6: 1/3).
    #[arg(long, default_value_t = 1.0 / 3.0)]
    roi_shrink: f64,
    /// Move the goal view back along its optical axis by this much, m.
    #[arg(long, default_value_t = 0.0)]
    back_off_m: f64,
    /// Turn the goal view about its optical axis by this much, deg.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    roll_deg: f64,
    /// Directory for `visible_path.png`/`.svg`; none if absent.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

pub fn visible(args: &VisibleArgs) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("planner", e) };
    for (what, v) in [
        ("--back-off-m", args.back_off_m),
        ("--roll-deg", args.roll_deg),
    ] {
        if !v.is_finite() {
            fail(&format!("{what} {v}: expected a finite number"));
        }
    }
    let file = args.scenario.display().to_string();
    let s = Scenario::load_or_exit(&args.scenario);
    let m = ModelSide::from_scenario(&s).unwrap_or_else(|e| fail(&format!("{file}: {e}")));
    let (arm, e_t_c, b_t_o) = (&m.arm, m.e_t_c, m.b_t_o);
    let o_t_c = m.o_t_c_desired * txyz(0.0, 0.0, -args.back_off_m) * rz(args.roll_deg.to_radians());
    let points_o = &m.object_points_m;
    let points_b = m.points_in_base_m(&b_t_o);
    let roi = Roi::from_image(&s.model.camera, args.roi_margin_px)
        .and_then(|r| r.shrunk_about_centre(args.roi_shrink))
        .unwrap_or_else(|e| fail(&format!("--roi-margin-px / --roi-shrink: {e}")));
    let q_start = m.q_start_rad;
    let q_goal = m
        .nearest_goal(&b_t_o, &o_t_c, &q_start)
        .unwrap_or_else(|| fail(&"the goal view is out of reach within the joint limits"));
    let dvc = m
        .visibility_check(&b_t_o, &roi, NEAR_M)
        .unwrap_or_else(|e| fail(&e));
    let straight = dvc
        .certify_segment(&q_start, &q_goal)
        .unwrap_or_else(|e| fail(&e));
    println!("goal q = {:?}", q_goal.map(|v| (v * 1e4).round() / 1e4));
    println!("straight joint interpolation: {:?}", straight.outcome);
    let ibvs_scene = IbvsScene {
        arm: arm.clone(),
        camera: s.model.camera,
        e_t_c,
        points_b_m: points_b,
    };
    let options = PlanOptions::default();
    let path = plan_visible_path(&ibvs_scene, &dvc, &q_start, &q_goal, &options)
        .unwrap_or_else(|e| fail(&format!("no visible path: {e}")));
    println!(
        "visible path: {} waypoints, {} inserted by virtual IBVS ({} IBVS runs)",
        path.waypoints_rad.len(),
        path.inserted.len(),
        path.ibvs_runs
    );
    for v in &path.inserted {
        println!(
            "  inserted q = {:?} ({:?}, IBVS {:?})",
            v.q_rad.map(|x| (x * 1e4).round() / 1e4),
            v.rule,
            v.ibvs_end
        );
    }
    for w in path.waypoints_rad.windows(2) {
        let r = dvc
            .certify_segment(&w[0], &w[1])
            .unwrap_or_else(|e| fail(&e));
        println!("  segment certified by the DVC: {}", r.is_certified());
    }
    let Some(dir) = &args.plot else {
        return;
    };
    let scene = Scene {
        arm,
        camera: &m.camera,
        e_t_c: &e_t_c,
        b_t_o: &b_t_o,
        o_points_m: points_o,
    };
    let trace = |qa: &[f64; 6], qb: &[f64; 6]| {
        trace_visibility(&scene, qa, qb, &roi, &SelectionOptions::default())
            .unwrap_or_else(|e| fail(&e))
            .image_paths_px
    };
    let desired_px = features_px(&ibvs_scene, &q_goal).unwrap_or_else(|e| fail(&e));
    let run =
        simulate(&ibvs_scene, &q_start, &desired_px, &options.ibvs).unwrap_or_else(|e| fail(&e));
    let mut ibvs_paths = vec![Vec::new(); points_o.len()];
    for q in &run.q_rad {
        for (path, p) in ibvs_paths.iter_mut().zip(points_o) {
            let c_t_o = arm.camera_pose(q, &e_t_c).inverse() * b_t_o;
            path.push(s.model.camera.project(&(c_t_o * p)));
        }
    }
    let mut planned = vec![Vec::new(); points_o.len()];
    for w in path.waypoints_rad.windows(2) {
        for (all, piece) in planned.iter_mut().zip(trace(&w[0], &w[1])) {
            all.extend(piece);
        }
    }
    let panels = [
        PathPanel {
            title: format!(
                "straight joint interpolation ({})",
                if straight.is_certified() {
                    "in view"
                } else {
                    "leaves the ROI"
                }
            ),
            paths_px: trace(&q_start, &q_goal),
        },
        PathPanel {
            title: format!("virtual IBVS on the model ({:?})", run.end),
            paths_px: ibvs_paths,
        },
        PathPanel {
            title: format!("path with {} virtual-IBVS vertices", path.inserted.len()),
            paths_px: planned,
        },
    ];
    let frame = crate::image_frame(&m.camera, &roi);
    let title = format!(
        "{}: keeping the object in the ROI (thesis 5.6)",
        s.scenario.name
    );
    crate::save_plot(dir, |dir| {
        write_image_paths(dir, "visible_path", &title, frame, &panels)
    });
}

//! `planner visible`: a joint path that keeps the object in a (shrunk) ROI
//! by virtual-IBVS vertices (thesis 5.6, Figs. 5.8-5.10): the straight joint
//! interpolation to the goal, the IBVS run simulated on the model, and the
//! path with the inserted vertices, each certified (or not) by the DVC.

use std::path::PathBuf;

use common::cli::fatal;
use common::config::Scenario;
use common::geometry::{rz, txyz};
use common::robot::ArmModel;
use nalgebra::Point3;
use planner::dvc::{DvcCheck, DvcConfig, Frustum};
use planner::ik_selection::{Roi, Scene, SelectionOptions, desired_flange_pose, trace_visibility};
use planner::virtual_ibvs::{IbvsScene, PlanOptions, features_px, plan_visible_path, simulate};
use report::image_paths::{ImageFrame, PathPanel, write_image_paths};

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
    let pose = |what: &str, spec: &common::config::PoseSpec| {
        spec.to_isometry()
            .unwrap_or_else(|e| fail(&format!("{file}: key `{what}`: {e}")))
    };
    let e_t_c = pose("model.e_t_c", &s.model.e_t_c);
    let b_t_o = pose("model.object_pose", &s.model.object_pose);
    let o_t_c = pose("teach.camera_in_object", &s.teach.camera_in_object)
        * txyz(0.0, 0.0, -args.back_off_m)
        * rz(args.roll_deg.to_radians());
    let arm = ArmModel::crs_a465();
    let points_o: Vec<Point3<f64>> = s
        .model
        .object_points_m
        .iter()
        .map(|p| Point3::from(*p))
        .collect();
    let points_b: Vec<Point3<f64>> = points_o.iter().map(|p| b_t_o * p).collect();
    let roi = Roi::from_image(&s.model.camera, args.roi_margin_px)
        .and_then(|r| r.shrunk_about_centre(args.roi_shrink))
        .unwrap_or_else(|e| fail(&format!("--roi-margin-px / --roi-shrink: {e}")));
    let q_start = s.robot.q_start_rad;
    let q_goal = arm
        .inverse_kinematics(&desired_flange_pose(&b_t_o, &o_t_c.inverse(), &e_t_c))
        .into_iter()
        .min_by(|a, b| distance(a, &q_start).total_cmp(&distance(b, &q_start)))
        .unwrap_or_else(|| fail(&"the goal view is out of reach within the joint limits"));
    let frustum = Frustum::new(&s.model.camera, &roi, NEAR_M).unwrap_or_else(|e| fail(&e));
    let dvc = DvcCheck::new(
        arm.clone(),
        e_t_c,
        frustum,
        points_b.clone(),
        DvcConfig::default(),
    )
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
        arm: &arm,
        camera: &s.model.camera,
        e_t_c: &e_t_c,
        b_t_o: &b_t_o,
        o_points_m: &points_o,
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
        for (path, p) in ibvs_paths.iter_mut().zip(&points_o) {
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
    let frame = ImageFrame {
        width_px: f64::from(s.model.camera.width_px),
        height_px: f64::from(s.model.camera.height_px),
        roi_px: [roi.u_min_px, roi.u_max_px, roi.v_min_px, roi.v_max_px],
    };
    if let Err(e) = std::fs::create_dir_all(dir) {
        fail(&format!("{}: {e}", dir.display()));
    }
    let title = format!(
        "{}: keeping the object in the ROI (thesis 5.6)",
        s.scenario.name
    );
    match write_image_paths(dir, "visible_path", &title, frame, &panels) {
        Ok(files) => files.iter().for_each(|f| println!("wrote {}", f.display())),
        Err(e) => fail(&e),
    }
}

fn distance(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

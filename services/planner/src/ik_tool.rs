//! `planner ik`: the IK solutions of the taught view and their visibility.

use std::path::PathBuf;

use common::cli::fatal;
use common::config::Scenario;
use dcc::CollisionModel;
use planner::ik_selection::{
    IkClass, IkSelection, Roi, Scene, SelectionOptions, select_most_visible,
};
use planner::model_side::ModelSide;
use report::image_paths::{PathPanel, write_image_paths};

#[derive(Debug, clap::Args)]
pub struct IkArgs {
    /// Scenario file (TOML, see config/conrod.toml).
    #[arg(long, default_value = "config/conrod.toml", env = "CAVS_SCENARIO")]
    pub scenario: PathBuf,
    /// ROI: the image minus this margin on every side, px.
    #[arg(long, default_value_t = 0.0)]
    pub roi_margin_px: f64,
    /// Then shrink the ROI about its centre by this fraction of each side (0 to 1).
    #[arg(long, default_value_t = 0.0)]
    pub roi_shrink: f64,
    /// Directory for `ik_paths.png`/`.svg` (the image trajectories); none if absent.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

pub fn ik(args: &IkArgs) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("planner", e) };
    let file = args.scenario.display().to_string();
    let s = Scenario::load_or_exit(&args.scenario);
    let m = ModelSide::from_scenario(&s).unwrap_or_else(|e| fail(&format!("{file}: {e}")));
    let collision = CollisionModel::new(&s.model.collision)
        .unwrap_or_else(|e| fail(&format!("{file}: key `model.collision`: {e}")));
    let roi = Roi::from_image(&s.model.camera, args.roi_margin_px)
        .and_then(|r| r.shrunk_about_centre(args.roi_shrink))
        .unwrap_or_else(|e| fail(&format!("--roi-margin-px / --roi-shrink: {e}")));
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
    .unwrap_or_else(|e| fail(&format!("{file}: {e}")));
    print_table(&selection, &roi);
    if let Some(dir) = &args.plot {
        plot(dir, &s, &roi, &selection);
    }
}

fn print_table(selection: &IkSelection, roi: &Roi) {
    println!(
        "{} geometric IK solutions of the taught view; ROI u {:.0}..{:.0} px, v {:.0}..{:.0} px",
        selection.geometric_solutions, roi.u_min_px, roi.u_max_px, roi.v_min_px, roi.v_max_px
    );
    println!(
        "  #  q (rad)                                          class                 margin (px)  visible"
    );
    for (k, c) in selection.candidates.iter().enumerate() {
        let q: Vec<String> = c.q_rad.iter().map(|v| format!("{v:6.3}")).collect();
        let class = match c.class {
            IkClass::OutOfLimits { joint, value_rad } => {
                format!("q{} = {value_rad:.3} out", joint + 1)
            }
            IkClass::InCollision { distance_m } => format!("collision {distance_m:.3} m"),
            IkClass::Feasible { distance_m } => format!("feasible {distance_m:.3} m"),
        };
        let (margin, visible) = c.visibility.as_ref().map_or(("-".into(), "-"), |v| {
            (
                format!("{:.1}", v.margin_px),
                if v.continuous { "yes" } else { "no" },
            )
        });
        let chosen = if selection.choice == Ok(k) {
            "  <- most robustly visible (eq. 5.9)"
        } else {
            ""
        };
        println!(
            "  {}  [{}]  {class:<21} {margin:>11}  {visible}{chosen}",
            c.solution_index + 1,
            q.join(", ")
        );
    }
    let in_limits = selection
        .candidates
        .iter()
        .filter(|c| !matches!(c.class, IkClass::OutOfLimits { .. }))
        .count();
    let visible = selection
        .candidates
        .iter()
        .filter(|c| !matches!(c.class, IkClass::OutOfLimits { .. }))
        .filter(|c| c.visibility.as_ref().is_some_and(|v| v.continuous))
        .count();
    println!("in limits: {in_limits}, of those continuously visible: {visible}");
    if let Err(why) = selection.choice {
        println!("no choice: {why}");
    }
}

fn plot(dir: &std::path::Path, s: &Scenario, roi: &Roi, selection: &IkSelection) {
    let panels: Vec<PathPanel> = selection
        .candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| !matches!(c.class, IkClass::OutOfLimits { .. }))
        .filter_map(|(k, c)| {
            let v = c.visibility.as_ref()?;
            let mark = if selection.choice == Ok(k) {
                ", chosen"
            } else {
                ""
            };
            Some(PathPanel {
                title: format!(
                    "solution {}: margin {:.1} px{}{mark}",
                    c.solution_index + 1,
                    v.margin_px,
                    if v.continuous { "" } else { ", leaves the ROI" }
                ),
                paths_px: v.image_paths_px.clone(),
            })
        })
        .collect();
    let frame = crate::image_frame(&s.model.camera, roi);
    let title = format!(
        "{}: image trajectories of the in-limit IK solutions",
        s.scenario.name
    );
    crate::save_plot(dir, |dir| {
        write_image_paths(dir, "ik_paths", &title, frame, &panels)
    });
}

//! `planner`: planning on a scenario's MODEL (what the controller side
//! believes: `[model]`, `[model.camera]`, `[model.collision]`, `[robot]`,
//! `[teach]`).
//!
//! `planner serve` is the planning service: it builds the roadmap of the
//! model workspace once (seeded) and answers `{ns}/planning/plan` requests
//! (`planner::service::answer`) until shut down.
//!
//! `planner ik --scenario FILE` lists every closed-form IK solution of the
//! taught camera pose with its class (outside the joint limits, in
//! collision, feasible) and the visibility margin of its linear joint
//! interpolation from `[robot] q_start_rad` (thesis 5.4, eq. 5.9), names the
//! most robustly visible one, and with `--plot DIR` draws the image
//! trajectories of the in-limit solutions (thesis Fig. 5.4).

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use common::bus::{Bus, PlanCheck, SHUTDOWN_POLL, install_shutdown_handler, shutdown_requested};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::Scenario;
use common::msg::{plan_status, process_state, read_text};
use common::robot::ArmModel;
use common::timing::now_ns;
use dcc::CollisionModel;
use nalgebra::Point3;
use planner::ik_selection::{
    IkClass, IkSelection, Roi, Scene, SelectionOptions, select_most_visible,
};
use planner::prm::{PrmOptions, Roadmap, SweepBound};
use planner::service::{PlannerModel, answer};
use report::image_paths::{ImageFrame, PathPanel, write_image_paths};

/// Planning tools on a scenario's model.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// IK solutions of the taught view, classified and ranked by visibility (thesis 5.4).
    Ik(IkArgs),
    /// The planning service on {ns}/planning/plan.
    Serve(ServeArgs),
}

#[derive(Debug, clap::Args)]
struct ServeArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Roadmap configurations sampled at start (kept when collision free).
    #[arg(long, default_value_t = 600)]
    vertices: usize,
    /// Seed of the roadmap: the same seed gives the same roadmap.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The object must stay this far inside the image border along a path kept in view, px.
    #[arg(long, default_value_t = 20.0)]
    roi_margin_px: f64,
    /// The goal box may grow to this factor of the closed-loop bounds (eq. 6.60, >= 1).
    #[arg(long, default_value_t = 1.5)]
    max_box_growth: f64,
}

#[derive(Debug, clap::Args)]
struct IkArgs {
    /// Scenario file (TOML, see config/conrod.toml).
    #[arg(long, default_value = "config/conrod.toml", env = "CAVS_SCENARIO")]
    scenario: PathBuf,
    /// ROI: the image minus this margin on every side, px.
    #[arg(long, default_value_t = 0.0)]
    roi_margin_px: f64,
    /// Then shrink the ROI about its centre by this fraction of each side (0 to 1).
    #[arg(long, default_value_t = 0.0)]
    roi_shrink: f64,
    /// Directory for `ik_paths.png`/`.svg` (the image trajectories); none if absent.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

fn main() {
    init_logging();
    match Args::parse().command {
        Command::Ik(args) => ik(&args),
        Command::Serve(args) => serve(&args),
    }
}

fn serve(args: &ServeArgs) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("planner", e) };
    let file = args.common.scenario.display().to_string();
    let s = Scenario::load_or_exit(&args.common.scenario);
    if !(args.max_box_growth.is_finite() && args.max_box_growth >= 1.0) {
        fail(&format!(
            "--max-box-growth {}: expected a number >= 1",
            args.max_box_growth
        ));
    }
    let collision = CollisionModel::new(&s.model.collision)
        .unwrap_or_else(|e| fail(&format!("{file}: key `model.collision`: {e}")));
    let options = PrmOptions {
        vertex_samples: args.vertices,
        bound: SweepBound::PerPartSegment,
        ..PrmOptions::default()
    };
    let started = now_ns();
    let roadmap = Roadmap::build(&collision, &options, args.seed)
        .unwrap_or_else(|e| fail(&format!("roadmap: {e}")));
    let st = roadmap.stats();
    tracing::info!(
        "roadmap: {} of {} vertices kept, {} of {} edges certified, in {:.2} s",
        st.vertices_kept,
        st.vertices_tried,
        st.edges_certified,
        st.edges_tried,
        (now_ns() - started) as f64 * 1e-9
    );
    let model = PlannerModel {
        arm: ArmModel::crs_a465(),
        camera: s.model.camera,
        e_t_c: s
            .model
            .e_t_c
            .to_isometry()
            .unwrap_or_else(|e| fail(&format!("{file}: key `model.e_t_c`: {e}"))),
        object_points_m: s
            .model
            .object_points_m
            .iter()
            .map(|p| Point3::from(*p))
            .collect(),
        collision,
        roadmap,
        roi: Roi::from_image(&s.model.camera, args.roi_margin_px)
            .unwrap_or_else(|e| fail(&format!("--roi-margin-px: {e}"))),
        max_box_growth: args.max_box_growth,
    };
    if let Err(e) = install_shutdown_handler() {
        fail(&e);
    }
    let bus = Bus::open(&args.common.ns, "planner").unwrap_or_else(|e| fail(&e));
    let server = bus.server::<PlanCheck>().unwrap_or_else(|e| fail(&e));
    let mut status = bus.status_reporter(0).unwrap_or_else(|e| fail(&e));
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!("planner serving {}/planning/plan", args.common.ns);
    while !shutdown_requested() {
        let _ = status.tick();
        let served = server.serve_for(SHUTDOWN_POLL, |request| {
            let woke = now_ns();
            let response = answer(&model, request);
            let why = read_text(&response.reason);
            if response.status == plan_status::PLANNED {
                tracing::info!("plan {}: {why}", request.header.seq);
            } else {
                tracing::warn!(
                    "plan {}: {}: {why}",
                    request.header.seq,
                    plan_status::name(response.status)
                );
                status.record_error(&why);
            }
            status.record_cycle(
                woke.saturating_sub(request.header.stamp_ns),
                now_ns() - woke,
            );
            response
        });
        if let Err(e) = served {
            fail(&e);
        }
    }
    status.set_state(process_state::FINISHED);
    let _ = status.publish_now();
}

fn ik(args: &IkArgs) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("planner", e) };
    let file = args.scenario.display().to_string();
    let s = Scenario::load_or_exit(&args.scenario);
    let pose = |what: &str, spec: &common::config::PoseSpec| {
        spec.to_isometry()
            .unwrap_or_else(|e| fail(&format!("{file}: key `{what}`: {e}")))
    };
    let e_t_c = pose("model.e_t_c", &s.model.e_t_c);
    let b_t_o = pose("model.object_pose", &s.model.object_pose);
    let o_t_c_desired = pose("teach.camera_in_object", &s.teach.camera_in_object);
    let points: Vec<Point3<f64>> = s
        .model
        .object_points_m
        .iter()
        .map(|p| Point3::from(*p))
        .collect();
    let arm = ArmModel::crs_a465();
    let collision = CollisionModel::new(&s.model.collision)
        .unwrap_or_else(|e| fail(&format!("{file}: key `model.collision`: {e}")));
    let roi = Roi::from_image(&s.model.camera, args.roi_margin_px)
        .and_then(|r| r.shrunk_about_centre(args.roi_shrink))
        .unwrap_or_else(|e| fail(&format!("--roi-margin-px / --roi-shrink: {e}")));
    let scene = Scene {
        arm: &arm,
        camera: &s.model.camera,
        e_t_c: &e_t_c,
        b_t_o: &b_t_o,
        o_points_m: &points,
    };
    let selection = select_most_visible(
        &scene,
        &collision,
        &s.robot.q_start_rad,
        &o_t_c_desired.inverse(),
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
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("planner", e) };
    if let Err(e) = std::fs::create_dir_all(dir) {
        fail(&format!("{}: {e}", dir.display()));
    }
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
    let frame = ImageFrame {
        width_px: f64::from(s.model.camera.width_px),
        height_px: f64::from(s.model.camera.height_px),
        roi_px: [roi.u_min_px, roi.u_max_px, roi.v_min_px, roi.v_max_px],
    };
    let title = format!(
        "{}: image trajectories of the in-limit IK solutions",
        s.scenario.name
    );
    match write_image_paths(dir, "ik_paths", &title, frame, &panels) {
        Ok(files) => {
            for f in files {
                println!("wrote {}", f.display());
            }
        }
        Err(e) => fail(&e),
    }
}

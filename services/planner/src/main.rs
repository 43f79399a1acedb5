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
//!
//! `planner bounds --scenario FILE` bounds the closed-loop goal under the
//! thesis's 6.7.4 pose spread (linear, eq. 6.51, and nonlinear, 6.52-6.59),
//! servos on the model to convergence for seeded perturbations of the
//! object pose, counts the goals inside each bound and with `--plot DIR`
//! draws them per joint pair (thesis Figs. 6.11-6.13).
//!
//! `planner visible --scenario FILE` checks the straight joint interpolation
//! to the taught view (optionally backed off or rolled) against a shrunk
//! ROI with the DVC and inserts virtual-IBVS vertices until every segment is
//! certified (thesis 5.6, Figs. 5.8-5.10).

mod bounds_tool;
mod ik_tool;
mod serve;
mod visible_tool;

use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};
use common::camera::CameraIntrinsics;
use common::cli::{fatal, init_logging};
use planner::ik_selection::Roi;
use report::image_paths::ImageFrame;

/// Planning on a scenario's model: the planning service and its tools.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// IK solutions of the taught view, classified and ranked by visibility (thesis 5.4).
    Ik(ik_tool::IkArgs),
    /// Closed-loop goal bounds under the 6.7.4 pose spread against servoed goals (thesis 6.7.3).
    Bounds(bounds_tool::BoundsArgs),
    /// A path kept in a shrunk ROI by virtual-IBVS vertices (thesis 5.6, Figs. 5.8-5.10).
    Visible(visible_tool::VisibleArgs),
    /// The planning service on {ns}/planning/plan.
    Serve(serve::ServeArgs),
}

fn main() {
    init_logging();
    match Args::parse().command {
        Command::Ik(args) => ik_tool::ik(&args),
        Command::Bounds(args) => bounds_tool::bounds(&args),
        Command::Visible(args) => visible_tool::visible(&args),
        Command::Serve(args) => serve::serve(&args),
    }
}

/// Creates `dir`, draws into it, and prints the files written; a failure
/// is one line and exit 1.
fn save_plot(dir: &Path, draw: impl FnOnce(&Path) -> Result<Vec<PathBuf>, String>) {
    if let Err(e) = std::fs::create_dir_all(dir) {
        fatal("planner", format!("{}: {e}", dir.display()));
    }
    match draw(dir) {
        Ok(files) => files.iter().for_each(|f| println!("wrote {}", f.display())),
        Err(e) => fatal("planner", e),
    }
}

/// The model camera's image with `roi` drawn in it.
fn image_frame(camera: &CameraIntrinsics, roi: &Roi) -> ImageFrame {
    ImageFrame {
        width_px: f64::from(camera.width_px),
        height_px: f64::from(camera.height_px),
        roi_px: [roi.u_min_px, roi.u_max_px, roi.v_min_px, roi.v_max_px],
    }
}

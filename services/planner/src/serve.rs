//! `planner serve`: the roadmap built once, then `{ns}/planning/plan` answered.

use common::bus::{Bus, PlanCheck, SHUTDOWN_POLL, install_shutdown_handler, shutdown_requested};
use common::cli::{CommonArgs, fatal};
use common::config::Scenario;
use common::msg::{plan_status, process_state, read_text};
use common::timing::now_ns;
use dcc::CollisionModel;
use planner::bounds::CalibrationTolerances;
use planner::ik_selection::Roi;
use planner::model_side::ModelSide;
use planner::prm::{JointMetric, PrmOptions, Roadmap, SweepBound};
use planner::service::{PlannerModel, answer};

#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Roadmap configurations sampled at start (kept when collision free).
    #[arg(long, default_value_t = 600)]
    pub vertices: usize,
    /// Longest roadmap edge, as the sweep sum_j r_j |dq_j| of eq. 6.43, m
    /// (shorter edges make a sparser roadmap; each is certified in pieces).
    #[arg(long, default_value_t = 1.5)]
    pub max_edge_m: f64,
    /// Seed of the roadmap: the same seed gives the same roadmap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The object must stay this far inside the image border along a path kept in view, px.
    #[arg(long, default_value_t = 20.0)]
    pub roi_margin_px: f64,
    /// The goal box may grow to this factor of the closed-loop bounds (eq. 6.60, >= 1).
    #[arg(long, default_value_t = 1.5)]
    pub max_box_growth: f64,
    /// Calibration tolerance of EKF-with-calibration requests: |f_true / f_model - 1|.
    #[arg(long, default_value_t = CalibrationTolerances::HAND_MEASURED.focal_rel)]
    pub focal_tolerance: f64,
    /// ... of the principal point, px.
    #[arg(long, default_value_t = CalibrationTolerances::HAND_MEASURED.principal_point_px)]
    pub principal_point_tolerance_px: f64,
    /// ... of eTc's translation, m.
    #[arg(long, default_value_t = CalibrationTolerances::HAND_MEASURED.e_t_c_translation_m)]
    pub e_t_c_tolerance_m: f64,
    /// ... of eTc's rotation, deg.
    #[arg(long, default_value_t = CalibrationTolerances::HAND_MEASURED.e_t_c_rotation_rad.to_degrees())]
    pub e_t_c_tolerance_deg: f64,
    /// ... of every object model point, m.
    #[arg(long, default_value_t = CalibrationTolerances::HAND_MEASURED.object_point_m)]
    pub object_point_tolerance_m: f64,
}

impl ServeArgs {
    fn tolerances(&self) -> Result<CalibrationTolerances, String> {
        for (flag, v) in [
            ("--focal-tolerance", self.focal_tolerance),
            (
                "--principal-point-tolerance-px",
                self.principal_point_tolerance_px,
            ),
            ("--e-t-c-tolerance-m", self.e_t_c_tolerance_m),
            ("--e-t-c-tolerance-deg", self.e_t_c_tolerance_deg),
            ("--object-point-tolerance-m", self.object_point_tolerance_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{flag} {v}: expected a finite number >= 0"));
            }
        }
        Ok(CalibrationTolerances {
            focal_rel: self.focal_tolerance,
            principal_point_px: self.principal_point_tolerance_px,
            e_t_c_translation_m: self.e_t_c_tolerance_m,
            e_t_c_rotation_rad: self.e_t_c_tolerance_deg.to_radians(),
            object_point_m: self.object_point_tolerance_m,
        })
    }
}

pub fn serve(args: &ServeArgs) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("planner", e) };
    let file = args.common.scenario.display().to_string();
    let s = Scenario::load_or_exit(&args.common.scenario);
    if !(args.max_box_growth.is_finite() && args.max_box_growth >= 1.0) {
        fail(&format!(
            "--max-box-growth {}: expected a number >= 1",
            args.max_box_growth
        ));
    }
    let tolerances = args.tolerances().unwrap_or_else(|e| fail(&e));
    let collision = CollisionModel::new(&s.model.collision)
        .unwrap_or_else(|e| fail(&format!("{file}: key `model.collision`: {e}")));
    let options = PrmOptions {
        vertex_samples: args.vertices,
        bound: SweepBound::PerPartSegment,
        metric: JointMetric::SweepWeightedM {
            max_edge_m: args.max_edge_m,
        },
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
    let side = ModelSide::from_scenario(&s).unwrap_or_else(|e| fail(&format!("{file}: {e}")));
    let roi = Roi::from_image(&s.model.camera, args.roi_margin_px)
        .unwrap_or_else(|e| fail(&format!("--roi-margin-px: {e}")));
    let model = PlannerModel::new(
        side,
        collision,
        roadmap,
        roi,
        args.max_box_growth,
        tolerances,
    );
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

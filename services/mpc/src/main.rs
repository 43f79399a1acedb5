//! `mpc`: the MPC visual servo controller (thesis 6.4, 6.8) as a process.
//!
//! Re-plans on every `{ns}/vision/features` message (the camera rate): one
//! SQP step of eq. 6.24 from the joint server's current reference, the plan
//! checked by the collision service (`{ns}/safety/collision`) and re-solved
//! inside its box when not certified (eq. 6.62), then one
//! `{ns}/robot/joint_command` to reach q(1|k) in dt, carrying the features'
//! `origin_ns`, and one `{ns}/control/status`. The prediction moves the
//! object at the observer's estimated twist (`{ns}/vision/pose`). Features
//! lost while the tracker still reports are coasted on the model's
//! prediction, then searched for back along the recent path
//! (`model.mpc.vision_*`). Stops the arm in place and exits non-zero if
//! vision is lost, the QP fails or the collision check forbids motion;
//! exits 0 once converged.

mod checked;
mod follow;
mod lost;
mod report;
mod run;
mod settings;
mod step;

use std::path::PathBuf;

use clap::Parser;
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::Scenario;
use common::reference::ReferenceFeatures;
use common::robot::{ArmModel, JointLimits};
use follow::{PlanMode, PlanSettings};
use mpc::path_plan::{PlanAsk, desired_view};
use mpc::{MpcController, PredictionModel};

/// MPC visual servo controller on the cavs topics.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Reference features from the teach step (reference_features.toml).
    #[arg(long)]
    reference: PathBuf,
    /// Thesis-pure mode: keep the rough object pose (no refresh from the
    /// observer), overriding `model.mpc.refresh_pose_from_observer`.
    #[arg(long)]
    pure: bool,
    /// Do not ask the collision service (no whole-arm collision constraints).
    #[arg(long)]
    no_dcc: bool,
    /// How long to wait for the collision service's answer, ms.
    #[arg(long, default_value_t = 30.0)]
    dcc_timeout_ms: f64,
    /// Share of the frame period the SQP may use before it must stop
    /// iterating (the first iteration always runs).
    #[arg(long, default_value_t = 0.5)]
    budget_fraction: f64,
    /// Stop the arm with a reason when the feature error has not improved
    /// for this long (a blocked route, a local minimum), s.
    #[arg(long, default_value_t = 10.0)]
    stall_timeout_s: f64,
    /// When to ask the planner (`{ns}/planning/plan`) for a certified path
    /// to the taught view (thesis 6.7.5).
    #[arg(long, value_enum, default_value_t = PlanMode::WhenBlocked)]
    plan: PlanMode,
    /// With a planner: a route bounded by the collision boxes without
    /// progress for this long is blocked, and a plan is asked for, s.
    #[arg(long, default_value_t = 3.0)]
    blocked_timeout_s: f64,
    /// With a planner: no progress for this long while no collision box
    /// binds is a local minimum of the image cost (the features cannot
    /// all get closer, e.g. a 180 deg turn about the optical axis), and a
    /// plan to the taught view is asked for, s (below --stall-timeout-s).
    #[arg(long, default_value_t = 5.0)]
    local_minimum_timeout_s: f64,
    /// With an input missing (features past `model.mpc.vision_timeout_s`,
    /// or no collision answer) the arm is held at rest this long for it to
    /// return (a restarted service) before the controller stops for good, s.
    #[arg(long, default_value_t = 10.0)]
    input_wait_s: f64,
    /// How long to wait for the planner's answer (it builds its roadmap first), s.
    #[arg(long, default_value_t = 30.0)]
    plan_timeout_s: f64,
    /// Plans one run may follow.
    #[arg(long, default_value_t = 3)]
    max_plans: u32,
    /// Sigmas of the EKF pose covariance the plan's goal box must hold
    /// (plus the planner's calibration tolerances).
    #[arg(long, default_value_t = 3.0)]
    plan_k_sigma: f64,
    /// Plan with the EKF covariance alone, without the planner's
    /// calibration tolerances (overconfident: the calibration bias is not in it).
    #[arg(long)]
    plan_ekf_only: bool,
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("mpc", e) };
    if !(args.dcc_timeout_ms > 0.0 && args.dcc_timeout_ms.is_finite()) {
        fail(&format!(
            "--dcc-timeout-ms: {} is not a positive number of ms",
            args.dcc_timeout_ms
        ));
    }
    if !(args.budget_fraction > 0.0 && args.budget_fraction <= 1.0) {
        fail(&format!(
            "--budget-fraction: {} is outside (0, 1]",
            args.budget_fraction
        ));
    }
    if !(args.stall_timeout_s > 0.0 && args.stall_timeout_s.is_finite()) {
        fail(&format!(
            "--stall-timeout-s: {} is not a positive number of seconds",
            args.stall_timeout_s
        ));
    }
    for (flag, v) in [
        ("--blocked-timeout-s", args.blocked_timeout_s),
        ("--local-minimum-timeout-s", args.local_minimum_timeout_s),
        ("--input-wait-s", args.input_wait_s),
        ("--plan-timeout-s", args.plan_timeout_s),
        ("--plan-k-sigma", args.plan_k_sigma),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            fail(&format!("{flag}: {v} is not a positive number"));
        }
    }
    let m = &scenario.model;
    let arm = ArmModel::new(
        *ArmModel::crs_a465().dh(),
        JointLimits {
            q_min_rad: scenario.robot.q_min_rad,
            q_max_rad: scenario.robot.q_max_rad,
        },
    )
    .unwrap_or_else(|e| fail(&e));
    let model = PredictionModel {
        arm,
        camera: m.camera,
        e_t_c: m.e_t_c.to_isometry().unwrap_or_else(|e| fail(&e)),
        object_points_m: m
            .object_points_m
            .iter()
            .map(|p| nalgebra::Point3::from(*p))
            .collect(),
    };
    let reference =
        ReferenceFeatures::load(&args.reference, model.len()).unwrap_or_else(|e| e.exit());
    let mut desired_px = vec![[f64::NAN; 2]; model.len()];
    for f in &reference.features {
        desired_px[f.model_index as usize] = [f.u_px, f.v_px];
    }
    if let Some(j) = desired_px.iter().position(|p| !p[0].is_finite()) {
        fail(&format!(
            "{}: model point {j} has no reference feature; every point needs one",
            args.reference.display()
        ));
    }
    let mut config = m.mpc.clone();
    if args.pure {
        config.refresh_pose_from_observer = false;
    }
    let controller = MpcController::new(&config, model, scenario.robot.scaled_qd_max_rad_s())
        .unwrap_or_else(|e| fail(&e));
    let rough_b_t_o = m.object_pose.to_isometry().unwrap_or_else(|e| fail(&e));
    // The taught view the planner plans to, as the reference image shows it.
    // Planning from the start needs it; planning only when blocked is a
    // fallback, so a reference the model cannot explain (features partly
    // hidden in the reference image) turns it off instead of refusing to servo.
    let mut plan_mode = args.plan;
    let o_t_c_desired = match plan_mode {
        PlanMode::Never => nalgebra::Isometry3::identity(),
        _ => match desired_view(controller.model(), &desired_px, &[]) {
            Ok(view) => view,
            Err(e) if plan_mode == PlanMode::WhenBlocked => {
                tracing::warn!(
                    "{}: {e}: planning around a blocked route is off for this run",
                    args.reference.display()
                );
                plan_mode = PlanMode::Never;
                nalgebra::Isometry3::identity()
            }
            Err(e) => fail(&format!(
                "{}: {e} (needed by --plan {plan_mode:?})",
                args.reference.display()
            )),
        },
    };
    let planning = PlanSettings {
        mode: plan_mode,
        ask: PlanAsk {
            o_t_c_desired,
            keep_visible: true,
            k_sigma: args.plan_k_sigma,
            with_calibration: !args.plan_ekf_only,
        },
        timeout: std::time::Duration::from_secs_f64(args.plan_timeout_s),
        max_plans: args.max_plans,
        min_segment_s: scenario.joint_server.min_segment_s,
        max_segment_s: scenario.joint_server.max_segment_s,
    };
    let settings = run::Settings {
        ns: args.common.ns.clone(),
        config,
        desired_px,
        rough_b_t_o,
        use_dcc: !args.no_dcc,
        dcc_timeout: std::time::Duration::from_secs_f64(args.dcc_timeout_ms * 1e-3),
        budget_fraction: args.budget_fraction,
        stall_window_s: args.stall_timeout_s,
        limits: common::trajectory::CommandLimits::of_robot(&scenario.robot),
        planning,
        blocked_window_s: args.blocked_timeout_s,
        local_minimum_window_s: args.local_minimum_timeout_s,
        input_wait_s: args.input_wait_s,
    };
    let code = run::run(controller, &settings).unwrap_or_else(|e| fail(&e));
    std::process::exit(code);
}

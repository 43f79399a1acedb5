//! `ibvs`: classic image-based visual servoing (thesis 3.3.2, eq. 3.21 with
//! the damped least-squares inverses of Appendix C) as a drop-in controller
//! on the MPC's topics, run by the controller runtime (`controller::run`:
//! deadlines, timeouts, command shaping, convergence, status, exit codes).
//! The law is [`ibvs::IbvsLaw`].
//!
//! Exit codes: 0 converged (or stopped by SIGTERM/SIGINT), 1 stopped with a
//! reason (vision lost, joint limit, no progress, a fault), 2 bad
//! configuration or options.

use clap::Parser;
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::{CONFIG_ERROR_EXIT_CODE, Scenario};
use controller::RuntimeArgs;
use ibvs::{IbvsGains, IbvsLaw, IbvsModel};
use nalgebra::Point3;

/// Classic image-based visual servoing (thesis eq. 3.21) on the cavs topics.
///
/// v_c = -lambda L^+ (s - s*) with s, s* in normalized image coordinates and
/// L the stacked eq. 3.23; qd = J_c^+ v_c with the model camera Jacobian.
/// Both inverses are damped least squares (App. C, the scenario's
/// [model.dls]). Depths Z from the model object pose ([model] object_pose,
/// refreshed from {ns}/vision/pose). Only the joint velocity limits are
/// respected (uniform scaling); no FOV, joint-limit or collision handling:
/// the runtime stops the run with a reason when the law pins a joint at its
/// limit or makes no progress. Exit 0 when converged or stopped by a
/// signal, 1 when stopped with a reason, 2 on bad options or configuration.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    runtime: RuntimeArgs,
    /// Gain lambda of eq. 3.20, 1/s: the exponential rate of the image
    /// error while the velocity limits do not bind.
    #[arg(long, default_value_t = 1.0, value_name = "1/s")]
    lambda_per_s: f64,
    /// Keep the rough [model] object_pose for the depths instead of
    /// refreshing it from the observer's bTo.
    #[arg(long)]
    no_pose_refresh: bool,
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    if !(args.lambda_per_s.is_finite() && args.lambda_per_s > 0.0) {
        eprintln!(
            "ibvs: --lambda-per-s {}: expected a finite number > 0",
            args.lambda_per_s
        );
        std::process::exit(CONFIG_ERROR_EXIT_CODE);
    }
    let settings = controller::settings_or_exit("ibvs", &args.runtime, &args.common.ns, &scenario);
    let model_cfg = &scenario.model;
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("ibvs", e) };
    let model = IbvsModel {
        arm: common::robot::ArmModel::crs_a465(),
        e_t_c: model_cfg.e_t_c.to_isometry().unwrap_or_else(|e| fail(&e)),
        camera: model_cfg.camera,
        object_points_m: model_cfg
            .object_points_m
            .iter()
            .map(|p| Point3::from(*p))
            .collect(),
    };
    let gains = IbvsGains {
        lambda_per_s: args.lambda_per_s,
        dls_kappa_max: model_cfg.dls.kappa_max,
        dls_eps: model_cfg.dls.eps,
        min_features: settings.min_features,
        qd_max_rad_s: scenario.robot.scaled_qd_max_rad_s(),
        velocity_fraction: settings.velocity_fraction,
        segment_limits: settings.limits,
    };
    let rough_b_t_o = model_cfg
        .object_pose
        .to_isometry()
        .unwrap_or_else(|e| fail(&e));
    tracing::info!(
        lambda_per_s = args.lambda_per_s,
        pose_refresh = !args.no_pose_refresh,
        "ibvs: eq. 3.21 with DLS inverses"
    );
    let mut law = IbvsLaw::new(model, gains, rough_b_t_o, !args.no_pose_refresh);
    std::process::exit(controller::run(&mut law, &settings))
}

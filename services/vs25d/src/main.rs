//! `vs25d`: 2 1/2-D visual servoing (thesis 3.2, with the virtual-parallax
//! homography of appendix A and its decomposition of appendix B) as a
//! drop-in controller on the MPC's topics, run by the controller runtime
//! (`controller::run`: deadlines, timeouts, command shaping, convergence,
//! status, exit codes). The law is [`vs25d::Vs25dLaw`].
//!
//! Reads `{ns}/vision/features` (the tracked pixels per model point) and
//! `{ns}/robot/joint_state`; writes `{ns}/robot/joint_command` and
//! `{ns}/control/status` (through the runtime). It does not use the
//! observer's `{ns}/vision/pose`: the law needs no object pose, only the
//! reference image (`--reference`) and, once at start-up, d* from the
//! taught view (PnP of the reference features on `[model]
//! object_points_m`). From the scenario it reads `[model]` e_t_c, camera,
//! object_points_m and dls.
//!
//! Exit codes: 0 converged (or stopped by SIGTERM/SIGINT), 1 stopped with a
//! reason (vision lost, joint limit, no progress, a fault), 2 bad
//! configuration or options (including reference features that no pose of
//! the object model explains).

use clap::{Parser, ValueEnum};
use common::cli::{CommonArgs, init_logging};
use common::config::{CONFIG_ERROR_EXIT_CODE, Scenario};
use controller::RuntimeArgs;
use nalgebra::Point3;
use vs25d::{MethodChoice, Vs25dGains, Vs25dLaw, Vs25dModel};

/// Homography estimator (thesis appendix A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Method {
    /// Planar fit when all points fit one homography to
    /// --planar-tolerance-px (planar target, or no translation yet), else
    /// the virtual parallax.
    Auto,
    /// Planar target: the linear system of eq. A.2 on all points (>= 4).
    Planar,
    /// Non-planar target: virtual parallax (A.3, >= 8 points); fails while
    /// the camera has not translated.
    Parallax,
}

/// 2 1/2-D visual servoing (thesis 3.2) on the cavs topics.
///
/// e = [x - x*, y - y*, log(Z/Z*), theta r] (eq. 3.4) of a reference point
/// and the rotation from the homography of a virtual plane through three
/// features (appendices A, B), v_c = -lambda L^-1 e (eq. 3.13), qd = J_c^+
/// v_c with the model camera Jacobian and the DLS inverse of appendix C
/// ([model.dls]). d* from the taught view (PnP of the reference features).
/// Only the joint velocity limits are respected (uniform scaling); no FOV,
/// joint-limit or collision handling. Exit 0 when converged or stopped by a
/// signal, 1 when stopped with a reason, 2 on bad options or configuration.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    runtime: RuntimeArgs,
    /// Gain lambda of eq. 3.12, 1/s: the exponential rate of every error
    /// component while the velocity limits do not bind.
    #[arg(long, default_value_t = 0.7, value_name = "1/s")]
    lambda_per_s: f64,
    /// Homography estimator.
    #[arg(long, value_enum, default_value_t = Method::Auto)]
    homography: Method,
    /// With --homography auto: the points count as related by one
    /// homography (no measurable parallax) up to this RMS transfer error, px.
    #[arg(long, default_value_t = 1.0, value_name = "PX")]
    planar_tolerance_px: f64,
    /// |t/d*| below which the decomposition's plane normal is not trusted
    /// (undetermined without translation) and the previous one is kept.
    #[arg(long, default_value_t = 0.02, value_name = "RATIO")]
    min_translation_for_normal: f64,
}

/// One line on stderr and the configuration exit code.
fn config_error(message: impl std::fmt::Display) -> ! {
    eprintln!("vs25d: {message}");
    std::process::exit(CONFIG_ERROR_EXIT_CODE)
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    for (name, value, strict) in [
        ("--lambda-per-s", args.lambda_per_s, true),
        ("--planar-tolerance-px", args.planar_tolerance_px, false),
        (
            "--min-translation-for-normal",
            args.min_translation_for_normal,
            false,
        ),
    ] {
        let ok = value.is_finite() && (value > 0.0 || (!strict && value == 0.0));
        if !ok {
            let bound = if strict { "> 0" } else { ">= 0" };
            config_error(format!("{name} {value}: expected a finite number {bound}"));
        }
    }
    let settings = controller::settings_or_exit("vs25d", &args.runtime, &args.common.ns, &scenario);
    let model_cfg = &scenario.model;
    let scenario_file = args.common.scenario.display();
    let e_t_c = model_cfg
        .e_t_c
        .to_isometry()
        .unwrap_or_else(|e| config_error(format!("{scenario_file}: [model] e_t_c: {e}")));
    let model = Vs25dModel {
        arm: common::robot::ArmModel::crs_a465(),
        e_t_c,
        camera: model_cfg.camera,
        object_points_m: model_cfg
            .object_points_m
            .iter()
            .map(|p| Point3::from(*p))
            .collect(),
    };
    let method = match args.homography {
        Method::Auto => MethodChoice::Auto,
        Method::Planar => MethodChoice::Planar,
        Method::Parallax => MethodChoice::VirtualParallax,
    };
    let gains = Vs25dGains {
        lambda_per_s: args.lambda_per_s,
        method,
        planar_tolerance_px: args.planar_tolerance_px,
        min_translation_for_normal: args.min_translation_for_normal,
        dls_kappa_max: model_cfg.dls.kappa_max,
        dls_eps: model_cfg.dls.eps,
        min_features: settings.min_features,
    };
    let mut law = Vs25dLaw::new(model, gains, &settings.desired_px).unwrap_or_else(|e| {
        let reference = args
            .runtime
            .reference_path()
            .map_or_else(|e| e, |p| p.display().to_string());
        config_error(format!(
            "no d*: the taught view of {reference} failed ({e}); expected reference features \
             that a pose of [model] object_points_m of {scenario_file} explains"
        ))
    });
    tracing::info!(
        lambda_per_s = args.lambda_per_s,
        homography = ?args.homography,
        "vs25d: 2 1/2-D visual servoing (eq. 3.13) with DLS J_c^+"
    );
    std::process::exit(controller::run(&mut law, &settings))
}

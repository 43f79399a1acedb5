//! `ibvs`: classic image-based visual servoing (thesis 3.3.2, eq. 3.21 with
//! the damped least-squares inverses of Appendix C) as a drop-in controller
//! on the MPC's topics. Reads `{ns}/vision/features`, `{ns}/robot/joint_state`
//! and (for the depths) `{ns}/vision/pose`; writes one
//! `{ns}/robot/joint_command` and one `{ns}/control/status` per control
//! period, on absolute deadlines. The law is [`ibvs::step`].
//!
//! Exit codes: 0 converged (or stopped by SIGTERM/SIGINT), 1 vision lost or
//! another runtime failure, 2 bad configuration or options.

mod inputs;
mod runner;

use std::path::PathBuf;

use clap::Parser;
use common::bus::{Bus, install_shutdown_handler};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::{CONFIG_ERROR_EXIT_CODE, Scenario};
use common::msg::MAX_FEATURES;
use common::reference::{REFERENCE_FEATURES_FILE, ReferenceFeatures};
use common::trajectory::CommandLimits;
use ibvs::{IbvsGains, IbvsModel};
use nalgebra::Point3;

use runner::{Runner, RunnerConfig};

/// Classic image-based visual servoing (thesis eq. 3.21) on the cavs topics.
///
/// v_c = -lambda L^+ (s - s*) with s, s* in normalized image coordinates and
/// L the stacked eq. 3.23; qd = J_c^+ v_c with the model camera Jacobian.
/// Both inverses are damped least squares (App. C, the scenario's
/// [model.dls]). Depths Z from the model object pose ([model] object_pose,
/// refreshed from {ns}/vision/pose). Only the joint velocity limits are
/// respected (uniform scaling); no FOV, joint-limit or collision handling.
/// One joint command and one control status per period; exit 0 when
/// converged or stopped by a signal, 1 when vision was lost or on a fault,
/// 2 on bad options or configuration.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Reference features of the teach step [default:
    /// $CAVS_RUN_DIR/reference_features.toml, as set by the launcher].
    #[arg(long, value_name = "FILE", env = "CAVS_REFERENCE")]
    reference: Option<PathBuf>,
    /// Gain lambda of eq. 3.20, 1/s: the exponential rate of the image
    /// error while the velocity limits do not bind.
    #[arg(long, default_value_t = 1.0, value_name = "1/s")]
    lambda_per_s: f64,
    /// Control period and joint-command segment duration, s (30 Hz: 0.0333).
    #[arg(long, default_value_t = 0.1, value_name = "S")]
    dt_s: f64,
    /// Converged when the RMS pixel error stays at or below this, px (the
    /// MPC's value, so both controllers finish by the same rule).
    #[arg(long, default_value_t = 0.5, value_name = "PX")]
    converge_rms_px: f64,
    /// ... for this long (on exposure time stamps), s.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    converge_hold_s: f64,
    /// Stop in place and exit 1 when no usable features arrived for this long, s.
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    vision_timeout_s: f64,
    /// Fewest valid features with a reference for a usable frame.
    #[arg(long, default_value_t = 4, value_name = "N")]
    min_features: usize,
    /// Fraction of the scenario's velocity limits (robot.qd_max_rad_s x
    /// robot.velocity_scale) commanded at most, (0, 1].
    #[arg(long, default_value_t = 0.9, value_name = "F")]
    velocity_fraction: f64,
    /// Fraction of the acceleration limits (robot.qdd_max_rad_s2) a
    /// segment's quintic may use, (0, 1]: bounds the velocity change per period.
    #[arg(long, default_value_t = 0.5, value_name = "F")]
    accel_fraction: f64,
    /// Keep the rough [model] object_pose for the depths instead of
    /// refreshing it from the observer's bTo.
    #[arg(long)]
    no_pose_refresh: bool,
}

fn bad_option(line: &str) -> ! {
    eprintln!("ibvs: {line}");
    std::process::exit(CONFIG_ERROR_EXIT_CODE)
}

/// Every option inside its range, or one line and exit code 2.
fn check_options(args: &Args, scenario: &Scenario) {
    let positive = [
        ("--lambda-per-s", args.lambda_per_s),
        ("--converge-rms-px", args.converge_rms_px),
        ("--vision-timeout-s", args.vision_timeout_s),
    ];
    for (name, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            bad_option(&format!("{name} {value}: expected a finite number > 0"));
        }
    }
    if !(args.converge_hold_s.is_finite() && args.converge_hold_s >= 0.0) {
        bad_option(&format!(
            "--converge-hold-s {}: expected a finite number >= 0",
            args.converge_hold_s
        ));
    }
    let js = &scenario.joint_server;
    let (lo, hi) = (js.min_segment_s, js.max_segment_s.min(1.0));
    if !(args.dt_s >= lo && args.dt_s <= hi) {
        bad_option(&format!(
            "--dt-s {}: expected [{lo}, {hi}] s (the joint server's segment range, at most 1 s)",
            args.dt_s
        ));
    }
    for (name, value) in [
        ("--velocity-fraction", args.velocity_fraction),
        ("--accel-fraction", args.accel_fraction),
    ] {
        if !(value > 0.0 && value <= 1.0) {
            bad_option(&format!("{name} {value}: expected (0, 1]"));
        }
    }
    if !(1..=MAX_FEATURES).contains(&args.min_features) {
        bad_option(&format!(
            "--min-features {}: expected 1..={MAX_FEATURES}",
            args.min_features
        ));
    }
}

/// `--reference`, or the teach step's file in the launcher's run directory.
fn reference_path(args: &Args) -> PathBuf {
    if let Some(path) = &args.reference {
        return path.clone();
    }
    match std::env::var_os("CAVS_RUN_DIR") {
        Some(dir) => PathBuf::from(dir).join(REFERENCE_FEATURES_FILE),
        None => bad_option("no reference: give --reference FILE (or run under the launcher)"),
    }
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    check_options(&args, &scenario);
    let model_cfg = &scenario.model;
    let points = model_cfg.object_points_m.len();
    let reference_path = reference_path(&args);
    let reference = ReferenceFeatures::load(&reference_path, points).unwrap_or_else(|e| e.exit());
    let mut desired_px = vec![None; points];
    for f in &reference.features {
        desired_px[f.model_index as usize] = Some([f.u_px, f.v_px]);
    }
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
        min_features: args.min_features,
        qd_max_rad_s: scenario.robot.scaled_qd_max_rad_s(),
        velocity_fraction: args.velocity_fraction,
        segment_limits: CommandLimits {
            accel_share: args.accel_fraction,
            ..CommandLimits::of_robot(&scenario.robot)
        },
    };
    let config = RunnerConfig {
        dt_s: args.dt_s,
        converge_rms_px: args.converge_rms_px,
        converge_hold_s: args.converge_hold_s,
        vision_timeout_s: args.vision_timeout_s,
        pose_refresh: !args.no_pose_refresh,
        rough_b_t_o: model_cfg
            .object_pose
            .to_isometry()
            .unwrap_or_else(|e| fail(&e)),
    };
    if let Err(e) = install_shutdown_handler() {
        fail(&e);
    }
    let bus = Bus::open(&args.common.ns, "ibvs").unwrap_or_else(|e| fail(&e));
    tracing::info!(
        reference = %reference_path.display(),
        features = reference.features.len(),
        lambda_per_s = args.lambda_per_s,
        dt_s = args.dt_s,
        pose_refresh = config.pose_refresh,
        "ibvs running in namespace {}",
        bus.namespace()
    );
    let mut runner =
        Runner::new(&bus, model, gains, desired_px, config).unwrap_or_else(|e| fail(&e));
    let code = runner.run();
    std::process::exit(code)
}

//! `pbvs`: position-based visual servoing with adaptive field-of-view gains
//! (thesis 4.2.3-4.2.4, eq. 4.22 with the damped least-squares inverse of
//! Appendix C) as a drop-in controller on the MPC's topics, run by the
//! controller runtime (`controller::run`: deadlines, timeouts, command
//! shaping, convergence, status, exit codes). The law is [`pbvs::PbvsLaw`].
//!
//! Reads `{ns}/vision/pose` (the observer's bTo: the current cTo through the
//! model kinematics), `{ns}/vision/features` (the adaptive gains' (u, v) and
//! the RMS pixel error the runtime's convergence rule reads) and
//! `{ns}/robot/joint_state`; at start-up the scenario's `[model]` and the
//! teach step's reference features, from which PnP on the object model gives
//! the desired c*To. Writes `{ns}/robot/joint_command`, `{ns}/control/status`
//! and the runtime's heartbeat.
//!
//! Exit codes: 0 converged (or stopped by SIGTERM/SIGINT), 1 stopped with a
//! reason (vision or pose lost, joint limit, no progress, a fault), 2 bad
//! configuration or options, or reference features no pose explains.

use clap::{Parser, ValueEnum};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::{CONFIG_ERROR_EXIT_CODE, Scenario};
use controller::RuntimeArgs;
use nalgebra::Point3;
use pbvs::{
    AdaptiveGains, BellCurve, ErrorFrame, FovPoint, PbvsGains, PbvsLaw, PbvsModel, desired_c_t_o,
};

/// The translation part of e_PBVS.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FrameArg {
    /// c*t_c, the camera in the desired camera frame (eq. 4.1): a straight
    /// camera path (thesis tasks 1 and 2); the image is not controlled, and
    /// the x-y translation the adaptive gains keep does not recentre it.
    Target,
    /// c t_o - c* t_o of the object's centre in the current camera: a
    /// straight image path of the centre, and the x-y translation the
    /// adaptive gains keep recentres the object (thesis task 3, 4.5.3).
    Camera,
}

/// Where the bell curve reads (u, v).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FovPointArg {
    /// The object's centre: the centroid of the measured features (eq. 4.20
    /// as printed; for objects small in the image).
    Centre,
    /// Every measured feature, the smallest gain per image axis (4.5.3's
    /// "violating image point"): keeps a large object's ends in view, but
    /// halts short of a taught view with a feature near the border.
    Features,
}

/// Position-based visual servoing (thesis eq. 4.22) on the cavs topics.
///
/// qd = -lambda J_c^+ L_PBVS^-1 D e with e = [e_t, theta r] (eq. 4.1; e_t in
/// the camera frame by default, see --error-frame) from the observer's pose
/// and the desired pose PnP finds in the reference features; L^-1 exact
/// (eq. 4.16 corrected); D the adaptive gains of eqs. 4.20/4.21, which
/// freeze approach and rotation while the object nears the image border;
/// J_c^+ damped least squares (App. C, the scenario's [model.dls]). Only the joint velocity limits are respected (uniform
/// scaling); the runtime stops the run with a reason when the law pins a
/// joint at its limit or makes no progress. Exit 0 when converged or stopped
/// by a signal, 1 when stopped with a reason, 2 on bad options or
/// configuration.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    runtime: RuntimeArgs,
    /// Gain lambda of eqs. 4.17/4.19, 1/s: the exponential rate of the pose
    /// error while the velocity limits do not bind, (0, 100].
    #[arg(
        long,
        default_value_t = 1.0,
        value_name = "1/s",
        env = "CAVS_PBVS_LAMBDA_PER_S"
    )]
    lambda_per_s: f64,
    /// Translation error of e_PBVS.
    #[arg(long, value_enum, default_value_t = FrameArg::Camera, env = "CAVS_PBVS_ERROR_FRAME")]
    error_frame: FrameArg,
    /// Switch the adaptive gains off: D = I, the constant-gain law of eq. 4.18.
    #[arg(long, env = "CAVS_PBVS_NO_ADAPTIVE_GAINS")]
    no_adaptive_gains: bool,
    /// Bell-curve exponent m of eq. 4.21 (the border terms), 1..=1000; the
    /// thesis uses 5 (4.5.3).
    #[arg(long, default_value_t = 5, value_name = "M")]
    bell_m: u32,
    /// Bell-curve exponent n of eq. 4.21 (2n on the distance from the
    /// middle: larger = flatter top), 1..=1000; the thesis uses 5.
    #[arg(long, default_value_t = 5, value_name = "N")]
    bell_n: u32,
    /// Image position(s) the bell curve reads.
    #[arg(long, value_enum, default_value_t = FovPointArg::Centre, env = "CAVS_PBVS_FOV_POINT")]
    fov_point: FovPointArg,
    /// Shrink the bell curve's range (u_min, u_max, v_min, v_max of eq.
    /// 4.21: the whole sensor) by this on every side, px, [0, a quarter of
    /// the image's smaller side]: a wider penalty region.
    #[arg(long, default_value_t = 0.0, value_name = "PX")]
    fov_inset_px: f64,
    /// A pose estimate whose exposure is older than the newest features' by
    /// more than this is not used: the arm is held for the observer, s, (0, 60].
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pose_timeout_s: f64,
}

/// One line on stderr and exit code 2.
fn bad_option(line: String) -> ! {
    eprintln!("pbvs: {line}");
    std::process::exit(CONFIG_ERROR_EXIT_CODE)
}

fn check_range(name: &str, value: f64, lo: f64, hi: f64, lo_open: bool) {
    let above = if lo_open { value > lo } else { value >= lo };
    if !(above && value <= hi) {
        let open = if lo_open { '(' } else { '[' };
        bad_option(format!("{name} {value}: expected {open}{lo}, {hi}]"));
    }
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    check_range("--lambda-per-s", args.lambda_per_s, 0.0, 100.0, true);
    check_range("--pose-timeout-s", args.pose_timeout_s, 0.0, 60.0, true);
    for (name, value) in [("--bell-m", args.bell_m), ("--bell-n", args.bell_n)] {
        if !(1..=BellCurve::MAX_EXPONENT).contains(&value) {
            let max = BellCurve::MAX_EXPONENT;
            bad_option(format!("{name} {value}: expected 1..={max}"));
        }
    }
    let model_cfg = &scenario.model;
    let camera = model_cfg.camera;
    let smaller_side_px = f64::from(camera.width_px.min(camera.height_px));
    check_range(
        "--fov-inset-px",
        args.fov_inset_px,
        0.0,
        smaller_side_px / 4.0,
        false,
    );
    let settings = controller::settings_or_exit("pbvs", &args.runtime, &args.common.ns, &scenario);
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("pbvs", e) };
    let points: Vec<Point3<f64>> = model_cfg
        .object_points_m
        .iter()
        .map(|p| Point3::from(*p))
        .collect();
    let c_star_t_o = desired_c_t_o(&points, &camera, &settings.desired_px)
        .unwrap_or_else(|e| bad_option(format!("desired pose from the reference features: {e}")));
    let model = PbvsModel {
        arm: common::robot::ArmModel::crs_a465(),
        e_t_c: model_cfg.e_t_c.to_isometry().unwrap_or_else(|e| fail(&e)),
        object_centre_m: PbvsModel::centroid(&points),
    };
    let inset = args.fov_inset_px;
    let mut adaptive = AdaptiveGains::for_image(
        &camera,
        BellCurve {
            m: args.bell_m,
            n: args.bell_n,
        },
    );
    adaptive.enabled = !args.no_adaptive_gains;
    adaptive.point = match args.fov_point {
        FovPointArg::Centre => FovPoint::Centre,
        FovPointArg::Features => FovPoint::EveryFeature,
    };
    adaptive.u_range_px = [inset, f64::from(camera.width_px) - inset];
    adaptive.v_range_px = [inset, f64::from(camera.height_px) - inset];
    let gains = PbvsGains {
        lambda_per_s: args.lambda_per_s,
        error_frame: match args.error_frame {
            FrameArg::Target => ErrorFrame::Target,
            FrameArg::Camera => ErrorFrame::Camera,
        },
        adaptive,
        dls_kappa_max: model_cfg.dls.kappa_max,
        dls_eps: model_cfg.dls.eps,
        qd_max_rad_s: scenario.robot.scaled_qd_max_rad_s(),
        velocity_fraction: settings.velocity_fraction,
        segment_limits: settings.limits,
    };
    if let Err(e) = gains.validate() {
        bad_option(e.to_string());
    }
    if adaptive.enabled && gains.error_frame == ErrorFrame::Target {
        tracing::warn!(
            "adaptive gains with the target-frame error: the x-y translation they keep \
             does not recentre the image (4.2.4 assumes the camera frame)"
        );
    }
    let t = c_star_t_o.translation.vector;
    tracing::info!(
        lambda_per_s = args.lambda_per_s,
        error_frame = ?args.error_frame,
        adaptive_gains = adaptive.enabled,
        fov_point = ?args.fov_point,
        desired_object_depth_m = t.z,
        "pbvs: eq. 4.22, desired c*To from the reference features"
    );
    let mut law = PbvsLaw::new(
        model,
        gains,
        c_star_t_o,
        settings.min_features,
        args.pose_timeout_s,
    );
    std::process::exit(controller::run(&mut law, &settings))
}

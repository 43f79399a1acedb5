//! The one process runtime of every cavs controller.
//!
//! A controller is its law: implement [`ControlLaw`] (features, joint state
//! and pose estimate in; a joint velocity, a wait, or a stop out) and hand
//! it to [`run`]. The runtime does everything else, the same way for every
//! law: it opens the bus (`{ns}/vision/features`, `{ns}/robot/joint_state`,
//! `{ns}/vision/pose` in; `{ns}/robot/joint_command`, `{ns}/control/status`
//! and its heartbeat out), runs one step per period on absolute deadlines,
//! holds the arm at rest while an input is missing (and gives up after
//! `--input-wait-s`), shapes the law's velocity into a segment the joint
//! server accepts (`common::trajectory::velocity_command`), stops with a
//! reason when the law drives a joint into its limit or makes no progress,
//! detects convergence (RMS error below `--converge-rms-px` for
//! `--converge-hold-s` on exposure stamps), stops the arm at the end with
//! the joint server's verdict awaited, and maps the end to the exit code:
//! 0 converged (or stopped by SIGTERM/SIGINT), 1 stopped with a reason,
//! 2 bad options or configuration.
//!
//! ```no_run
//! use clap::Parser;
//! use controller::{ControlLaw, LawInput, LawOutcome, LawStop, RuntimeArgs, StepReport};
//!
//! /// Turns joint 1 until the features are where the reference has them
//! /// (a toy law: the runtime makes it a safe process).
//! struct TurnBase;
//!
//! impl ControlLaw for TurnBase {
//!     fn name(&self) -> &str {
//!         "turn-base"
//!     }
//!     fn min_features(&self) -> usize {
//!         1
//!     }
//!     fn step(&mut self, input: &LawInput<'_>) -> Result<LawOutcome, LawStop> {
//!         let (mut sum_du, mut sum_sq, mut n) = (0.0, 0.0, 0);
//!         for (m, d) in input.frame.measured_px.iter().zip(input.desired_px) {
//!             if let (Some(m), Some(d)) = (m, d) {
//!                 sum_du += m[0] - d[0];
//!                 sum_sq += (m[0] - d[0]).powi(2) + (m[1] - d[1]).powi(2);
//!                 n += 1;
//!             }
//!         }
//!         let mut qd_rad_s = [0.0; 6];
//!         qd_rad_s[0] = -1e-3 * sum_du / n as f64;
//!         let report = StepReport::image_error((sum_sq / n as f64).sqrt(), n);
//!         Ok(LawOutcome::Move { qd_rad_s, report })
//!     }
//! }
//!
//! #[derive(Parser)]
//! struct Args {
//!     #[command(flatten)]
//!     common: common::cli::CommonArgs,
//!     #[command(flatten)]
//!     runtime: RuntimeArgs,
//! }
//!
//! fn main() {
//!     let args = Args::parse();
//!     let scenario = common::config::Scenario::load_or_exit(&args.common.scenario);
//!     let settings = controller::settings_or_exit("turn-base", &args.runtime, &args.common.ns, &scenario);
//!     std::process::exit(controller::run(&mut TurnBase, &settings));
//! }
//! ```

mod inputs;
mod joint_limits;
mod law;
mod ports;
mod runtime;
mod settings;
mod shaping;

pub use inputs::{RejectionLog, reference_of, usable_pixels};
pub use joint_limits::{JointLimitWatch, PinnedJoint, pinned_joint};
pub use law::{ControlLaw, Frame, LawInput, LawOutcome, LawStop, StepReport, image_rms_px};
pub use settings::{RuntimeArgs, RuntimeSettings};
pub use shaping::{Shaped, scale_to_limits, shape_velocity};

use common::bus::{Bus, install_shutdown_handler};
use common::config::{CONFIG_ERROR_EXIT_CODE, Scenario};

/// Runs `law` on the bus until the run ends; returns the exit code.
pub fn run(law: &mut dyn ControlLaw, settings: &RuntimeSettings) -> i32 {
    let name = law.name().to_string();
    if let Err(e) = install_shutdown_handler() {
        tracing::error!("{name}: signal handler: {e}");
        return 1;
    }
    let bus = match Bus::open(&settings.ns, &name) {
        Ok(bus) => bus,
        Err(e) => {
            tracing::error!("{name}: bus: {e}");
            return 1;
        }
    };
    tracing::info!(
        dt_s = settings.dt_s,
        features = settings.desired_px.iter().flatten().count(),
        "{name} running in namespace {}",
        bus.namespace()
    );
    match runtime::Runtime::new(&bus, settings) {
        Ok(mut rt) => rt.run(law),
        Err(e) => {
            tracing::error!("{name}: bus: {e}");
            1
        }
    }
}

/// [`RuntimeArgs::settings`], or one line on stderr and exit code 2.
pub fn settings_or_exit(
    name: &str,
    args: &RuntimeArgs,
    ns: &str,
    scenario: &Scenario,
) -> RuntimeSettings {
    args.settings(ns, scenario).unwrap_or_else(|e| {
        eprintln!("{name}: {e}");
        std::process::exit(CONFIG_ERROR_EXIT_CODE)
    })
}

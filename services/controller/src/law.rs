//! What a control law is given each period and what it answers.

use common::msg::{JointState, Joints, PoseEstimate};
use common::trajectory::JointRef;

/// The newest usable `{ns}/vision/features` message: at least the law's
/// [`ControlLaw::min_features`] valid features that have a reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Measured (u, v) per model point, px; `None` if lost or without a reference.
    pub measured_px: Vec<Option<[f64; 2]>>,
    /// Measured q at the exposure of the features, rad.
    pub q_exposure_rad: Joints,
    /// The features' `origin_ns` (the exposure), carried by the command.
    pub origin_ns: u64,
    /// When it was received, ns (the vision timeout runs on this).
    pub received_ns: u64,
    /// Exposure stamp, or the receive time if the tracker gave none, ns.
    pub stamp_ns: u64,
    /// Not yet used by a control step.
    pub fresh: bool,
}

impl Frame {
    /// Features measured in this frame.
    pub fn count(&self) -> usize {
        self.measured_px.iter().flatten().count()
    }
}

/// One control period's inputs.
#[derive(Debug, Clone, Copy)]
pub struct LawInput<'a> {
    /// The loop's clock at this step, ns.
    pub now_ns: u64,
    /// The control period (and command segment duration), s.
    pub dt_s: f64,
    /// The newest joint state: measured q, the reference, counters.
    pub joint_state: &'a JointState,
    /// The joint server's reference (q, qd, qdd) now: where the next command's quintic starts.
    pub reference: JointRef,
    /// The newest usable features.
    pub frame: &'a Frame,
    /// The reference features (u*, v*) per model point, px; `None` if not taught.
    pub desired_px: &'a [Option<[f64; 2]>],
    /// The observer's newest valid, finite estimate, if any arrived.
    pub pose: Option<&'a PoseEstimate>,
}

/// What the law reports of a step on `{ns}/control/status` (NaN / 0 where
/// the law has no such figure).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// RMS |p - p*| over the features used, px: the convergence rule reads it.
    pub rms_px: f64,
    pub features_used: usize,
    /// `common::msg::active_constraint` bits the law itself saw bind.
    pub active_flags: u32,
    /// The law's cost, if it minimises one.
    pub cost: f64,
    pub iterations: u32,
}

impl StepReport {
    /// A report carrying only the image error.
    pub fn image_error(rms_px: f64, features_used: usize) -> Self {
        StepReport {
            rms_px,
            features_used,
            active_flags: 0,
            cost: f64::NAN,
            iterations: 0,
        }
    }
}

/// RMS of |p - p*| over the pairs present and finite in both, px, with the
/// number of pairs; `None` for no pair.
pub fn image_rms_px(
    measured_px: &[Option<[f64; 2]>],
    desired_px: &[Option<[f64; 2]>],
) -> (Option<f64>, usize) {
    let (sum, n) = measured_px
        .iter()
        .zip(desired_px)
        .filter_map(|(m, d)| Some(((*m)?, (*d)?)))
        .filter(|(m, d)| m.iter().chain(d).all(|c| c.is_finite()))
        .fold((0.0, 0usize), |(sum, n), (m, d)| {
            (sum + (m[0] - d[0]).powi(2) + (m[1] - d[1]).powi(2), n + 1)
        });
    ((n > 0).then(|| (sum / n as f64).sqrt()), n)
}

/// A law's answer for one period.
#[derive(Debug, Clone, PartialEq)]
pub enum LawOutcome {
    /// Move at this joint velocity, rad/s. The runtime shapes it into a
    /// segment the joint server accepts (uniform scaling into the velocity
    /// limits, the change bounded by the acceleration limits, stop at a
    /// joint limit: `common::trajectory::velocity_command`).
    Move {
        qd_rad_s: Joints,
        report: StepReport,
    },
    /// An input the law needs is missing (e.g. no pose estimate yet): the
    /// arm is held at rest, and the run stops once the runtime's input wait
    /// has passed.
    Wait { reason: String },
}

/// The law cannot go on: the arm is stopped, the run ends non-zero.
#[derive(Debug, Clone, PartialEq)]
pub struct LawStop {
    /// A final `common::msg::control_state`.
    pub state: u32,
    pub reason: String,
}

impl LawStop {
    /// A stop for a fault of the law (`STOPPED_FAULT`).
    pub fn fault(reason: impl Into<String>) -> Self {
        LawStop {
            state: common::msg::control_state::STOPPED_FAULT,
            reason: reason.into(),
        }
    }
}

/// A control law on the cavs topics. The runtime ([`crate::run`]) does the
/// rest: the bus, the period's deadline, timeouts, holding the arm while an
/// input is missing, command shaping, convergence and stall detection,
/// joint-limit stops, `control/status`, the final stop and the exit code.
pub trait ControlLaw {
    /// Name in logs and reasons, e.g. "ibvs".
    fn name(&self) -> &str;

    /// Fewest valid features (with a reference) for a frame to be usable.
    fn min_features(&self) -> usize;

    /// One control period on the newest inputs.
    fn step(&mut self, input: &LawInput<'_>) -> Result<LawOutcome, LawStop>;
}

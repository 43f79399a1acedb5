//! Position-based visual servoing with adaptive field-of-view gains (thesis
//! 4.2.1-4.2.4): a pure library, no I/O, no clocks.
//!
//! # Control law
//!
//! Eq. 4.22, qd = -lambda J_c^-1(q) L_PBVS^-1(e) D_adaptive(u, v) e, evaluated
//! in its two factors, as the IBVS law is:
//!
//! 1. the pose error `e` of eq. 4.1 from the current cTo (the observer's
//!    estimate) and the taught c*To ([`error`]), in one of two frames
//!    ([`ErrorFrame`]: the target frame of eq. 4.1, the default, or the current
//!    camera frame of thesis 4.5.1's third task);
//! 2. the camera velocity screw `v_c = -lambda L^-1 D e` ([`camera_twist`]):
//!    the interaction matrix of eq. 4.8 and its exact closed-form inverse
//!    ([`interaction`]), and the adaptive gains of eqs. 4.20/4.21
//!    ([`adaptive`]), which freeze approach and rotation while the object's
//!    centre (the centroid of the measured features, or any one feature:
//!    [`FovPoint`]) is near the image border (4.2.4);
//! 3. joint velocities `qd = J_c(q)^+ v_c` with the damped least-squares
//!    inverse of Appendix C (eqs. C.1, C.3; `common::servo::joint_velocity`).
//!
//! [`law`] stops there (the controller runtime, `controller::run`, takes it
//! on). [`step`] then does what the runtime does, for closed loops without
//! processes: the whole qd is scaled uniformly into a fraction of the
//! velocity limits and shaped into a joint-server segment from its current
//! reference (`common::trajectory::velocity_command`). [`PbvsLaw`] is the
//! law as a `controller::ControlLaw`.
//!
//! # Units and frames
//!
//! Poses follow `common::geometry`: `a_t_b` is frame b in frame a. Twists are
//! `[v (m/s); omega (rad/s)]` in current-camera coordinates, v of the camera
//! origin (the output of `ArmModel::jacobian_camera`). Errors are in m and rad.

pub mod adaptive;
pub mod error;
pub mod interaction;
pub mod law;

pub mod control_law;

pub use adaptive::{AdaptiveGains, BellCurve, FovPoint, d_adaptive, image_centroid};
pub use control_law::{PbvsLaw, desired_c_t_o};
pub use error::{CurrentPose, ErrorFrame, PoseError, c_t_o_from_base};
pub use interaction::{
    interaction_matrix, interaction_matrix_inverse, l_theta_r, l_theta_r_inverse,
};
pub use law::{
    Convergence, LawOutput, PbvsGains, PbvsModel, StepInputs, StepOutput, camera_twist, law,
    rms_px, step,
};

/// Why a step gives no command.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PbvsError {
    #[error("{0} is not a finite rigid transform")]
    NonFinitePose(&'static str),
    #[error("{0} is not finite")]
    NonFiniteInput(&'static str),
    #[error("invalid gain {field} = {value}: expected {expected}")]
    InvalidGain {
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("damped least-squares inverse of {0} failed (not finite)")]
    Dls(&'static str),
    #[error("control law result is not finite")]
    NotFinite,
}

impl From<common::servo::LawError> for PbvsError {
    fn from(e: common::servo::LawError) -> Self {
        match e {
            common::servo::LawError::Dls(what) => PbvsError::Dls(what),
            common::servo::LawError::NotFinite => PbvsError::NotFinite,
        }
    }
}

#[cfg(test)]
mod tests;

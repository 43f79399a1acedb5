//! Bounds on the closed-loop motion under object-pose uncertainty (thesis
//! 6.7.2-6.7.5, eqs. 6.44-6.61).
//!
//! The planner moves the arm open loop to q_hat, the IK of the goal flange
//! pose predicted from the ESTIMATED object pose; closing the loop then moves
//! it to wherever the camera sees the ACTUAL object as in the reference image.
//! With the deviation of the actual object frame from the estimated one
//! written, as in eq. 6.50 and the campaign's perturbation, as
//!
//!   oT'o = Txyz(dx, dy, dz) Rz(dphi) Ry(dalpha) Rx(dpsi)   (object frame),
//!
//! the closed loop converges to q(delta) = IK(bTo oT'o oTc* eTc^-1) on the
//! nominal's IK branch (eqs. 6.44-6.49, with cTo = cTo* at convergence).
//! This module gives, for a box |delta| <= Delta of those six parameters:
//!
//! - where Delta comes from ([`UncertaintySource`]): configured, k sigma of the
//!   EKF pose covariance, or that plus the worst-case bias of the calibration
//!   tolerances (`uncertainty`, `calibration`);
//! - the linear bounds of eq. 6.51 ([`ClosedLoopGoal::linear_bounds`]);
//! - the nonlinear bounds of eqs. 6.52-6.59 ([`ClosedLoopGoal::nonlinear_bounds`]);
//! - the collision-free box of eq. 6.60 around q_hat that contains them, or
//!   the verdict that the pose is too uncertain ([`certify_bounds`],
//!   [`certify_closed_loop`]).
//!
//! Pure computation: no I/O, no global state.

mod calibration;
mod dcc_box;
mod goal;
mod nonlinear;
mod optimize;
mod uncertainty;

#[cfg(test)]
mod tests;

pub use calibration::{
    CalibrationDelta, CalibrationModel, CalibrationTolerances, calibration_delta,
};
pub use dcc_box::{Certification, DccBox, TooUncertain, certify_bounds, certify_closed_loop};
pub use goal::{
    Branch, BranchMargins, ClosedLoopGoal, GoalFailure, LinearBounds, goal_flange_pose,
};
pub use nonlinear::{NonlinearBounds, NonlinearOptions, OptimiserReport};
pub use uncertainty::{EkfPose, UncertaintySource};

use common::campaign::Perturbation;
use common::geometry::{rotation_from_zyx, zyx_from_rotation};
use nalgebra::{Isometry3, Translation3, Vector3, Vector6};
use thiserror::Error;

/// Bad input, or a question the model cannot answer. The planning verdict
/// "too uncertain" is not an error: see [`Certification`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BoundsError {
    #[error("{what} is {value}: expected {expected}")]
    InvalidInput {
        what: String,
        value: f64,
        expected: &'static str,
    },
    #[error(
        "the nominal goal q misses the goal flange pose by {position_m} m, {rotation_rad} rad: it is not an IK solution of bTo oTc* eTc^-1"
    )]
    GoalMismatch { position_m: f64, rotation_rad: f64 },
    #[error("the nominal goal itself: {0}")]
    NominalGoal(GoalFailure),
    /// The closed-loop goal is not defined (or not on the nominal's branch)
    /// somewhere in the uncertainty box, so no joint range can be given.
    #[error("closed-loop goal undefined at deviation {deviation:?}: {cause}")]
    GoalUndefined {
        deviation: PoseDeviation,
        cause: GoalFailure,
    },
    /// The pose observation cannot constrain the pose (fewer than 4 points in
    /// front of the camera, or a rank-deficient pose Jacobian).
    #[error("degenerate pose observation: {reason}")]
    DegenerateObservation { reason: String },
    #[error("camera intrinsics: {0}")]
    Intrinsics(String),
}

pub(crate) fn check_finite(what: &str, value: f64) -> Result<(), BoundsError> {
    if value.is_finite() {
        return Ok(());
    }
    Err(BoundsError::InvalidInput {
        what: what.to_string(),
        value,
        expected: "a finite number",
    })
}

pub(crate) fn check_non_negative(what: &str, value: f64) -> Result<(), BoundsError> {
    // Written so that NaN fails.
    if value.is_finite() && value >= 0.0 {
        return Ok(());
    }
    Err(BoundsError::InvalidInput {
        what: what.to_string(),
        value,
        expected: "a finite number >= 0",
    })
}

pub(crate) fn check_isometry(what: &str, t: &Isometry3<f64>) -> Result<(), BoundsError> {
    let q = t.rotation.as_ref().coords;
    for (i, v) in t.translation.vector.iter().chain(q.iter()).enumerate() {
        check_finite(&format!("{what} component {i}"), *v)?;
    }
    Ok(())
}

/// One deviation of the actual object frame from the estimated one (eq.
/// 6.50), in the estimated object frame: oT'o = Txyz(xyz) Rz(phi) Ry(alpha)
/// Rx(psi). The same parametrisation as the campaign's
/// [`Perturbation::apply`] (T' = T Txyz(d) Rz Ry Rx), so its spread and these
/// bounds describe the same poses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PoseDeviation {
    /// (dx, dy, dz), m.
    pub xyz_m: [f64; 3],
    /// (dphi about z, dalpha about y, dpsi about x), rad.
    pub zyx_rad: [f64; 3],
}

impl std::fmt::Display for PoseDeviation {
    /// `(x, y, z) mm, (z, y, x) deg`: the size a reader compares with a spread.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y, z] = self.xyz_m.map(|v| v * 1e3);
        let [a, b, c] = self.zyx_rad.map(f64::to_degrees);
        write!(
            f,
            "({x:.1}, {y:.1}, {z:.1}) mm, zyx ({a:.2}, {b:.2}, {c:.2}) deg"
        )
    }
}

impl PoseDeviation {
    pub const ZERO: PoseDeviation = PoseDeviation {
        xyz_m: [0.0; 3],
        zyx_rad: [0.0; 3],
    };

    /// [dx, dy, dz, dphi, dalpha, dpsi].
    pub fn to_vector(&self) -> Vector6<f64> {
        let [x, y, z] = self.xyz_m;
        let [phi, alpha, psi] = self.zyx_rad;
        Vector6::new(x, y, z, phi, alpha, psi)
    }

    pub fn from_vector(v: &Vector6<f64>) -> Self {
        PoseDeviation {
            xyz_m: [v[0], v[1], v[2]],
            zyx_rad: [v[3], v[4], v[5]],
        }
    }

    /// oT'o of eq. 6.50.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.xyz_m)),
            rotation_from_zyx(self.zyx_rad),
        )
    }

    /// The parameters of oT'o (alpha in [-pi/2, pi/2]).
    pub fn from_isometry(o_t_o: &Isometry3<f64>) -> Self {
        let v = o_t_o.translation.vector;
        PoseDeviation {
            xyz_m: [v.x, v.y, v.z],
            zyx_rad: zyx_from_rotation(o_t_o.rotation),
        }
    }

    /// A campaign perturbation (angles in degrees there).
    pub fn from_perturbation(p: &Perturbation) -> Self {
        PoseDeviation {
            xyz_m: p.dxyz_m,
            zyx_rad: p.dzyx_deg.map(f64::to_radians),
        }
    }
}

/// The half widths Delta of the uncertainty box [-Delta, Delta] on the six
/// deviation parameters (6.7.2, eqs. 6.54-6.59). Always finite and >= 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseDelta {
    xyz_m: [f64; 3],
    zyx_rad: [f64; 3],
}

/// Thesis 6.7.4: sigma of (x, y, z), m.
pub const THESIS_6_7_4_SIGMA_XYZ_M: [f64; 3] = [0.025 / 3.0, 0.025 / 3.0, 0.050 / 3.0];
/// Thesis 6.7.4: sigma of (phi, alpha, psi), deg.
pub const THESIS_6_7_4_SIGMA_ZYX_DEG: [f64; 3] = [20.0 / 3.0, 20.0 / 3.0, 10.0 / 3.0];

impl PoseDelta {
    pub fn new(xyz_m: [f64; 3], zyx_rad: [f64; 3]) -> Result<Self, BoundsError> {
        for (name, values) in [("delta xyz_m", xyz_m), ("delta zyx_rad", zyx_rad)] {
            for (i, v) in values.iter().enumerate() {
                check_non_negative(&format!("{name}[{i}]"), *v)?;
            }
        }
        Ok(PoseDelta { xyz_m, zyx_rad })
    }

    /// The 6.7.4 experiment's box: 3 sigma, i.e. [0.025 m, 0.025 m, 0.050 m,
    /// 20 deg, 20 deg, 10 deg].
    pub fn thesis_6_7_4() -> Self {
        PoseDelta {
            xyz_m: THESIS_6_7_4_SIGMA_XYZ_M.map(|s| 3.0 * s),
            zyx_rad: THESIS_6_7_4_SIGMA_ZYX_DEG.map(|s| (3.0 * s).to_radians()),
        }
    }

    pub fn xyz_m(&self) -> [f64; 3] {
        self.xyz_m
    }

    pub fn zyx_rad(&self) -> [f64; 3] {
        self.zyx_rad
    }

    /// [Delta_x, Delta_y, Delta_z, Delta_phi, Delta_alpha, Delta_psi].
    pub fn to_vector(&self) -> Vector6<f64> {
        PoseDeviation {
            xyz_m: self.xyz_m,
            zyx_rad: self.zyx_rad,
        }
        .to_vector()
    }

    /// Every half width times `factor` (>= 0).
    pub fn scaled(&self, factor: f64) -> Result<Self, BoundsError> {
        check_non_negative("delta scale factor", factor)?;
        PoseDelta::new(
            self.xyz_m.map(|v| v * factor),
            self.zyx_rad.map(|v| v * factor),
        )
    }

    /// The Minkowski sum of two boxes: contains a + b for a in self, b in other.
    pub fn plus(&self, other: &PoseDelta) -> PoseDelta {
        let add = |a: [f64; 3], b: [f64; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        PoseDelta {
            xyz_m: add(self.xyz_m, other.xyz_m),
            zyx_rad: add(self.zyx_rad, other.zyx_rad),
        }
    }

    /// Whether `d` lies in [-Delta, Delta] (inclusive).
    pub fn contains(&self, d: &PoseDeviation) -> bool {
        let (v, h) = (d.to_vector(), self.to_vector());
        (0..6).all(|i| v[i].abs() <= h[i])
    }
}

//! CRS A465 kinematics (docs/DESIGN.md §5 (kinematics)): standard DH forward kinematics
//! (bTe = f_robot(q), eq. 6.10), geometric Jacobians, closed-form inverse
//! kinematics and the damped least-squares inverse of Appendix C.

mod dls;
mod ik;
#[cfg(test)]
pub(crate) mod tests;

pub use dls::{
    DLS_EPS_DEFAULT, DLS_KAPPA_MAX_DEFAULT, dls_damping_squared, dls_inverse, dls_inverse_dyn,
};

use crate::geometry::{rx, rz, twist_rotation, twist_transform, txyz};
use nalgebra::{Isometry3, Matrix6, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use thiserror::Error;

/// Joint positions q1..q6 (rad), index 0 = thesis joint 1.
pub type JointVector = [f64; 6];

/// Widest accepted joint range: bounds the number of 2 pi-equivalent IK
/// solutions per joint to three.
pub const MAX_JOINT_RANGE_RAD: f64 = 4.0 * PI;
/// Tolerance on the DH entries the closed-form IK requires to be fixed.
const DH_STRUCTURE_TOL: f64 = 1e-9;

/// One standard DH row: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), theta_i = q_i.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhRow {
    pub a_m: f64,
    pub alpha_rad: f64,
    pub d_m: f64,
}

impl DhRow {
    /// A_i(theta) = Rz(theta) Tz(d) Tx(a) Rx(alpha): pose of frame i in frame i-1.
    pub fn transform(&self, theta_rad: f64) -> Isometry3<f64> {
        rz(theta_rad) * txyz(self.a_m, 0.0, self.d_m) * rx(self.alpha_rad)
    }
}

/// Joint-position limits (thesis Table 6.2), inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimits {
    pub q_min_rad: JointVector,
    pub q_max_rad: JointVector,
}

/// A joint outside its limits; `joint` is 0-based (thesis joint `joint + 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointViolation {
    pub joint: usize,
    pub value_rad: f64,
    pub min_rad: f64,
    pub max_rad: f64,
}

impl JointLimits {
    /// Thesis Table 6.2.
    #[allow(
        clippy::approx_constant,
        reason = "the table's 3.1416 is slightly above pi, so both -pi and pi are inside"
    )]
    pub const fn crs_a465() -> Self {
        Self {
            q_min_rad: [-2.9845, 0.0, -3.5605, -3.1416, -1.8151, -3.1416],
            q_max_rad: [2.9845, 3.1416, 0.4189, 3.1416, 1.8151, 3.1416],
        }
    }

    pub fn contains(&self, q: &JointVector) -> bool {
        self.first_violation(q).is_none()
    }

    /// The first joint outside [min, max]; NaN counts as outside.
    pub fn first_violation(&self, q: &JointVector) -> Option<JointViolation> {
        (0..6).find_map(|joint| {
            let (value_rad, min_rad, max_rad) =
                (q[joint], self.q_min_rad[joint], self.q_max_rad[joint]);
            let inside = min_rad <= value_rad && value_rad <= max_rad;
            (!inside).then_some(JointViolation {
                joint,
                value_rad,
                min_rad,
                max_rad,
            })
        })
    }

    /// Finite, ordered, and no wider than [`MAX_JOINT_RANGE_RAD`].
    pub fn validate(&self) -> Result<(), RobotError> {
        for joint in 0..6 {
            let (min_rad, max_rad) = (self.q_min_rad[joint], self.q_max_rad[joint]);
            let ok = min_rad.is_finite()
                && max_rad.is_finite()
                && min_rad <= max_rad
                && max_rad - min_rad <= MAX_JOINT_RANGE_RAD;
            if !ok {
                return Err(RobotError::InvalidLimits {
                    joint,
                    min_rad,
                    max_rad,
                });
            }
        }
        Ok(())
    }
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotError {
    #[error(
        "joint {joint} limits [{min_rad}, {max_rad}] rad: expected finite min <= max, range at most 4 pi (joint index is 0-based)"
    )]
    InvalidLimits {
        joint: usize,
        min_rad: f64,
        max_rad: f64,
    },
    #[error("DH row {row} field {field} is {value}: expected {expected} (row index is 0-based)")]
    UnsupportedDh {
        row: usize,
        field: &'static str,
        value: f64,
        expected: String,
    },
}

/// What the closed-form IK needs of each row (a, alpha, d): `Some` = fixed
/// value (no offsets, spherical wrist), `None` = free length.
const DH_STRUCTURE: [[Option<f64>; 3]; 6] = [
    [Some(0.0), Some(FRAC_PI_2), None],
    [None, Some(0.0), Some(0.0)],
    [Some(0.0), Some(-FRAC_PI_2), Some(0.0)],
    [Some(0.0), Some(FRAC_PI_2), None],
    [Some(0.0), Some(-FRAC_PI_2), Some(0.0)],
    [Some(0.0), Some(0.0), None],
];

/// Kinematic model of the arm: DH table plus joint limits.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    dh: [DhRow; 6],
    limits: JointLimits,
}

impl ArmModel {
    /// The CRS A465 of docs/DESIGN.md §5 (kinematics) with the limits of Table 6.2.
    pub fn crs_a465() -> Self {
        let row = |a_m, alpha_rad, d_m| DhRow {
            a_m,
            alpha_rad,
            d_m,
        };
        Self {
            dh: [
                row(0.0, FRAC_PI_2, 0.3302),
                row(0.3048, 0.0, 0.0),
                row(0.0, -FRAC_PI_2, 0.0),
                row(0.0, FRAC_PI_2, 0.3302),
                row(0.0, -FRAC_PI_2, 0.0),
                row(0.0, 0.0, 0.0762),
            ],
            limits: JointLimits::crs_a465(),
        }
    }

    /// A model with other (e.g. calibrated) lengths d1, a2, d4, d6. The rest of
    /// the table must keep the A465 structure the closed-form IK relies on, and
    /// a2, d4 must be positive.
    pub fn new(dh: [DhRow; 6], limits: JointLimits) -> Result<Self, RobotError> {
        limits.validate()?;
        for (row, (entry, structure)) in dh.iter().zip(DH_STRUCTURE).enumerate() {
            let fields = [
                ("a_m", entry.a_m),
                ("alpha_rad", entry.alpha_rad),
                ("d_m", entry.d_m),
            ];
            for ((field, value), required) in fields.into_iter().zip(structure) {
                let error = |expected: String| RobotError::UnsupportedDh {
                    row,
                    field,
                    value,
                    expected,
                };
                if !value.is_finite() {
                    return Err(error("a finite number".into()));
                }
                if let Some(required) = required
                    && (value - required).abs() > DH_STRUCTURE_TOL
                {
                    return Err(error(format!("{required} (A465 structure)")));
                }
            }
        }
        for (row, field, value) in [(1, "a_m", dh[1].a_m), (3, "d_m", dh[3].d_m)] {
            if value <= 0.0 {
                return Err(RobotError::UnsupportedDh {
                    row,
                    field,
                    value,
                    expected: "a positive length".into(),
                });
            }
        }
        Ok(Self { dh, limits })
    }

    pub fn dh(&self) -> &[DhRow; 6] {
        &self.dh
    }

    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// Base-frame poses bT0..bT6 of the DH frames; frame 6 is the flange e.
    pub fn link_frames(&self, q: &JointVector) -> [Isometry3<f64>; 7] {
        let mut frames = [Isometry3::identity(); 7];
        for i in 0..6 {
            frames[i + 1] = frames[i] * self.dh[i].transform(q[i]);
        }
        frames
    }

    /// bTe = f_robot(q), eq. 6.10.
    pub fn flange_pose(&self, q: &JointVector) -> Isometry3<f64> {
        self.link_frames(q)[6]
    }

    /// bTc = bTe eTc.
    pub fn camera_pose(&self, q: &JointVector, e_t_c: &Isometry3<f64>) -> Isometry3<f64> {
        self.flange_pose(q) * e_t_c
    }

    /// Geometric Jacobian: qdot -> [v of the flange origin; omega], both in
    /// base coordinates.
    pub fn jacobian_base(&self, q: &JointVector) -> Matrix6<f64> {
        let frames = self.link_frames(q);
        let p_e = frames[6].translation.vector;
        let mut j = Matrix6::zeros();
        for (i, frame) in frames.iter().take(6).enumerate() {
            // Joint i + 1 turns about z of frame i.
            let z = frame.rotation * Vector3::z();
            let v = z.cross(&(p_e - frame.translation.vector));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        j
    }

    /// qdot -> camera velocity screw [v_c; omega_c] in camera coordinates,
    /// v_c of the camera origin: the input of the interaction matrix (eq. 3.23).
    pub fn jacobian_camera(&self, q: &JointVector, e_t_c: &Isometry3<f64>) -> Matrix6<f64> {
        let b_t_e = self.flange_pose(q);
        // Base coordinates -> flange coordinates (same reference point), then
        // move the reference point from the flange to the camera origin.
        let flange_twist = twist_rotation(&b_t_e.rotation.inverse()) * self.jacobian_base(q);
        twist_transform(&e_t_c.inverse()) * flange_twist
    }
}

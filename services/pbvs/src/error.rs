//! The PBVS state: the pose error e_PBVS of eq. 4.1, in either of the two
//! frames the thesis uses (4.5.1, after Cervera and Deng in 2.2).
//!
//! # The two errors
//!
//! Both are built from the current cTo (the observer's estimate) and the
//! desired c*To (the teach step's view), through c*Tc = c*To (cTo)^-1, and
//! both are zero exactly when cTo = c*To. They share the rotation part:
//! theta r of c*Rc, the rotation that takes the desired camera's axes to the
//! current camera's (eq. 4.1), theta in [0, pi]
//! (`common::geometry::theta_r_from_rotation`, quaternion based, accurate
//! near 0 and pi). They differ in the translation part:
//!
//! - [`ErrorFrame::Target`] (eq. 4.1, the default): e_t = c*t_c, the position
//!   of the current camera in the desired camera frame. The desired camera
//!   frame is rigidly attached to the (stationary) object, since c*To is
//!   constant, so this is the camera position in a target-fixed frame: the
//!   thesis's "PBVS with respect to the stationary target frame" of its first
//!   two tasks (4.5.1; Cervera and Deng's first method, 2.2). The camera then
//!   moves on a straight line (Fig. 4.1) and turns in place (Fig. 4.2), but the
//!   image is not controlled and the object may leave it.
//! - [`ErrorFrame::Camera`]: e_t = c t_o - c* t_o, where the object origin is
//!   seen from the current camera minus where the teach step saw it: "PBVS
//!   with respect to the camera frame" of the third task (4.5.1; Deng's second
//!   method). The object origin moves on a straight line in the current
//!   camera frame, so its image does too: with the origin near the features'
//!   centre they tend to stay in view, at the cost of a curved camera path.
//!   The law therefore re-bases the object frame at the object's centre
//!   first (`PbvsModel::object_centre_m`; the conrod model's own origin is at
//!   one end of the rod, whose straight image path leads to a corner of the
//!   pre-grasp view). The target-frame error and theta r do not change.
//!
//! # Signs
//!
//! The law drives e to zero with e_dot = -lambda D e (eqs. 4.17, 4.19). For
//! the target frame, e_t_dot = c*Rc v (a camera velocity v, in current-camera
//! coordinates, moves the camera origin by c*Rc v in the desired frame), so
//! v = -lambda c*Rc^T e_t points from the current camera origin to the
//! desired one. For the camera frame, c t_o_dot = -v + [c t_o]x omega (the
//! object moves opposite to the camera), so v ~ +lambda e_t: the camera moves
//! toward where the object is seen too far. For the rotation,
//! theta r_dot = L_theta_r omega with L_theta_r theta r = theta r, so
//! omega = -lambda theta r turns the camera back about r by theta.

use common::geometry::theta_r_from_rotation;
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Vector3, Vector6};

use crate::PbvsError;

/// Which translation the error carries (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ErrorFrame {
    /// e_t = c*t_c (eq. 4.1): straight-line camera path; "with respect to the
    /// stationary target frame" (thesis tasks 1 and 2).
    #[default]
    Target,
    /// e_t = c t_o - c* t_o: straight-line object origin in the current
    /// camera; "with respect to the camera frame" (thesis task 3, 4.5.3).
    Camera,
}

/// Where the current cTo comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CurrentPose {
    /// cTo directly (e.g. the observer's camera-frame estimate).
    InCamera(Isometry3<f64>),
    /// The observer's bTo seen through the model kinematics and eTc at
    /// `q_rad`: cTo = (bTe(q) eTc)^-1 bTo. With q at the exposure of the image
    /// the estimate came from, this reproduces the observer's cTo exactly;
    /// with the q of now it predicts the present view of a stationary object.
    InBase {
        b_t_o: Isometry3<f64>,
        q_rad: JointVector,
    },
}

impl CurrentPose {
    /// The current cTo; an error if the pose or q is not finite.
    pub fn c_t_o(
        &self,
        arm: &ArmModel,
        e_t_c: &Isometry3<f64>,
    ) -> Result<Isometry3<f64>, PbvsError> {
        match self {
            CurrentPose::InCamera(c_t_o) => {
                check_pose(c_t_o, "the current cTo")?;
                Ok(*c_t_o)
            }
            CurrentPose::InBase { b_t_o, q_rad } => {
                check_pose(b_t_o, "the current bTo")?;
                check_pose(e_t_c, "the model eTc")?;
                if !q_rad.iter().all(|q| q.is_finite()) {
                    return Err(PbvsError::NonFiniteInput("the q of the current pose"));
                }
                Ok(c_t_o_from_base(arm, e_t_c, q_rad, b_t_o))
            }
        }
    }
}

/// cTo = (bTe(q) eTc)^-1 bTo through the model kinematics.
pub fn c_t_o_from_base(
    arm: &ArmModel,
    e_t_c: &Isometry3<f64>,
    q_rad: &JointVector,
    b_t_o: &Isometry3<f64>,
) -> Isometry3<f64> {
    arm.camera_pose(q_rad, e_t_c).inverse() * b_t_o
}

/// A finite rigid transform: finite entries and a unit quaternion.
pub(crate) fn check_pose(pose: &Isometry3<f64>, what: &'static str) -> Result<(), PbvsError> {
    let q = pose.rotation.quaternion();
    let finite = pose.translation.vector.iter().all(|c| c.is_finite())
        && q.coords.iter().all(|c| c.is_finite());
    if finite && (q.norm() - 1.0).abs() < 1e-6 {
        Ok(())
    } else {
        Err(PbvsError::NonFinitePose(what))
    }
}

/// e_PBVS (eq. 4.1) with what its interaction matrix needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseError {
    pub frame: ErrorFrame,
    /// [e_t (m); theta r (rad)], e_t as chosen by `frame`.
    pub e: Vector6<f64>,
    /// c*Tc = c*To (cTo)^-1: the current camera in the desired camera frame.
    pub c_star_t_c: Isometry3<f64>,
    /// The current cTo the error was computed from.
    pub c_t_o: Isometry3<f64>,
}

impl PoseError {
    /// The error of the current `c_t_o` against the desired `c_star_t_o`.
    pub fn new(
        frame: ErrorFrame,
        c_t_o: &Isometry3<f64>,
        c_star_t_o: &Isometry3<f64>,
    ) -> Result<Self, PbvsError> {
        check_pose(c_t_o, "the current cTo")?;
        check_pose(c_star_t_o, "the desired c*To")?;
        let c_star_t_c = c_star_t_o * c_t_o.inverse();
        let translation = match frame {
            ErrorFrame::Target => c_star_t_c.translation.vector,
            ErrorFrame::Camera => c_t_o.translation.vector - c_star_t_o.translation.vector,
        };
        let theta_r = theta_r_from_rotation(c_star_t_c.rotation);
        let mut e = Vector6::zeros();
        e.fixed_rows_mut::<3>(0).copy_from(&translation);
        e.fixed_rows_mut::<3>(3).copy_from(&theta_r);
        if !e.iter().all(|c| c.is_finite()) {
            return Err(PbvsError::NotFinite);
        }
        Ok(Self {
            frame,
            e,
            c_star_t_c,
            c_t_o: *c_t_o,
        })
    }

    /// The translation part e_t, m.
    pub fn translation_m(&self) -> Vector3<f64> {
        self.e.fixed_rows::<3>(0).into_owned()
    }

    /// theta r of c*Rc, rad.
    pub fn theta_r(&self) -> Vector3<f64> {
        self.e.fixed_rows::<3>(3).into_owned()
    }

    /// Distance of the current camera origin from the desired one, |c*t_c|,
    /// m, whichever frame the error uses.
    pub fn camera_distance_m(&self) -> f64 {
        self.c_star_t_c.translation.vector.norm()
    }

    /// Rotation angle theta between the current and desired camera, rad, in
    /// [0, pi].
    pub fn rotation_rad(&self) -> f64 {
        self.theta_r().norm()
    }
}

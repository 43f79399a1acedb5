//! Inputs, results and errors of the IK selection.

use common::camera::{CameraError, CameraIntrinsics};
use common::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Point3};
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum IkSelectionError {
    #[error("{what} is not finite")]
    NonFinite { what: &'static str },
    #[error("object point {index} is not finite")]
    NonFinitePoint { index: usize },
    #[error("no object points: visibility needs at least one")]
    NoPoints,
    #[error("camera: {0}")]
    Camera(#[from] CameraError),
    #[error(
        "ROI u [{u_min_px}, {u_max_px}] v [{v_min_px}, {v_max_px}] px: expected finite bounds with min < max"
    )]
    InvalidRoi {
        u_min_px: f64,
        u_max_px: f64,
        v_min_px: f64,
        v_max_px: f64,
    },
    #[error("{what} is {value}: expected {expected}")]
    InvalidParameter {
        what: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("the collision model's arm differs from the scene's arm")]
    ArmMismatch,
}

/// The image region of interest of eqs. 5.10-5.11, px, inclusive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Roi {
    pub u_min_px: f64,
    pub u_max_px: f64,
    pub v_min_px: f64,
    pub v_max_px: f64,
}

impl Roi {
    pub fn new(
        u_min_px: f64,
        u_max_px: f64,
        v_min_px: f64,
        v_max_px: f64,
    ) -> Result<Self, IkSelectionError> {
        let roi = Self {
            u_min_px,
            u_max_px,
            v_min_px,
            v_max_px,
        };
        roi.validate()?;
        Ok(roi)
    }

    /// [margin, width - margin] x [margin, height - margin] of `camera`'s image.
    pub fn from_image(camera: &CameraIntrinsics, margin_px: f64) -> Result<Self, IkSelectionError> {
        camera.validate()?;
        if !(margin_px.is_finite() && margin_px >= 0.0) {
            return Err(IkSelectionError::InvalidParameter {
                what: "ROI margin_px",
                value: margin_px,
                expected: "a finite non-negative number",
            });
        }
        let (width, height) = (f64::from(camera.width_px), f64::from(camera.height_px));
        Self::new(margin_px, width - margin_px, margin_px, height - margin_px)
    }

    /// Each side shrunk to (1 - fraction) of its length about the centre:
    /// `fraction` = 1/3 keeps the middle two thirds per dimension.
    pub fn shrunk_about_centre(&self, fraction: f64) -> Result<Self, IkSelectionError> {
        self.validate()?;
        if !(0.0..1.0).contains(&fraction) {
            return Err(IkSelectionError::InvalidParameter {
                what: "ROI shrink fraction",
                value: fraction,
                expected: "a number in [0, 1)",
            });
        }
        let shrink = |min: f64, max: f64| {
            let (centre, half) = ((min + max) / 2.0, (max - min) / 2.0 * (1.0 - fraction));
            (centre - half, centre + half)
        };
        let (u_min, u_max) = shrink(self.u_min_px, self.u_max_px);
        let (v_min, v_max) = shrink(self.v_min_px, self.v_max_px);
        Self::new(u_min, u_max, v_min, v_max)
    }

    /// Signed distance to the nearest border, px (the terms of eq. 5.9):
    /// positive inside, negative outside (then minus the largest overshoot
    /// along u or v); NaN for a NaN coordinate.
    pub fn border_distance_px(&self, uv: [f64; 2]) -> f64 {
        // f64::min drops NaN operands, which would make NaN look inside.
        if uv[0].is_nan() || uv[1].is_nan() {
            return f64::NAN;
        }
        (uv[0] - self.u_min_px)
            .min(self.u_max_px - uv[0])
            .min(uv[1] - self.v_min_px)
            .min(self.v_max_px - uv[1])
    }

    /// Eqs. 5.10-5.11 for one image point; NaN is outside.
    pub fn contains(&self, uv: [f64; 2]) -> bool {
        self.border_distance_px(uv) >= 0.0
    }

    pub(crate) fn validate(&self) -> Result<(), IkSelectionError> {
        let ordered = |min: f64, max: f64| min.is_finite() && max.is_finite() && min < max;
        if ordered(self.u_min_px, self.u_max_px) && ordered(self.v_min_px, self.v_max_px) {
            return Ok(());
        }
        Err(IkSelectionError::InvalidRoi {
            u_min_px: self.u_min_px,
            u_max_px: self.u_max_px,
            v_min_px: self.v_min_px,
            v_max_px: self.v_max_px,
        })
    }
}

/// What the camera sees along a joint path: the arm, the camera on its
/// flange and the object estimate with its points (features or OBB corners,
/// thesis 5.4.1).
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    pub arm: &'a ArmModel,
    pub camera: &'a CameraIntrinsics,
    pub e_t_c: &'a Isometry3<f64>,
    /// Object pose estimate in the base frame (eq. 5.1).
    pub b_t_o: &'a Isometry3<f64>,
    /// Points in the object frame, m.
    pub o_points_m: &'a [Point3<f64>],
}

impl Scene<'_> {
    pub(crate) fn validate(&self) -> Result<(), IkSelectionError> {
        self.camera.validate()?;
        check_pose("e_t_c", self.e_t_c)?;
        check_pose("b_t_o", self.b_t_o)?;
        if self.o_points_m.is_empty() {
            return Err(IkSelectionError::NoPoints);
        }
        match self
            .o_points_m
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            Some(index) => Err(IkSelectionError::NonFinitePoint { index }),
            None => Ok(()),
        }
    }
}

/// How densely zeta is sampled along q(zeta) = q_start + zeta (q_goal - q_start).
///
/// Sampling starts uniform with `initial_samples` and halves every interval
/// in which some point near the ROI moves more than `max_step_px` (or
/// disappears behind the camera), until no interval needs it, intervals
/// reach `min_zeta_step`, or `max_samples` are taken. `max_step_px =
/// INFINITY` gives plain uniform sampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelectionOptions {
    pub initial_samples: usize,
    pub max_step_px: f64,
    pub min_zeta_step: f64,
    pub max_samples: usize,
    /// Also trace the paths of out-of-limit and colliding solutions (for
    /// plots such as thesis Fig. 5.4); feasible ones are always traced.
    pub trace_infeasible: bool,
}

impl Default for SelectionOptions {
    /// 1 px resolution: the margin is then exact to about half a pixel,
    /// finer than any ROI a user would set.
    fn default() -> Self {
        Self {
            initial_samples: 65,
            max_step_px: 1.0,
            min_zeta_step: 1e-7,
            max_samples: 20_000,
            trace_infeasible: true,
        }
    }
}

impl SelectionOptions {
    pub(crate) fn validate(&self) -> Result<(), IkSelectionError> {
        let invalid = |what, value, expected| {
            Err(IkSelectionError::InvalidParameter {
                what,
                value,
                expected,
            })
        };
        // usize -> f64 only for the error message.
        let count = |n: usize| n as f64;
        if self.initial_samples < 2 {
            return invalid(
                "initial_samples",
                count(self.initial_samples),
                "at least 2 (both ends)",
            );
        }
        if self.max_samples < self.initial_samples {
            return invalid(
                "max_samples",
                count(self.max_samples),
                "at least initial_samples",
            );
        }
        if self.max_step_px.is_nan() || self.max_step_px <= 0.0 {
            return invalid(
                "max_step_px",
                self.max_step_px,
                "a positive number (infinity: uniform sampling)",
            );
        }
        if !(self.min_zeta_step > 0.0 && self.min_zeta_step < 1.0) {
            return invalid("min_zeta_step", self.min_zeta_step, "a number in (0, 1)");
        }
        Ok(())
    }
}

/// The image trajectories of one interpolated path and its margin (eq. 5.9).
#[derive(Debug, Clone, PartialEq)]
pub struct Visibility {
    /// min over zeta and points of the signed distance to the ROI border
    /// (`Roi::border_distance_px`): negative when the path leaves the ROI
    /// somewhere, -infinity when some point is ever behind the camera.
    pub margin_px: f64,
    /// Every sample of every point projects into the ROI (eqs. 5.10-5.11);
    /// the same as `margin_px >= 0`.
    pub continuous: bool,
    /// Where the margin is attained (the first such sample), and by which point.
    pub worst_zeta: f64,
    pub worst_point: usize,
    /// (sample, point) pairs behind the camera (not projected).
    pub hidden_samples: usize,
    /// The sampled path parameters, increasing from 0 to 1.
    pub zeta: Vec<f64>,
    /// Per point, per sample of `zeta`: (u, v) px, `None` behind the camera.
    pub image_paths_px: Vec<Vec<Option<[f64; 2]>>>,
    /// Largest image step of a point between consecutive samples that the
    /// refinement looked at (steps far outside the ROI are left coarse), px.
    pub largest_step_px: f64,
    /// `max_samples` stopped the refinement before `max_step_px` was met.
    pub truncated: bool,
}

/// Where a solution stands at the goal configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkClass {
    /// Joint `joint` (0-based) has no 2 pi-shift within its limits;
    /// `value_rad` is its wrapped value.
    OutOfLimits { joint: usize, value_rad: f64 },
    /// Model distance d(q) within the collision model's safety margin.
    InCollision { distance_m: f64 },
    /// Within the limits and clear by `distance_m` > the safety margin.
    Feasible { distance_m: f64 },
}

/// One candidate goal configuration of eq. 5.4.
#[derive(Debug, Clone, PartialEq)]
pub struct IkCandidate {
    /// Index of its geometric solution in
    /// `ArmModel::inverse_kinematics_unfiltered` (eq. 5.5); 2 pi-shifts of
    /// one solution share it.
    pub solution_index: usize,
    pub q_rad: JointVector,
    pub class: IkClass,
    /// `None` when not traced (infeasible and `trace_infeasible` off).
    pub visibility: Option<Visibility>,
}

/// Why no candidate qualifies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum NoSolution {
    #[error("the desired flange pose is out of reach (no IK solution)")]
    Unreachable,
    #[error("every IK solution is outside the joint limits")]
    AllOutOfLimits,
    #[error("every IK solution within the joint limits is in collision")]
    AllInCollision,
    #[error("no feasible IK solution keeps the object continuously in the ROI")]
    NoneContinuouslyVisible,
}

/// Result of `select_most_visible`.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSelection {
    /// (bTe)_desired of eq. 5.6.
    pub b_t_e_desired: Isometry3<f64>,
    /// Number of geometric IK solutions (at most 8).
    pub geometric_solutions: usize,
    pub candidates: Vec<IkCandidate>,
    /// Index into `candidates` of the most robustly visible one (eq. 5.9).
    pub choice: Result<usize, NoSolution>,
}

impl IkSelection {
    pub fn selected(&self) -> Option<&IkCandidate> {
        self.choice.ok().and_then(|i| self.candidates.get(i))
    }
}

pub(crate) fn check_pose(
    what: &'static str,
    pose: &Isometry3<f64>,
) -> Result<(), IkSelectionError> {
    let finite = pose
        .translation
        .vector
        .iter()
        .chain(pose.rotation.coords.iter())
        .all(|x| x.is_finite());
    if finite {
        Ok(())
    } else {
        Err(IkSelectionError::NonFinite { what })
    }
}

pub(crate) fn check_joints(what: &'static str, q: &JointVector) -> Result<(), IkSelectionError> {
    if q.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(IkSelectionError::NonFinite { what })
    }
}

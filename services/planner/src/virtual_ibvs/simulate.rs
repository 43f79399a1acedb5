//! The IBVS law integrated on the model (thesis 3.3.2, 4.5.4, 5.6.2).

use common::camera::{CameraIntrinsics, MIN_DEPTH_M, interaction_matrix};
use common::msg::{JOINTS, Joints};
use common::robot::{ArmModel, DLS_EPS_DEFAULT, DLS_KAPPA_MAX_DEFAULT};
use nalgebra::{DMatrix, DVector, Isometry3, Point3};
use thiserror::Error;

/// Camera, its mounting and the static object points the run servos on.
#[derive(Debug, Clone, PartialEq)]
pub struct IbvsScene {
    pub arm: ArmModel,
    pub camera: CameraIntrinsics,
    pub e_t_c: Isometry3<f64>,
    /// Object points (features or OBB corners, 5.4.1), base frame, m.
    pub points_b_m: Vec<Point3<f64>>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualIbvsOptions {
    /// lambda of eq. 3.20, 1/s.
    pub lambda_per_s: f64,
    /// Fixed integration step, s.
    pub dt_s: f64,
    pub max_steps: usize,
    /// Converged when every feature is this close to its goal, px.
    pub tolerance_px: f64,
    /// kappa_max and eps of eq. C.3, for L and J_c.
    pub dls_kappa_max: f64,
    pub dls_eps: f64,
    /// A feature this close to the image border counts as lost, px.
    pub image_margin_px: f64,
    /// Largest joint step per integration step (the whole step is scaled,
    /// keeping the law's direction), rad: bounds the sampling of the path.
    pub max_joint_step_rad: f64,
    /// No progress: the largest feature error did not fall below
    /// `progress_ratio` times its value `progress_window_steps` earlier.
    pub progress_window_steps: usize,
    pub progress_ratio: f64,
}

impl Default for VirtualIbvsOptions {
    fn default() -> Self {
        VirtualIbvsOptions {
            lambda_per_s: 1.0,
            dt_s: 0.05,
            max_steps: 2000,
            tolerance_px: 0.5,
            dls_kappa_max: DLS_KAPPA_MAX_DEFAULT,
            dls_eps: DLS_EPS_DEFAULT,
            image_margin_px: 0.0,
            max_joint_step_rad: 0.02,
            progress_window_steps: 200,
            progress_ratio: 0.95,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum VirtualIbvsError {
    #[error("{what} is {value}: expected {expected}")]
    InvalidParameter {
        what: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("{what} joint {joint} (0-based) is {value}: expected a finite angle, rad")]
    NonFiniteJoints {
        what: &'static str,
        joint: usize,
        value: f64,
    },
    #[error("object point {index} is not finite")]
    NonFinitePoint { index: usize },
    #[error("no object points")]
    NoPoints,
    #[error("{got} desired features for {expected} object points")]
    FeatureCount { got: usize, expected: usize },
    #[error("desired feature {index} is not finite")]
    NonFiniteFeature { index: usize },
    #[error("object point {index} does not project at the goal (behind the camera)")]
    NotInFront { index: usize },
    #[error("camera: {0}")]
    Camera(#[from] common::camera::CameraError),
}

/// How a run ended. Steps count integration steps from 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IbvsEnd {
    Converged,
    /// Feature `point` left the image (with the margin) at the step.
    LeftImage {
        step: usize,
        point: usize,
    },
    /// Point `point` came within `MIN_DEPTH_M` of the camera plane or behind it.
    BehindCamera {
        step: usize,
        point: usize,
    },
    /// The step would cross the limit of joint `joint` (0-based).
    JointLimit {
        step: usize,
        joint: usize,
    },
    NoProgress {
        step: usize,
    },
    StepBudget,
    /// A DLS inverse or the law was not finite.
    NotFinite {
        step: usize,
    },
}

/// The configurations of a run (q_IBVS(zeta) sampled, thesis 5.6.3), each
/// with its largest feature error.
#[derive(Debug, Clone, PartialEq)]
pub struct IbvsTrajectory {
    /// q_0 = the start, ..., the last configuration reached, rad.
    pub q_rad: Vec<Joints>,
    /// Per configuration: max_i |s_i - s_i*|, px.
    pub error_px: Vec<f64>,
    pub end: IbvsEnd,
}

impl IbvsTrajectory {
    pub fn converged(&self) -> bool {
        self.end == IbvsEnd::Converged
    }
}

impl VirtualIbvsOptions {
    fn validate(&self) -> Result<(), VirtualIbvsError> {
        let positive = [
            ("lambda_per_s", self.lambda_per_s),
            ("dt_s", self.dt_s),
            ("tolerance_px", self.tolerance_px),
            ("max_joint_step_rad", self.max_joint_step_rad),
        ];
        for (what, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                let expected = "a finite positive number";
                return Err(VirtualIbvsError::InvalidParameter {
                    what,
                    value,
                    expected,
                });
            }
        }
        let non_negative = [
            ("dls_kappa_max", self.dls_kappa_max),
            ("dls_eps", self.dls_eps),
            ("image_margin_px", self.image_margin_px),
        ];
        for (what, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                let expected = "a finite number >= 0";
                return Err(VirtualIbvsError::InvalidParameter {
                    what,
                    value,
                    expected,
                });
            }
        }
        if !(self.progress_ratio > 0.0 && self.progress_ratio <= 1.0) {
            return Err(VirtualIbvsError::InvalidParameter {
                what: "progress_ratio",
                value: self.progress_ratio,
                expected: "a number in (0, 1]",
            });
        }
        Ok(())
    }
}

impl IbvsScene {
    pub(crate) fn validate(&self) -> Result<(), VirtualIbvsError> {
        self.camera.validate()?;
        if self.points_b_m.is_empty() {
            return Err(VirtualIbvsError::NoPoints);
        }
        if let Some(index) = self
            .points_b_m
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(VirtualIbvsError::NonFinitePoint { index });
        }
        let pose = self.e_t_c.to_homogeneous();
        if !pose.iter().all(|v| v.is_finite()) {
            let (what, value, expected) = ("e_t_c", f64::NAN, "a finite pose");
            return Err(VirtualIbvsError::InvalidParameter {
                what,
                value,
                expected,
            });
        }
        Ok(())
    }

    /// Per point: camera coordinates at q, m.
    fn points_c_m(&self, q: &Joints) -> Vec<Point3<f64>> {
        let c_t_b = self.arm.camera_pose(q, &self.e_t_c).inverse();
        self.points_b_m.iter().map(|p| c_t_b * p).collect()
    }
}

pub(crate) fn check_joints(what: &'static str, q: &Joints) -> Result<(), VirtualIbvsError> {
    match (0..JOINTS).find(|&j| !q[j].is_finite()) {
        Some(joint) => Err(VirtualIbvsError::NonFiniteJoints {
            what,
            joint,
            value: q[joint],
        }),
        None => Ok(()),
    }
}

/// The image features s(q) of the object points, px (the desired s* when q
/// is the goal); an error names a point that does not project.
pub fn features_px(scene: &IbvsScene, q: &Joints) -> Result<Vec<[f64; 2]>, VirtualIbvsError> {
    scene.validate()?;
    check_joints("q", q)?;
    scene
        .points_c_m(q)
        .iter()
        .enumerate()
        .map(|(index, p)| {
            scene
                .camera
                .project(p)
                .ok_or(VirtualIbvsError::NotInFront { index })
        })
        .collect()
}

/// Runs IBVS from `q_start` towards the features `desired_px` (one per
/// object point) until convergence or failure; see [`IbvsEnd`].
pub fn simulate(
    scene: &IbvsScene,
    q_start: &Joints,
    desired_px: &[[f64; 2]],
    options: &VirtualIbvsOptions,
) -> Result<IbvsTrajectory, VirtualIbvsError> {
    scene.validate()?;
    options.validate()?;
    check_joints("q_start", q_start)?;
    let n = scene.points_b_m.len();
    if desired_px.len() != n {
        let (got, expected) = (desired_px.len(), n);
        return Err(VirtualIbvsError::FeatureCount { got, expected });
    }
    if let Some(index) = desired_px
        .iter()
        .position(|s| !(s[0].is_finite() && s[1].is_finite()))
    {
        return Err(VirtualIbvsError::NonFiniteFeature { index });
    }
    let desired_xy: Vec<[f64; 2]> = desired_px
        .iter()
        .map(|s| scene.camera.normalized_from_pixel(*s))
        .collect();
    let limits = scene.arm.limits();
    let (width, height) = (
        f64::from(scene.camera.width_px),
        f64::from(scene.camera.height_px),
    );
    let margin = options.image_margin_px;
    let mut q = *q_start;
    let mut trajectory = IbvsTrajectory {
        q_rad: Vec::new(),
        error_px: Vec::new(),
        end: IbvsEnd::StepBudget,
    };
    for step in 0..=options.max_steps {
        let points_c = scene.points_c_m(&q);
        let mut l = DMatrix::zeros(2 * n, 6);
        let mut e = DVector::zeros(2 * n);
        let mut error_px: f64 = 0.0;
        for (i, p) in points_c.iter().enumerate() {
            // Written so that NaN counts as behind.
            let in_front = p.z >= MIN_DEPTH_M;
            if !in_front {
                trajectory.end = IbvsEnd::BehindCamera { step, point: i };
                return Ok(trajectory);
            }
            let Some(uv) = scene.camera.project(p) else {
                trajectory.end = IbvsEnd::BehindCamera { step, point: i };
                return Ok(trajectory);
            };
            let inside = |v: f64, size: f64| v >= margin && v <= size - margin;
            if !(inside(uv[0], width) && inside(uv[1], height)) {
                trajectory.end = IbvsEnd::LeftImage { step, point: i };
                return Ok(trajectory);
            }
            let (x, y) = (p.x / p.z, p.y / p.z);
            l.fixed_view_mut::<2, 6>(2 * i, 0)
                .copy_from(&interaction_matrix(x, y, p.z));
            e[2 * i] = x - desired_xy[i][0];
            e[2 * i + 1] = y - desired_xy[i][1];
            let du = uv[0] - desired_px[i][0];
            let dv = uv[1] - desired_px[i][1];
            error_px = error_px.max(du.hypot(dv));
        }
        trajectory.q_rad.push(q);
        trajectory.error_px.push(error_px);
        if error_px < options.tolerance_px {
            trajectory.end = IbvsEnd::Converged;
            return Ok(trajectory);
        }
        if step == options.max_steps {
            break;
        }
        let window = options.progress_window_steps;
        if window > 0 && step >= window {
            let before = trajectory.error_px[step - window];
            let progressed = error_px < options.progress_ratio * before;
            if !progressed {
                trajectory.end = IbvsEnd::NoProgress { step };
                return Ok(trajectory);
            }
        }
        let Some(dq) = joint_step(scene, &q, &l, &e, options) else {
            trajectory.end = IbvsEnd::NotFinite { step };
            return Ok(trajectory);
        };
        let next: Joints = std::array::from_fn(|j| q[j] + dq[j]);
        if let Some(v) = limits.first_violation(&next) {
            let joint = v.joint;
            trajectory.end = IbvsEnd::JointLimit { step, joint };
            return Ok(trajectory);
        }
        q = next;
    }
    Ok(trajectory)
}

/// dt J_c^+ (-lambda L^+ e), scaled down to the step limit; `None` when not
/// finite.
fn joint_step(
    scene: &IbvsScene,
    q: &Joints,
    l: &DMatrix<f64>,
    e: &DVector<f64>,
    options: &VirtualIbvsOptions,
) -> Option<Joints> {
    let (kappa, eps) = (options.dls_kappa_max, options.dls_eps);
    let v_c = common::servo::camera_twist(l, e, options.lambda_per_s, kappa, eps).ok()?;
    let qd = common::servo::joint_velocity(&scene.arm, q, &scene.e_t_c, &v_c, kappa, eps).ok()?;
    let mut dq: Joints = std::array::from_fn(|j| options.dt_s * qd[j]);
    let largest = dq.iter().map(|v| v.abs()).fold(0.0, f64::max);
    if !largest.is_finite() {
        return None;
    }
    if largest > options.max_joint_step_rad {
        let s = options.max_joint_step_rad / largest;
        dq.iter_mut().for_each(|v| *v *= s);
    }
    Some(dq)
}

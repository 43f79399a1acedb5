//! Classic image-based visual servoing (IBVS, thesis 3.3.2): a pure library,
//! no I/O, no clocks.
//!
//! # Control law
//!
//! Eq. 3.21, qd = -lambda J_c^+(q) L^+(x, y, Z) e, evaluated in its two
//! factors (the thesis form, not the pre-multiplied pixel Jacobian):
//!
//! 1. camera velocity screw `v_c = -lambda L^+ e` (eqs. 3.20-3.23). `e` stacks
//!    (x_i - x_i*, y_i - y_i*) of every usable feature in NORMALIZED image
//!    coordinates (both pixels mapped through C^-1, eq. 3.2), and `L` stacks
//!    the point interaction matrices of eq. 3.23 at the MEASURED (x_i, y_i)
//!    (`common::camera::interaction_matrix`: the standard form, correcting the
//!    swapped 1 + x^2 / 1 + y^2 of eq. 3.23 as printed).
//!    Keeping e and L in the same coordinates makes eq. 3.20 hold with
//!    `lambda` in 1/s and lets the DLS region `eps` act on a dimension-free L
//!    (with e in pixels, as eq. 3.19 prints it, lambda would absorb f ku).
//! 2. joint velocities `qd = J_c(q)^+ v_c` with the model camera Jacobian
//!    (`ArmModel::jacobian_camera` with the model eTc) at the measured q_k.
//!
//! Both `^+` are the damped least-squares inverse of Appendix C (eqs. C.1,
//! C.3), `common::robot::dls_inverse[_dyn]` with the scenario's kappa_max, eps.
//!
//! # Depth
//!
//! Z_i is the depth of model point i in the camera frame at the exposure of
//! the features, through the MODEL object pose bTo (thesis 3.3.2: "The distance
//! Z of a feature point to the image plane is obtained from the model of the
//! object"): the scenario's rough `[model] object_pose`, replaced by the
//! observer's `PoseEstimate.b_t_o` when a valid estimate arrives (the caller
//! chooses which bTo to pass). Not the desired depth: the current depth keeps
//! L exact at the current pose, which matters for the large approach motion.
//!
//! # What the law respects
//!
//! Only the joint velocity limits, by scaling the whole qd uniformly (the
//! direction of eq. 3.21 is kept). No FOV, joint-limit or collision handling:
//! that contrast with the MPC is the point. To keep its commands acceptable to
//! the joint server (which starts a quintic from its current reference and
//! rejects segments exceeding the velocity or acceleration limits, docs/DESIGN.md
//! §7 (joint server)), a command is shaped as a segment from that reference rather than
//! sent as a raw velocity: `common::trajectory::velocity_command` bounds the
//! velocity change per period (uniformly, so it may bend the direction while
//! it binds) and `stop_command` brakes within the acceleration limits.

use common::camera::{CameraIntrinsics, MIN_DEPTH_M, interaction_matrix};
use common::robot::{ArmModel, JointVector};
use common::trajectory::{CommandLimits, JointRef};
/// The runtime's uniform scaling, which [`step`] applies.
pub use controller::scale_to_limits;
use controller::{Shaped, shape_velocity};
use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector6};

/// What the law believes: kinematics, camera mounting, intrinsics, object.
#[derive(Debug, Clone)]
pub struct IbvsModel {
    pub arm: ArmModel,
    /// Model eTc (hand-measured camera pose in the flange frame).
    pub e_t_c: Isometry3<f64>,
    /// Model intrinsics (C of eq. 3.3).
    pub camera: CameraIntrinsics,
    /// Object model points in the object frame, m (Table 6.4 order).
    pub object_points_m: Vec<Point3<f64>>,
}

/// Tuning of the law and of the command shaping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IbvsGains {
    /// lambda of eq. 3.20, 1/s.
    pub lambda_per_s: f64,
    /// DLS kappa_max and eps (eq. C.3), for both L and J_c.
    pub dls_kappa_max: f64,
    pub dls_eps: f64,
    /// Fewest usable features for a step (3 span the 6 DoF; 4 avoid the
    /// 3-point ambiguities).
    pub min_features: usize,
    /// Velocity limits in force (Table 6.3 x scenario scale), rad/s.
    pub qd_max_rad_s: JointVector,
    /// Fraction of `qd_max_rad_s` commanded at most, in (0, 1].
    pub velocity_fraction: f64,
    /// What a segment may use (joint, velocity and acceleration limits and
    /// shares): the joint server rejects anything beyond its hard limits.
    pub segment_limits: CommandLimits,
}

/// One control step's inputs.
#[derive(Debug, Clone, Copy)]
pub struct StepInputs<'a> {
    /// Measured q_k now, rad (the camera Jacobian).
    pub q_rad: JointVector,
    /// The joint server's reference (q, qd, qdd) now: where its next quintic starts.
    pub reference: JointRef,
    /// Measured q at the exposure of the features, rad (depths, eq. 3.23).
    pub q_exposure_rad: JointVector,
    /// Measured (u, v) per model point, px; `None` if lost.
    pub measured_px: &'a [Option<[f64; 2]>],
    /// Desired (u*, v*) per model point, px; `None` if not in the reference.
    pub desired_px: &'a [Option<[f64; 2]>],
    /// Model bTo the depths come from.
    pub b_t_o: &'a Isometry3<f64>,
    /// Control period = segment duration, s.
    pub dt_s: f64,
}

/// One control step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// v_c = -lambda L^+ e: [v (m/s); omega (rad/s)] in camera coordinates.
    pub camera_twist: Vector6<f64>,
    /// J_c^+ v_c before any limiting, rad/s.
    pub qd_law_rad_s: JointVector,
    /// Commanded qd (velocity-scaled, change-limited), rad/s.
    pub qd_rad_s: JointVector,
    /// Commanded segment end, rad (`common::trajectory::blend_target_rad`).
    pub q_target_rad: JointVector,
    /// The command's quintic fits the velocity and acceleration limits
    /// (false only if even holding the reference velocity does not).
    pub segment_feasible: bool,
    /// Uniform factor applied for the velocity limits (1 = none).
    pub velocity_scale: f64,
    /// Uniform factor applied to the velocity change (1 = none).
    pub change_scale: f64,
    /// RMS of |p - p*| over the features used, px.
    pub rms_px: f64,
    pub features_used: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IbvsError {
    #[error("{used} usable features, at least {needed} needed")]
    TooFewFeatures { used: usize, needed: usize },
    #[error("damped least-squares inverse of {0} failed (not finite)")]
    Dls(&'static str),
    #[error("control law result is not finite")]
    NotFinite,
}

impl From<common::servo::LawError> for IbvsError {
    fn from(e: common::servo::LawError) -> Self {
        match e {
            common::servo::LawError::Dls(what) => IbvsError::Dls(what),
            common::servo::LawError::NotFinite => IbvsError::NotFinite,
        }
    }
}

impl IbvsModel {
    /// Depth Z_i (m) of every model point in the camera at `q_exposure`
    /// through the model `b_t_o`; `None` behind or too near the camera.
    pub fn depths_m(&self, q_exposure: &JointVector, b_t_o: &Isometry3<f64>) -> Vec<Option<f64>> {
        let c_t_o = self.arm.camera_pose(q_exposure, &self.e_t_c).inverse() * b_t_o;
        self.object_points_m
            .iter()
            .map(|p| {
                let z = (c_t_o * p).z;
                (z.is_finite() && z >= MIN_DEPTH_M).then_some(z)
            })
            .collect()
    }

    /// Eq. 3.22/3.23 stacked and the normalized error e: rows (2i, 2i + 1) per
    /// usable feature, in model-point order. Returns (L, e, rms_px, used).
    pub fn stacked(
        &self,
        measured_px: &[Option<[f64; 2]>],
        desired_px: &[Option<[f64; 2]>],
        depths_m: &[Option<f64>],
    ) -> (DMatrix<f64>, DVector<f64>, f64, usize) {
        let usable: Vec<([f64; 2], [f64; 2], f64)> = measured_px
            .iter()
            .zip(desired_px)
            .zip(depths_m)
            .filter_map(|((m, d), z)| Some(((*m)?, (*d)?, (*z)?)))
            .filter(|(m, d, _)| m.iter().chain(d).all(|c| c.is_finite()))
            .collect();
        let n = usable.len();
        let mut l = DMatrix::zeros(2 * n, 6);
        let mut e = DVector::zeros(2 * n);
        let mut sum_sq_px = 0.0;
        for (i, (m, d, z)) in usable.iter().enumerate() {
            let [x, y] = self.camera.normalized_from_pixel(*m);
            let [xd, yd] = self.camera.normalized_from_pixel(*d);
            l.fixed_view_mut::<2, 6>(2 * i, 0)
                .copy_from(&interaction_matrix(x, y, *z));
            e[2 * i] = x - xd;
            e[2 * i + 1] = y - yd;
            sum_sq_px += (m[0] - d[0]).powi(2) + (m[1] - d[1]).powi(2);
        }
        let rms = if n > 0 {
            (sum_sq_px / n as f64).sqrt()
        } else {
            f64::NAN
        };
        (l, e, rms, n)
    }
}

/// v_c = -lambda L^+ e with the DLS inverse (eqs. 3.21, C.1, C.3;
/// `common::servo`).
pub fn camera_twist(
    l: &DMatrix<f64>,
    e: &DVector<f64>,
    gains: &IbvsGains,
) -> Result<Vector6<f64>, IbvsError> {
    common::servo::camera_twist(l, e, gains.lambda_per_s, gains.dls_kappa_max, gains.dls_eps)
        .map_err(IbvsError::from)
}

/// qd = J_c(q)^+ v_c with the DLS inverse of the model camera Jacobian.
pub fn joint_velocity(
    model: &IbvsModel,
    q: &JointVector,
    camera_twist: &Vector6<f64>,
    gains: &IbvsGains,
) -> Result<JointVector, IbvsError> {
    common::servo::joint_velocity(
        &model.arm,
        q,
        &model.e_t_c,
        camera_twist,
        gains.dls_kappa_max,
        gains.dls_eps,
    )
    .map_err(IbvsError::from)
}

/// The law alone (what the controller runtime is given): depths, eq. 3.21
/// through both DLS inverses, before any limiting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawOutput {
    /// v_c = -lambda L^+ e: [v (m/s); omega (rad/s)] in camera coordinates.
    pub camera_twist: Vector6<f64>,
    /// J_c^+ v_c, rad/s.
    pub qd_law_rad_s: JointVector,
    /// RMS of |p - p*| over the features used, px.
    pub rms_px: f64,
    pub features_used: usize,
}

/// Eq. 3.21 on `inputs` (its `reference` and `dt_s` are not used).
pub fn law(
    model: &IbvsModel,
    gains: &IbvsGains,
    inputs: &StepInputs,
) -> Result<LawOutput, IbvsError> {
    let depths = model.depths_m(&inputs.q_exposure_rad, inputs.b_t_o);
    let (l, e, rms_px, used) = model.stacked(inputs.measured_px, inputs.desired_px, &depths);
    let needed = gains.min_features.max(1);
    if used < needed {
        return Err(IbvsError::TooFewFeatures { used, needed });
    }
    let twist = camera_twist(&l, &e, gains)?;
    let qd_law = joint_velocity(model, &inputs.q_rad, &twist, gains)?;
    Ok(LawOutput {
        camera_twist: twist,
        qd_law_rad_s: qd_law,
        rms_px,
        features_used: used,
    })
}

/// One IBVS step: [`law`], velocity scaling and the segment shaping (what
/// the controller runtime does with the law's velocity, for closed loops
/// without processes).
pub fn step(
    model: &IbvsModel,
    gains: &IbvsGains,
    inputs: &StepInputs,
) -> Result<StepOutput, IbvsError> {
    let LawOutput {
        camera_twist: twist,
        qd_law_rad_s: qd_law,
        rms_px,
        features_used: used,
    } = law(model, gains, inputs)?;
    let Shaped { segment, over } = shape_velocity(
        &inputs.reference,
        &qd_law,
        inputs.dt_s,
        gains.velocity_fraction,
        &gains.segment_limits,
    )
    .ok_or(IbvsError::NotFinite)?;
    let velocity_scale = 1.0 / over.max(1.0);
    let (q_target_rad, qd, change_scale, segment_feasible) = (
        segment.q_target_rad,
        segment.qd_target_rad_s,
        segment.change_scale,
        segment.fits,
    );
    if !(qd.iter().chain(&q_target_rad).all(|v| v.is_finite())) {
        return Err(IbvsError::NotFinite);
    }
    Ok(StepOutput {
        camera_twist: twist,
        qd_law_rad_s: qd_law,
        qd_rad_s: qd,
        q_target_rad,
        segment_feasible,
        velocity_scale,
        change_scale,
        rms_px,
        features_used: used,
    })
}

mod control_law;
pub use control_law::IbvsLaw;

#[cfg(test)]
mod tests;

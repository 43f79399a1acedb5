//! The state-feedback law with adaptive gains, eqs. 4.18 / 4.22:
//! qd = -lambda J_c^+(q) L_PBVS^-1 D e, one control step at a time.
//!
//! `J_c^+` is the damped least-squares inverse of Appendix C (eqs. C.1, C.3)
//! through `common::servo::joint_velocity`; `L_PBVS^-1` is exact
//! ([`crate::interaction`]). [`law`] is the law alone, what the controller
//! runtime is given. [`step`] adds what the runtime then does, for closed
//! loops without processes: as for IBVS, only the velocity limits are
//! respected (one uniform factor on the whole qd, keeping its direction), and
//! through `common::trajectory::velocity_command` what the joint server
//! accepts: the command is a segment from the server's current reference.

use common::robot::{ArmModel, JointVector};
use common::trajectory::{CommandLimits, JointRef};
use controller::{Shaped, shape_velocity};
use nalgebra::{Isometry3, Point3, Translation3, Vector6};

use crate::PbvsError;
use crate::adaptive::{AdaptiveGains, image_centroid};
use crate::error::{CurrentPose, ErrorFrame, PoseError, check_pose};
use crate::interaction::interaction_matrix_inverse;

/// What the law believes: kinematics, camera mounting, the object's centre.
#[derive(Debug, Clone)]
pub struct PbvsModel {
    pub arm: ArmModel,
    /// Model eTc (hand-measured camera pose in the flange frame).
    pub e_t_c: Isometry3<f64>,
    /// The object's centre in the object frame, m: the origin of the target
    /// frame the camera-frame error moves on a straight line (the thesis's
    /// target frame is at the object's centre, 4.2.4; a model's own origin
    /// need not be: the conrod's is at one end of the rod). The centroid of
    /// the model points ([`PbvsModel::centroid`]) unless the caller knows
    /// better. The target-frame error and theta r do not depend on it.
    pub object_centre_m: Point3<f64>,
}

impl PbvsModel {
    /// The centroid of the model points (the origin for none).
    pub fn centroid(points_m: &[Point3<f64>]) -> Point3<f64> {
        if points_m.is_empty() {
            return Point3::origin();
        }
        let sum = points_m
            .iter()
            .fold(nalgebra::Vector3::zeros(), |acc, p| acc + p.coords);
        Point3::from(sum / points_m.len() as f64)
    }

    /// A pose of the object frame re-based at the object's centre (same
    /// orientation): a_T_o Tr(centre).
    pub fn centred(&self, a_t_o: &Isometry3<f64>) -> Isometry3<f64> {
        a_t_o * Translation3::from(self.object_centre_m.coords)
    }
}

/// Tuning of the law and of the command shaping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PbvsGains {
    /// lambda of eqs. 4.17/4.19, 1/s.
    pub lambda_per_s: f64,
    /// Which translation error (eq. 4.1: `Target`, the default).
    pub error_frame: ErrorFrame,
    /// D_adaptive of eq. 4.20 (`enabled = false`: D = I, eq. 4.18).
    pub adaptive: AdaptiveGains,
    /// DLS kappa_max and eps of J_c (eq. C.3).
    pub dls_kappa_max: f64,
    pub dls_eps: f64,
    /// Velocity limits in force (Table 6.3 x scenario scale), rad/s.
    pub qd_max_rad_s: JointVector,
    /// Fraction of `qd_max_rad_s` commanded at most, in (0, 1].
    pub velocity_fraction: f64,
    /// What a segment may use (joint, velocity and acceleration limits and
    /// shares): the joint server rejects anything beyond its hard limits.
    pub segment_limits: CommandLimits,
}

impl PbvsGains {
    pub fn validate(&self) -> Result<(), PbvsError> {
        let positive = |field, value: f64| {
            (value.is_finite() && value > 0.0)
                .then_some(())
                .ok_or(PbvsError::InvalidGain {
                    field,
                    value,
                    expected: "a finite positive number",
                })
        };
        positive("lambda_per_s", self.lambda_per_s)?;
        for v in self.qd_max_rad_s {
            positive("qd_max_rad_s", v)?;
        }
        let f = self.velocity_fraction;
        if !(f > 0.0 && f <= 1.0) {
            return Err(PbvsError::InvalidGain {
                field: "velocity_fraction",
                value: f,
                expected: "a fraction in (0, 1]",
            });
        }
        for (field, value) in [
            ("dls_kappa_max", self.dls_kappa_max),
            ("dls_eps", self.dls_eps),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(PbvsError::InvalidGain {
                    field,
                    value,
                    expected: "a finite non-negative number",
                });
            }
        }
        self.adaptive.validate()
    }
}

/// One control step's inputs.
#[derive(Debug, Clone, Copy)]
pub struct StepInputs<'a> {
    /// Measured q_k now, rad (the camera Jacobian).
    pub q_rad: JointVector,
    /// The joint server's reference (q, qd, qdd) now: where its next quintic
    /// starts (only [`step`] uses it).
    pub reference: JointRef,
    /// The current cTo: the observer's estimate, directly or as bTo.
    pub current: CurrentPose,
    /// The desired c*To from the teach step.
    pub c_star_t_o: &'a Isometry3<f64>,
    /// Measured (u, v) per model point, px, `None` if lost: (u, v) of
    /// D_adaptive and the convergence measure.
    pub measured_px: &'a [Option<[f64; 2]>],
    /// Reference (u*, v*) per model point, px, same order (may be empty).
    pub desired_px: &'a [Option<[f64; 2]>],
    /// Control period = segment duration, s (only [`step`] uses it).
    pub dt_s: f64,
}

/// How far the step is from the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convergence {
    /// |c*t_c|: current to desired camera origin, m.
    pub translation_m: f64,
    /// theta of c*Rc, rad.
    pub rotation_rad: f64,
    /// RMS of |p - p*| over the features measured and in the reference, px;
    /// `None` if there are none (the same measure as the IBVS and MPC
    /// controllers report, so the runtime's px convergence rule applies).
    pub rms_px: Option<f64>,
    pub features_used: usize,
}

/// The law alone (what the controller runtime is given): eq. 4.22 before
/// any limiting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawOutput {
    /// e_PBVS (eq. 4.1) in the gains' frame: [e_t (m); theta r (rad)].
    pub error: Vector6<f64>,
    /// The diagonal of D_adaptive (eq. 4.20).
    pub d_diagonal: Vector6<f64>,
    /// Centroid of the measured features, px (`None` without any).
    pub centre_px: Option<[f64; 2]>,
    /// v_c = -lambda L^-1 D e: [v (m/s); omega (rad/s)] in camera coordinates.
    pub camera_twist: Vector6<f64>,
    /// J_c^+ v_c, rad/s.
    pub qd_law_rad_s: JointVector,
    pub convergence: Convergence,
}

/// One control step's result: the law and the command it became.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    pub law: LawOutput,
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
}

/// v_c = -lambda L_PBVS^-1 D e (eq. 4.22 before the robot Jacobian), with the
/// exact inverse and D given as its diagonal.
pub fn camera_twist(
    error: &PoseError,
    d_diagonal: &Vector6<f64>,
    lambda_per_s: f64,
) -> Result<Vector6<f64>, PbvsError> {
    let twist =
        -lambda_per_s * interaction_matrix_inverse(error) * d_diagonal.component_mul(&error.e);
    twist
        .iter()
        .all(|c| c.is_finite())
        .then_some(twist)
        .ok_or(PbvsError::NotFinite)
}

/// The image error every controller reports (`controller::image_rms_px`).
pub use controller::image_rms_px as rms_px;

/// Eq. 4.22 on `inputs`: the error (eq. 4.1), D_adaptive at the measured
/// features (eqs. 4.20/4.21), v_c = -lambda L^-1 D e and qd = J_c^+ v_c (DLS
/// of C.1/C.3), before any limiting. `reference` and `dt_s` are not used.
pub fn law(
    model: &PbvsModel,
    gains: &PbvsGains,
    inputs: &StepInputs,
) -> Result<LawOutput, PbvsError> {
    gains.validate()?;
    check_pose(&model.e_t_c, "the model eTc")?;
    if !inputs.q_rad.iter().all(|q| q.is_finite()) {
        return Err(PbvsError::NonFiniteInput("the measured q"));
    }
    if !model.object_centre_m.iter().all(|c| c.is_finite()) {
        return Err(PbvsError::NonFiniteInput("the model's object centre"));
    }
    let c_t_o = model.centred(&inputs.current.c_t_o(&model.arm, &model.e_t_c)?);
    check_pose(inputs.c_star_t_o, "the desired c*To")?;
    let error = PoseError::new(gains.error_frame, &c_t_o, &model.centred(inputs.c_star_t_o))?;
    let seen: Vec<[f64; 2]> = inputs
        .measured_px
        .iter()
        .flatten()
        .filter(|uv| uv.iter().all(|c| c.is_finite()))
        .copied()
        .collect();
    let d_diagonal = gains.adaptive.diagonal(inputs.measured_px);
    let twist = camera_twist(&error, &d_diagonal, gains.lambda_per_s)?;
    let qd_law = common::servo::joint_velocity(
        &model.arm,
        &inputs.q_rad,
        &model.e_t_c,
        &twist,
        gains.dls_kappa_max,
        gains.dls_eps,
    )?;
    let (rms, features_used) = rms_px(inputs.measured_px, inputs.desired_px);
    Ok(LawOutput {
        error: error.e,
        d_diagonal,
        centre_px: image_centroid(&seen),
        camera_twist: twist,
        qd_law_rad_s: qd_law,
        convergence: Convergence {
            translation_m: error.camera_distance_m(),
            rotation_rad: error.rotation_rad(),
            rms_px: rms,
            features_used,
        },
    })
}

/// One PBVS step: [`law`], the uniform velocity scaling and the segment
/// shaping from the joint server's reference (what the controller runtime
/// does with the law's velocity, for closed loops without processes).
pub fn step(
    model: &PbvsModel,
    gains: &PbvsGains,
    inputs: &StepInputs,
) -> Result<StepOutput, PbvsError> {
    if !inputs.reference.is_finite() {
        return Err(PbvsError::NonFiniteInput("the joint server's reference"));
    }
    if !(inputs.dt_s.is_finite() && inputs.dt_s > 0.0) {
        return Err(PbvsError::NonFiniteInput(
            "the control period (or it is not positive)",
        ));
    }
    let out = law(model, gains, inputs)?;
    let Shaped { segment, over } = shape_velocity(
        &inputs.reference,
        &out.qd_law_rad_s,
        inputs.dt_s,
        gains.velocity_fraction,
        &gains.segment_limits,
    )
    .ok_or(PbvsError::NotFinite)?;
    let velocity_scale = 1.0 / over.max(1.0);
    if !(segment
        .qd_target_rad_s
        .iter()
        .chain(&segment.q_target_rad)
        .all(|v| v.is_finite()))
    {
        return Err(PbvsError::NotFinite);
    }
    Ok(StepOutput {
        law: out,
        qd_rad_s: segment.qd_target_rad_s,
        q_target_rad: segment.q_target_rad,
        segment_feasible: segment.fits,
        velocity_scale,
        change_scale: segment.change_scale,
    })
}

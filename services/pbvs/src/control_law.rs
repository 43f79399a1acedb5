//! PBVS as a [`ControlLaw`] of the controller runtime: eq. 4.22 on the
//! runtime's inputs; the runtime scales, shapes and sends the velocity.
//!
//! # Which q the current pose is seen from
//!
//! The observer publishes bTo = bTc(q) cTo with q at the exposure of the
//! image its estimate came from. The law turns it back into cTo through the
//! model kinematics at the exposure of the NEWEST frame of features
//! (`Frame::q_exposure_rad`), not at the estimate's own exposure and not at
//! the q of now: for the object at rest this is the cTo of the image whose
//! features also give D_adaptive its (u, v) and the RMS its pixels, so the
//! error, the gains and the convergence measure describe one instant; and it
//! is exactly the observer's cTo whenever the estimate is of that frame. The
//! camera Jacobian is taken at the measured q of now (as IBVS does), since it
//! maps the velocity the arm is about to get.

use common::camera::CameraIntrinsics;
use common::msg::PoseEstimate;
use controller::{ControlLaw, LawInput, LawOutcome, LawStop, StepReport};
use nalgebra::{Isometry3, Point3};

use crate::error::{CurrentPose, check_pose};
use crate::law::{PbvsGains, PbvsModel, StepInputs, law};

/// The PBVS law with its goal.
#[derive(Debug, Clone)]
pub struct PbvsLaw {
    pub model: PbvsModel,
    pub gains: PbvsGains,
    /// The desired c*To (from the reference features, [`desired_c_t_o`]).
    pub c_star_t_o: Isometry3<f64>,
    /// Fewest valid features with a reference for a usable frame.
    pub min_features: usize,
    /// An estimate whose exposure is older than the newest frame's by more
    /// than this is not used (the law waits for the observer), s.
    pub pose_timeout_s: f64,
    servoing: bool,
}

impl PbvsLaw {
    pub fn new(
        model: PbvsModel,
        gains: PbvsGains,
        c_star_t_o: Isometry3<f64>,
        min_features: usize,
        pose_timeout_s: f64,
    ) -> Self {
        PbvsLaw {
            model,
            gains,
            c_star_t_o,
            min_features,
            pose_timeout_s,
            servoing: false,
        }
    }

    /// Why `estimate` cannot be used with `input`'s frame, if it cannot.
    fn stale(&self, estimate: &PoseEstimate, input: &LawInput<'_>) -> Option<String> {
        // The exposure the estimate derives from; its send time if the
        // observer gave none.
        let exposure_ns = match estimate.header.origin_ns {
            0 => estimate.header.stamp_ns,
            ns => ns,
        };
        let age_s = input.frame.stamp_ns.saturating_sub(exposure_ns) as f64 * 1e-9;
        (age_s > self.pose_timeout_s).then(|| {
            format!(
                "pose estimate {age_s:.2} s older than the features (timeout {} s)",
                self.pose_timeout_s
            )
        })
    }
}

/// c*To from the reference features: PnP of the object model on them
/// (`common::pnp::taught_view` gives oTc*, the desired camera in the object
/// frame), inverted. An error names why no pose explains the features.
pub fn desired_c_t_o(
    model_points_m: &[Point3<f64>],
    camera: &CameraIntrinsics,
    desired_px: &[Option<[f64; 2]>],
) -> Result<Isometry3<f64>, String> {
    let o_t_c_star = common::pnp::taught_view(model_points_m, camera, desired_px, &[])?;
    let c_star_t_o = o_t_c_star.inverse();
    check_pose(&c_star_t_o, "the taught c*To").map_err(|e| e.to_string())?;
    Ok(c_star_t_o)
}

impl ControlLaw for PbvsLaw {
    fn name(&self) -> &str {
        "pbvs"
    }

    fn min_features(&self) -> usize {
        self.min_features
    }

    fn step(&mut self, input: &LawInput<'_>) -> Result<LawOutcome, LawStop> {
        let Some(estimate) = input.pose else {
            return Ok(LawOutcome::Wait {
                reason: "no pose estimate on vision/pose yet".into(),
            });
        };
        if let Some(reason) = self.stale(estimate, input) {
            return Ok(LawOutcome::Wait { reason });
        }
        let inputs = StepInputs {
            q_rad: input.joint_state.q_rad,
            reference: input.reference,
            current: CurrentPose::InBase {
                b_t_o: estimate.b_t_o.to_isometry(),
                q_rad: input.frame.q_exposure_rad,
            },
            c_star_t_o: &self.c_star_t_o,
            measured_px: &input.frame.measured_px,
            desired_px: input.desired_px,
            dt_s: input.dt_s,
        };
        let out = law(&self.model, &self.gains, &inputs)
            .map_err(|e| LawStop::fault(format!("control law: {e}")))?;
        if !self.servoing {
            tracing::info!(
                translation_m = out.convergence.translation_m,
                rotation_deg = out.convergence.rotation_rad.to_degrees(),
                "first pose estimate: servoing"
            );
            self.servoing = true;
        }
        let c = out.convergence;
        let report = StepReport::image_error(c.rms_px.unwrap_or(f64::NAN), c.features_used);
        Ok(LawOutcome::Move {
            qd_rad_s: out.qd_law_rad_s,
            report,
        })
    }
}

//! IBVS as a [`ControlLaw`] of the controller runtime: eq. 3.21 on the
//! runtime's inputs; the runtime scales, shapes and sends the velocity.

use controller::{ControlLaw, LawInput, LawOutcome, LawStop, StepReport};
use nalgebra::Isometry3;

use crate::{IbvsGains, IbvsModel, StepInputs, law};

/// The IBVS law with its depth source.
#[derive(Debug, Clone)]
pub struct IbvsLaw {
    pub model: IbvsModel,
    pub gains: IbvsGains,
    /// The scenario's rough `[model] object_pose`: the depths' bTo until the
    /// observer's first valid estimate (and always with `pose_refresh` off).
    pub rough_b_t_o: Isometry3<f64>,
    /// Take bTo for the depths from the observer's estimate.
    pub pose_refresh: bool,
    depths_from_observer: bool,
}

impl IbvsLaw {
    pub fn new(
        model: IbvsModel,
        gains: IbvsGains,
        rough_b_t_o: Isometry3<f64>,
        pose_refresh: bool,
    ) -> Self {
        IbvsLaw {
            model,
            gains,
            rough_b_t_o,
            pose_refresh,
            depths_from_observer: false,
        }
    }
}

impl ControlLaw for IbvsLaw {
    fn name(&self) -> &str {
        "ibvs"
    }

    fn min_features(&self) -> usize {
        self.gains.min_features
    }

    fn step(&mut self, input: &LawInput<'_>) -> Result<LawOutcome, LawStop> {
        let estimate = input
            .pose
            .filter(|_| self.pose_refresh)
            .map(|p| p.b_t_o.to_isometry());
        if estimate.is_some() && !self.depths_from_observer {
            tracing::info!("depths now from the observer's bTo");
            self.depths_from_observer = true;
        }
        let b_t_o = estimate.unwrap_or(self.rough_b_t_o);
        let inputs = StepInputs {
            q_rad: input.joint_state.q_rad,
            reference: input.reference,
            q_exposure_rad: input.frame.q_exposure_rad,
            measured_px: &input.frame.measured_px,
            desired_px: input.desired_px,
            b_t_o: &b_t_o,
            dt_s: input.dt_s,
        };
        let out = law(&self.model, &self.gains, &inputs)
            .map_err(|e| LawStop::fault(format!("control law: {e}")))?;
        Ok(LawOutcome::Move {
            qd_rad_s: out.qd_law_rad_s,
            report: StepReport::image_error(out.rms_px, out.features_used),
        })
    }
}

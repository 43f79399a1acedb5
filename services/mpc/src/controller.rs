//! The MPC visual servo control law (6.4): per control step, a bounded SQP
//! over q(1|k)..q(Nc|k) with Clarabel subproblems, a merit line search and a
//! warm start from the shifted previous solution.

use common::config::MpcConfig;
use common::robot::JointVector;
use nalgebra::Isometry3;

use crate::cost::{Evaluation, FovBox, StepProblem, flatten, unflatten};
use crate::elastic::Seed;
use crate::error::MpcError;
use crate::horizon::Horizon;
use crate::object_motion::ObjectTwist;
use crate::prediction::PredictionModel;
use crate::qp::{self, HardBounds};
use common::control::rms_px;

/// Extra joint bounds for every predicted q(i|k), e.g. the DCC box (eq. 6.62).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointBox {
    pub q_min_rad: JointVector,
    pub q_max_rad: JointVector,
}

/// What one control step k needs.
#[derive(Clone, Copy)]
pub struct StepInputs<'a> {
    /// q_k = q(0|k), rad.
    pub q_rad: JointVector,
    /// p_k per model point, px; `None` for a feature lost at k.
    pub measured_px: &'a [Option<[f64; 2]>],
    /// p_d per model point, px.
    pub desired_px: &'a [[f64; 2]],
    /// The model's bTo at q_k's time: refreshed from the observer, or the
    /// rough pose.
    pub b_t_o: &'a Isometry3<f64>,
    /// The object's estimated twist, held over the horizon (thesis 4.3);
    /// `None` predicts a still object.
    pub object_twist: Option<ObjectTwist>,
    /// Share of the velocity limits this step may use, (0, 1] (1 when
    /// servoing; less while coasting on a prediction).
    pub velocity_scale: f64,
    /// Optional extra box for every q(i|k) (DCC, eq. 6.62).
    pub extra_bounds: Option<&'a JointBox>,
    /// Time budget: returns true once no further SQP iteration may start.
    pub deadline_passed: Option<&'a dyn Fn() -> bool>,
}

/// Which constraint kinds bind at the returned plan.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ActiveConstraints {
    pub joint_limit: bool,
    pub velocity_limit: bool,
    pub extra_bounds: bool,
    /// A predicted feature within 0.5 px of the FOV margin or beyond.
    pub fov: bool,
    /// The plan violates the FOV margin (elastic slack in use).
    pub fov_slack: bool,
}

/// The plan of one control step.
#[derive(Debug, Clone)]
pub struct StepOutput {
    /// q(1|k): the next joint target, rad.
    pub q_target_rad: JointVector,
    /// Planned velocity on arrival, qdot(1|k) (qdot(0|k) if Np = 1), rad/s.
    pub qd_target_rad_s: JointVector,
    /// q(1|k)..q(Np|k), for the DCC check.
    pub predicted_q_rad: Vec<JointVector>,
    /// C of eq. 6.24 at the plan.
    pub cost: f64,
    /// Largest FOV-margin violation of the plan over the horizon, px.
    pub fov_violation_px: f64,
    /// SQP iterations that improved the plan.
    pub iterations: u32,
    pub active: ActiveConstraints,
    /// RMS of |p_k - p_d| over the measured features, px.
    pub rms_px: f64,
}

/// MPC controller state: model, tuning and the previous plan.
#[derive(Debug, Clone)]
pub struct MpcController {
    model: PredictionModel,
    horizon: Horizon,
    config: MpcConfig,
    qd_max_rad_s: JointVector,
    previous: Option<(JointVector, Vec<JointVector>)>,
    /// The FOV rows near binding at the last QP (see `elastic::Seed`).
    fov_seed: Seed,
}

/// Slack on the hard bounds when checking a warm start or q_k, rad, rad/s.
const FEAS_TOL: f64 = 1e-9;
/// SQP stops once an iteration improves the merit by less than this fraction.
const SQP_RELATIVE_GAIN_STOP: f64 = 1e-3;

impl MpcController {
    /// `qd_max_rad_s`: velocity limits in force (Table 6.3 x scale).
    pub fn new(
        config: &MpcConfig,
        model: PredictionModel,
        qd_max_rad_s: JointVector,
    ) -> Result<Self, MpcError> {
        let horizon = Horizon::new(
            config.horizon_np as usize,
            config.horizon_nc as usize,
            config.dt_s,
        )
        .ok_or_else(|| MpcError::InvalidConfig("need 1 <= Nc <= Np and dt_s > 0".into()))?;
        if !qd_max_rad_s.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(MpcError::InvalidConfig("qd_max_rad_s must be > 0".into()));
        }
        if model.is_empty() {
            return Err(MpcError::InvalidConfig("no model points".into()));
        }
        Ok(MpcController {
            model,
            horizon,
            config: config.clone(),
            qd_max_rad_s,
            previous: None,
            fov_seed: Seed::default(),
        })
    }

    pub fn horizon(&self) -> &Horizon {
        &self.horizon
    }

    pub fn model(&self) -> &PredictionModel {
        &self.model
    }

    /// How far any first step q(1|k) - q_k can reach per joint: the velocity
    /// limit over one prediction step (eq. 6.17), rad.
    pub fn first_step_reach_rad(&self) -> JointVector {
        self.qd_max_rad_s.map(|v| v * self.horizon.dt_s())
    }

    /// The velocity limits in force (before a step's `velocity_scale`), rad/s.
    pub fn qd_max_rad_s(&self) -> JointVector {
        self.qd_max_rad_s
    }

    /// Forget the previous plan (no warm start at the next step).
    pub fn reset(&mut self) {
        self.previous = None;
        self.fov_seed.clear();
    }

    /// One control step k: plan q(1|k)..q(Np|k) and return the next target.
    pub fn step(&mut self, inputs: &StepInputs<'_>) -> Result<StepOutput, MpcError> {
        let n = self.model.len();
        check_len("measured_px", inputs.measured_px.len(), n)?;
        check_len("desired_px", inputs.desired_px.len(), n)?;
        let q_k = inputs.q_rad;
        if !q_k.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("q_rad"));
        }
        let finite = |p: &[f64; 2]| p.iter().all(|v| v.is_finite());
        if !inputs.measured_px.iter().flatten().all(finite) {
            return Err(MpcError::NonFinite("measured_px"));
        }
        if !inputs.desired_px.iter().all(finite) {
            return Err(MpcError::NonFinite("desired_px"));
        }
        let scale = inputs.velocity_scale;
        if !(scale > 0.0 && scale <= 1.0) {
            return Err(MpcError::InvalidConfig(format!(
                "velocity_scale {scale} is outside (0, 1]"
            )));
        }
        let bounds = self.hard_bounds(inputs.extra_bounds, scale);
        if let Some(joint) = (0..6).find(|&r| {
            !(q_k[r] >= bounds.q_lo_rad[r] - FEAS_TOL && q_k[r] <= bounds.q_hi_rad[r] + FEAS_TOL)
        }) {
            return Err(MpcError::StartOutsideBounds { joint });
        }
        let p_qk = self
            .model
            .features(&q_k, inputs.b_t_o)
            .ok_or(MpcError::ModelPointBehindCamera)?;
        // eps = p(q) - p_d + (p_k - p(q_k)) = p(q) - target (erratum, docs/DESIGN.md §12 (errata)).
        let target_px: Vec<Option<[f64; 2]>> = inputs
            .measured_px
            .iter()
            .zip(inputs.desired_px)
            .zip(&p_qk)
            .map(|((m, d), p0)| m.map(|m| [d[0] - m[0] + p0[0], d[1] - m[1] + p0[1]]))
            .collect();
        let rms = rms_px(inputs.measured_px, inputs.desired_px).ok_or(MpcError::NoFeatures)?;
        let margin = self.config.fov_margin_px;
        let mut problem = StepProblem {
            horizon: &self.horizon,
            model: &self.model,
            b_t_o: inputs.b_t_o,
            object_twist: inputs.object_twist,
            q_k,
            target_px,
            q_weight: self.config.q_weight,
            w_weight: self.config.w_weight,
            fov: FovBox {
                u_min_px: margin,
                u_max_px: f64::from(self.model.camera.width_px) - margin,
                v_min_px: margin,
                v_max_px: f64::from(self.model.camera.height_px) - margin,
            },
            fov_penalty: self.config.fov_slack_penalty,
        };
        // The `mpc.*` trace spans time the phases for benches/mpc_step.rs;
        // with trace level off each costs one cached interest check.
        let (mut x, mut eval) = {
            let _s = tracing::trace_span!("mpc.start").entered();
            let hold = match problem.evaluate_hold(&p_qk) {
                Some(hold) => hold,
                None => {
                    // The extrapolated object would pass behind the camera
                    // within the horizon (a twist far off, or the object
                    // really leaving): predict it still, as without an
                    // estimate, rather than give up the step.
                    problem.object_twist = None;
                    problem
                        .evaluate_hold(&p_qk)
                        .ok_or(MpcError::ModelPointBehindCamera)?
                }
            };
            self.start(&problem, &bounds, hold)
        };
        let mut iterations = 0;
        for it in 0..self.config.sqp_max_iterations {
            if it > 0 && inputs.deadline_passed.is_some_and(|f| f()) {
                break;
            }
            let lin = {
                let _s = tracing::trace_span!("mpc.linearise").entered();
                problem.linearise(&x)
            };
            let Some(lin) = lin else {
                break;
            };
            let d = match qp::solve(&problem, &lin, &bounds, &mut self.fov_seed) {
                Ok(d) => d,
                Err(e) if it == 0 => return Err(MpcError::Solver(e)),
                Err(_) => break,
            };
            let _ls = tracing::trace_span!("mpc.line_search").entered();
            let x0 = flatten(&x);
            let accepted = [1.0, 0.5, 0.25, 0.125].into_iter().find_map(|alpha| {
                let cand = unflatten(&(&x0 + alpha * &d));
                let e = problem.evaluate(&cand)?;
                (e.merit < eval.merit).then_some((cand, e))
            });
            let Some((cand, e)) = accepted else { break };
            let gain = eval.merit - e.merit;
            x = cand;
            eval = e;
            iterations += 1;
            if gain <= SQP_RELATIVE_GAIN_STOP * eval.merit.abs() || d.amax() < 1e-10 {
                break;
            }
        }
        let _s = tracing::trace_span!("mpc.output").entered();
        let out = self.output(
            &problem,
            &eval,
            &bounds,
            inputs.extra_bounds.is_some(),
            iterations,
            rms,
        );
        self.previous = Some((q_k, x));
        Ok(out)
    }

    fn hard_bounds(&self, extra: Option<&JointBox>, velocity_scale: f64) -> HardBounds {
        let lim = self.model.arm.limits();
        let mut b = HardBounds {
            q_lo_rad: lim.q_min_rad,
            q_hi_rad: lim.q_max_rad,
            qd_max_rad_s: self.qd_max_rad_s.map(|v| v * velocity_scale),
        };
        if let Some(e) = extra {
            for r in 0..6 {
                b.q_lo_rad[r] = b.q_lo_rad[r].max(e.q_min_rad[r]);
                b.q_hi_rad[r] = b.q_hi_rad[r].min(e.q_max_rad[r]);
            }
        }
        b
    }

    /// The better (by merit) of holding still (`hold_eval`) and the shifted
    /// previous plan, if that satisfies the hard bounds.
    fn start(
        &self,
        problem: &StepProblem<'_>,
        b: &HardBounds,
        hold_eval: Evaluation,
    ) -> (Vec<JointVector>, Evaluation) {
        let hold = vec![problem.q_k; self.horizon.nc()];
        let warm = self
            .previous
            .as_ref()
            .map(|(q_prev, x_prev)| self.horizon.shifted(q_prev, x_prev))
            .filter(|w| self.feasible(&problem.q_k, w, b))
            .and_then(|w| problem.evaluate(&w).map(|e| (w, e)));
        match warm {
            Some((w, e)) if e.merit < hold_eval.merit => (w, e),
            _ => (hold, hold_eval),
        }
    }

    fn feasible(&self, q_k: &JointVector, x: &[JointVector], b: &HardBounds) -> bool {
        let pos_ok = self.horizon.positions(q_k, x).iter().all(|q| {
            (0..6).all(|r| q[r] >= b.q_lo_rad[r] - FEAS_TOL && q[r] <= b.q_hi_rad[r] + FEAS_TOL)
        });
        let vel = self.horizon.velocities(q_k, x);
        let vel_ok = vel[..self.horizon.distinct_velocities()]
            .iter()
            .all(|v| (0..6).all(|r| v[r].abs() <= b.qd_max_rad_s[r] + FEAS_TOL));
        pos_ok && vel_ok
    }

    fn output(
        &self,
        problem: &StepProblem<'_>,
        eval: &Evaluation,
        b: &HardBounds,
        has_extra: bool,
        iterations: u32,
        rms: f64,
    ) -> StepOutput {
        let h = &self.horizon;
        let positions = eval.positions.clone();
        let velocities = &eval.velocities;
        let lim = self.model.arm.limits();
        let tol = 1e-6;
        let mut active = ActiveConstraints::default();
        let mut fov_violation_px = 0.0_f64;
        for (q, p) in positions.iter().zip(&eval.features) {
            for (r, qr) in q.iter().enumerate() {
                let at_lo = *qr <= b.q_lo_rad[r] + tol;
                let at_hi = *qr >= b.q_hi_rad[r] - tol;
                let limit_lo = (b.q_lo_rad[r] - lim.q_min_rad[r]).abs() < 1e-12;
                let limit_hi = (b.q_hi_rad[r] - lim.q_max_rad[r]).abs() < 1e-12;
                active.joint_limit |= (at_lo && limit_lo) || (at_hi && limit_hi);
                active.extra_bounds |= has_extra && ((at_lo && !limit_lo) || (at_hi && !limit_hi));
            }
            let near = p.iter().any(|[u, w]| {
                (u - problem.fov.u_min_px).min(problem.fov.u_max_px - u) < 0.5
                    || (w - problem.fov.v_min_px).min(problem.fov.v_max_px - w) < 0.5
            });
            active.fov |= near;
            fov_violation_px = fov_violation_px.max(problem.fov.violation_px(p));
        }
        active.fov_slack = fov_violation_px > 1e-3;
        active.velocity_limit = velocities[..h.distinct_velocities()]
            .iter()
            .any(|v| (0..6).any(|r| v[r].abs() >= b.qd_max_rad_s[r] * (1.0 - 1e-6)));
        StepOutput {
            q_target_rad: positions[0],
            qd_target_rad_s: velocities[1.min(h.np() - 1)],
            cost: eval.cost,
            predicted_q_rad: positions,
            fov_violation_px,
            iterations,
            active,
            rms_px: rms,
        }
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), MpcError> {
    if got == expected {
        Ok(())
    } else {
        Err(MpcError::DimensionMismatch {
            what,
            got,
            expected,
        })
    }
}

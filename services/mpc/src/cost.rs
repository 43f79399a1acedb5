//! The MPC cost of one control step (eq. 6.24) with the corrected error of
//! docs/DESIGN.md §12 (errata), its elastic field-of-view merit, and its Gauss-Newton model.
//!
//! C(x) = 1/2 sum_{i=1}^{Np} eps(i|k)^T Q eps(i|k)
//!      + 1/2 sum_{i=0}^{Np-1} qdot(i|k)^T W qdot(i|k),
//! eps(i|k) = p(q(i|k)) - p_d + (p_k - p(q_k))   (eqs. 6.21/6.22, erratum),
//! qdot(i|k) = (q(i+1|k) - q(i|k)) / dt          (eq. 6.12).
//! W weighs joint VELOCITIES (rad/s), so a position step dq costs
//! w |dq|^2 / dt^2. The thesis's sums over 1..Np-1 are read as Np errors at
//! the predicted positions and the Np velocities leading to them.

use common::robot::JointVector;
use nalgebra::{DMatrix, DVector, Isometry3, Matrix6, Vector6};

use crate::horizon::Horizon;
use crate::object_motion::ObjectTwist;
use crate::prediction::{FeatureJacobians, PredictionModel};

/// Image rectangle the features must stay in, margin applied, px (6.18, 6.19).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FovBox {
    pub u_min_px: f64,
    pub u_max_px: f64,
    pub v_min_px: f64,
    pub v_max_px: f64,
}

impl FovBox {
    /// Largest violation of the box by any feature, px (0 inside).
    pub fn violation_px(&self, uv_px: &[[f64; 2]]) -> f64 {
        uv_px.iter().fold(0.0_f64, |m, [u, v]| {
            m.max(self.u_min_px - u)
                .max(u - self.u_max_px)
                .max(self.v_min_px - v)
                .max(v - self.v_max_px)
        })
    }
}

/// Everything fixed during one control step k.
#[derive(Debug, Clone)]
pub struct StepProblem<'a> {
    pub horizon: &'a Horizon,
    pub model: &'a PredictionModel,
    /// The model's object pose bTo (rough or refreshed) at q_k's time.
    pub b_t_o: &'a Isometry3<f64>,
    /// The object's estimated twist, held over the horizon: step i sees the
    /// object i dt later (thesis 4.3); `None` for a still object.
    pub object_twist: Option<ObjectTwist>,
    /// q_k = q(0|k) (eq. 6.33).
    pub q_k: JointVector,
    /// Per feature p_d - (p_k - p(q_k)), so eps(i|k) = p(q(i|k)) - target;
    /// `None` for a feature not measured at k (no image term).
    pub target_px: Vec<Option<[f64; 2]>>,
    /// Q = q_weight I.
    pub q_weight: f64,
    /// W = w_weight I.
    pub w_weight: f64,
    pub fov: FovBox,
    /// Exact L1 penalty per px of FOV violation per step.
    pub fov_penalty: f64,
}

/// The nonlinear cost terms at one x, kept so that the line search's
/// kinematics serve the step's output too.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// q(1|k)..q(Np|k).
    pub positions: Vec<JointVector>,
    /// qdot(0|k)..qdot(Np-1|k), rad/s.
    pub velocities: Vec<JointVector>,
    /// p(q(i|k)) per step.
    pub features: Vec<Vec<[f64; 2]>>,
    /// C(x).
    pub cost: f64,
    /// C(x) + penalty x sum of per-step FOV violations.
    pub merit: f64,
}

/// The Gauss-Newton model of C around x: C(x + d) ~ C + g^T d + 1/2 d^T H d.
#[derive(Debug, Clone)]
pub struct Linearisation {
    /// q(1|k)..q(Np|k) at x.
    pub positions: Vec<JointVector>,
    /// qdot(0|k)..qdot(Np-1|k) at x, rad/s.
    pub velocities: Vec<JointVector>,
    /// p(q(i|k)) and d p / d q per step.
    pub features: Vec<FeatureJacobians>,
    /// dC/dx, exact (chain rule through the horizon).
    pub gradient: DVector<f64>,
    /// Gauss-Newton Hessian (J^T Q J terms + the exact W terms).
    pub hessian: DMatrix<f64>,
}

impl StepProblem<'_> {
    /// Number of decision variables, 6 Nc.
    pub fn n_vars(&self) -> usize {
        6 * self.horizon.nc()
    }

    /// bTo at prediction step i (i dt after q_k's time).
    pub fn b_t_o_at(&self, i: usize) -> Isometry3<f64> {
        match &self.object_twist {
            None => *self.b_t_o,
            Some(t) => t.advance(self.b_t_o, i as f64 * self.horizon.dt_s()),
        }
    }

    /// The nonlinear terms at x (C(x) and the line-search merit of the
    /// elastic problem), `None` if a model point leaves the front
    /// of the camera.
    pub fn evaluate(&self, x: &[JointVector]) -> Option<Evaluation> {
        let positions = self.horizon.positions(&self.q_k, x);
        let features = positions
            .iter()
            .enumerate()
            .map(|(step, q)| self.model.features(q, &self.b_t_o_at(step + 1)))
            .collect::<Option<Vec<_>>>()?;
        let velocities = self.horizon.velocities(&self.q_k, x);
        Some(self.evaluation(positions, velocities, features))
    }

    /// [`Self::evaluate`] of holding still, x = (q_k, .., q_k), from
    /// p(q_k): with a still object every predicted step sees it and nothing
    /// moves, so no kinematics is needed; a moving object is projected per
    /// step from q_k (`None` if a point leaves the front of the camera).
    pub fn evaluate_hold(&self, p_qk: &[[f64; 2]]) -> Option<Evaluation> {
        let np = self.horizon.np();
        let features = match self.object_twist {
            None => vec![p_qk.to_vec(); np],
            Some(_) => (1..=np)
                .map(|i| self.model.features(&self.q_k, &self.b_t_o_at(i)))
                .collect::<Option<Vec<_>>>()?,
        };
        Some(self.evaluation(vec![self.q_k; np], vec![[0.0; 6]; np], features))
    }

    fn evaluation(
        &self,
        positions: Vec<JointVector>,
        velocities: Vec<JointVector>,
        features: Vec<Vec<[f64; 2]>>,
    ) -> Evaluation {
        let image: f64 = features.iter().map(|p| self.image_cost(p)).sum();
        let fov: f64 = features.iter().map(|p| self.fov.violation_px(p)).sum();
        let cost = image + self.velocity_cost(&velocities);
        Evaluation {
            positions,
            velocities,
            features,
            cost,
            merit: cost + self.fov_penalty * fov,
        }
    }

    fn image_cost(&self, p: &[[f64; 2]]) -> f64 {
        p.iter()
            .zip(&self.target_px)
            .filter_map(|(p, t)| t.map(|t| (p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2)))
            .sum::<f64>()
            * 0.5
            * self.q_weight
    }

    fn velocity_cost(&self, v: &[JointVector]) -> f64 {
        let sq: f64 = v.iter().flatten().map(|x| x * x).sum();
        0.5 * self.w_weight * sq
    }

    /// Gradient and Gauss-Newton Hessian at x.
    pub fn linearise(&self, x: &[JointVector]) -> Option<Linearisation> {
        let h = self.horizon;
        let nc = h.nc();
        let n = self.n_vars();
        let positions = h.positions(&self.q_k, x);
        let velocities = h.velocities(&self.q_k, x);
        let mut gradient = DVector::zeros(n);
        let mut hessian = DMatrix::zeros(n, n);
        let mut features = Vec::with_capacity(h.np());
        for (step, q) in positions.iter().enumerate() {
            // bTo does not depend on q: the moving object changes where the
            // Jacobian is taken, not its form.
            let f = self
                .model
                .features_and_jacobians(q, &self.b_t_o_at(step + 1))?;
            // A = sum_j J_j^T Q J_j, b = sum_j J_j^T Q eps_j at this step.
            let mut a = Matrix6::zeros();
            let mut b = Vector6::zeros();
            for ((uv, jac), t) in f.uv_px.iter().zip(&f.d_uv_dq).zip(&self.target_px) {
                let Some(t) = t else { continue };
                let e = nalgebra::Vector2::new(uv[0] - t[0], uv[1] - t[1]);
                a += self.q_weight * jac.transpose() * jac;
                b += self.q_weight * jac.transpose() * e;
            }
            let i = step + 1;
            for ja in 1..=nc {
                let ca = h.position_coef(i, ja);
                if ca == 0.0 {
                    continue;
                }
                let mut gb = gradient.fixed_rows_mut::<6>(6 * (ja - 1));
                gb += ca * b;
                for jb in 1..=nc {
                    let cb = h.position_coef(i, jb);
                    if cb != 0.0 {
                        let mut hb = hessian.fixed_view_mut::<6, 6>(6 * (ja - 1), 6 * (jb - 1));
                        hb += (ca * cb) * a;
                    }
                }
            }
            features.push(f);
        }
        for (i, v) in velocities.iter().enumerate() {
            for ja in 1..=nc {
                let da = h.velocity_coef(i, ja);
                if da == 0.0 {
                    continue;
                }
                for (r, vr) in v.iter().enumerate() {
                    gradient[6 * (ja - 1) + r] += self.w_weight * da * vr;
                }
                for jb in 1..=nc {
                    let db = h.velocity_coef(i, jb);
                    for r in 0..6 {
                        hessian[(6 * (ja - 1) + r, 6 * (jb - 1) + r)] += self.w_weight * da * db;
                    }
                }
            }
        }
        Some(Linearisation {
            positions,
            velocities,
            features,
            gradient,
            hessian,
        })
    }
}

/// Decision variables as one vector (joint-major within each q(j|k)).
pub fn flatten(x: &[JointVector]) -> DVector<f64> {
    DVector::from_iterator(6 * x.len(), x.iter().flatten().copied())
}

/// Inverse of [`flatten`]; `v.len()` must be a multiple of 6.
pub fn unflatten(v: &DVector<f64>) -> Vec<JointVector> {
    v.as_slice()
        .chunks_exact(6)
        .map(|c| [c[0], c[1], c[2], c[3], c[4], c[5]])
        .collect()
}

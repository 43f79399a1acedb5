//! The nonlinear bounds of eqs. 6.52-6.59: per joint, the least and greatest
//! closed-loop goal angle over the deviation box, each a box-constrained
//! optimisation over the six deviation parameters.
//!
//! Why the result bounds the true range. The range [min, max] of a
//! continuous q_j over the box is what eqs. 6.52-6.53 ask for. Each
//! optimisation returns a value attained at a feasible deviation, so on its
//! own it can only under-estimate the range (a local optimum that is not
//! global). Three things close that gap:
//! 1. Multi-start: q is evaluated at the centre and every corner of the box
//!    (the maps are nearly linear over the box, and a linear function takes
//!    its extremes at corners), and the SQP runs from the centre, from the
//!    corner where the linearisation at the centre is extreme (the thesis's
//!    start, eq. 6.51) and from the best `corner_starts` corners.
//! 2. The branch is checked over the whole box the same way (the three
//!    singularity margins are minimised too), so q is one smooth map there
//!    and not a patchwork of IK branches.
//! 3. Each bound is widened by `margin_rad` (default 1e-4 rad), which covers
//!    the optimiser's stopping tolerance (a Frank-Wolfe gap of 1e-7 rad,
//!    which bounds the improvement left when the objective is convex near
//!    the solution) with a wide reserve for curvature a local search could
//!    miss.
//!
//! The guarantee is therefore that of a multi-start local search, not a
//! certificate; the tests check it against Monte Carlo samples of the box.

use common::robot::JointVector;
use dcc::JointBox;
use nalgebra::{DVector, Matrix6};
use std::cell::Cell;
use std::f64::consts::PI;

use super::goal::{BranchMargins, SINGULAR_MARGINS, SINGULARITY_NAMES, label_quantities};
use super::optimize::{SqpSettings, minimize_on_unit_box};
use super::{
    BoundsError, ClosedLoopGoal, GoalFailure, PoseDelta, PoseDeviation, check_non_negative,
};

/// A joint that turns this close to pi has no unambiguous unwrapping.
const MAX_SWING_RAD: f64 = PI - 0.2;

/// Settings of the nonlinear bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearOptions {
    /// Added outside each optimised bound, rad (see the module docs).
    pub margin_rad: f64,
    /// Besides the centre and the linear prediction, the SQP starts from
    /// this many of the best corners.
    pub corner_starts: usize,
    /// QP subproblems per local solve.
    pub max_iterations: usize,
    /// Stop when the Frank-Wolfe gap (the first-order improvement left in
    /// the box) is below this, rad.
    pub gap_tolerance_rad: f64,
}

impl Default for NonlinearOptions {
    fn default() -> Self {
        NonlinearOptions {
            margin_rad: 1e-4,
            corner_starts: 3,
            max_iterations: 50,
            gap_tolerance_rad: 1e-7,
        }
    }
}

/// What the optimisations did, over all objectives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OptimiserReport {
    pub local_solves: usize,
    pub qp_solves: usize,
    /// Goal-map evaluations (IK + Jacobian), including the corner sweep.
    pub evaluations: usize,
    /// Local solves that stopped on the cap or a stalled trust region.
    pub unconverged: usize,
    /// Largest final Frank-Wolfe gap among those, rad.
    pub worst_gap_rad: f64,
}

/// [q_min, q_max] of eqs. 6.52-6.53 (asymmetric about q_hat in general).
#[derive(Debug, Clone, PartialEq)]
pub struct NonlinearBounds {
    pub q_goal_rad: JointVector,
    /// Least q_j over the box minus the margin, rad.
    pub lower_rad: JointVector,
    /// Greatest q_j over the box plus the margin, rad.
    pub upper_rad: JointVector,
    /// Deviations where the least / greatest q_j were found.
    pub argmin: [PoseDeviation; 6],
    pub argmax: [PoseDeviation; 6],
    pub margin_rad: f64,
    /// Smallest singularity margins over the box (all positive).
    pub branch_margins: BranchMargins,
    pub report: OptimiserReport,
}

impl NonlinearBounds {
    pub fn joint_box(&self) -> JointBox {
        JointBox {
            lower_rad: self.lower_rad,
            upper_rad: self.upper_rad,
        }
    }

    pub fn contains(&self, q: &JointVector) -> bool {
        self.joint_box().contains(q)
    }
}

impl NonlinearOptions {
    fn validate(&self) -> Result<(), BoundsError> {
        check_non_negative("margin_rad", self.margin_rad)?;
        check_non_negative("gap_tolerance_rad", self.gap_tolerance_rad)
    }
}

/// An objective on q: value and gradient in q.
type JointObjective = Box<dyn Fn(&JointVector) -> (f64, JointVector)>;

impl ClosedLoopGoal {
    /// Eqs. 6.52-6.59 for the box [-delta, delta]; see the module docs.
    pub fn nonlinear_bounds(
        &self,
        delta: &PoseDelta,
        options: &NonlinearOptions,
    ) -> Result<NonlinearBounds, BoundsError> {
        options.validate()?;
        let half = delta.to_vector();
        let free: Vec<usize> = (0..6).filter(|&k| half[k] > 0.0).collect();
        let n = free.len();
        let deviation = |u: &DVector<f64>| {
            let mut v = nalgebra::Vector6::zeros();
            for (i, &k) in free.iter().enumerate() {
                v[k] = half[k] * u[i];
            }
            PoseDeviation::from_vector(&v)
        };
        let evaluations = Cell::new(0usize);
        let undefined = |d: PoseDeviation, cause| BoundsError::GoalUndefined {
            deviation: d,
            cause,
        };

        // The corner sweep: every corner and the centre, shared by all objectives.
        let mut points: Vec<(DVector<f64>, JointVector)> = Vec::with_capacity((1 << n) + 1);
        let centre = DVector::zeros(n);
        for u in
            std::iter::once(centre.clone()).chain((0..1usize << n).map(|bits| {
                DVector::from_fn(n, |i, _| if (bits >> i) & 1 == 1 { 1.0 } else { -1.0 })
            }))
        {
            evaluations.set(evaluations.get() + 1);
            let d = deviation(&u);
            let q = self.goal_at(&d).map_err(|cause| undefined(d, cause))?;
            points.push((u, q));
        }

        let signs = self.branch().signs();
        let arm = self.arm().clone();
        let mut objectives: Vec<JointObjective> = Vec::new();
        for j in 0..6 {
            for sense in [1.0, -1.0] {
                objectives.push(Box::new(move |q: &JointVector| {
                    let mut grad = [0.0; 6];
                    grad[j] = sense;
                    (sense * q[j], grad)
                }));
            }
        }
        for (k, sign) in signs.iter().copied().enumerate() {
            let arm = arm.clone();
            objectives.push(Box::new(move |q: &JointVector| {
                let (value, grad) = label_quantities(&arm, q)[k];
                (sign * value, grad.map(|g| sign * g))
            }));
        }

        let settings = SqpSettings {
            max_iterations: options.max_iterations,
            gap_tolerance: options.gap_tolerance_rad,
        };
        let mut report = OptimiserReport::default();
        let mut minima: Vec<(f64, PoseDeviation)> = Vec::with_capacity(objectives.len());
        let (_, g0) = self
            .goal_jacobian_at(&PoseDeviation::ZERO)
            .map_err(|cause| undefined(PoseDeviation::ZERO, cause))?;
        for objective in &objectives {
            let reduced = |u: &DVector<f64>| -> Option<(f64, DVector<f64>)> {
                evaluations.set(evaluations.get() + 1);
                let (q, g) = self.goal_jacobian_at(&deviation(u)).ok()?;
                let (value, dq) = objective(&q);
                Some((value, reduced_gradient(&g, &dq, &free, &half)))
            };
            let (_, dq0) = objective(&self.q_goal_rad());
            let linear_corner = DVector::from_iterator(
                n,
                reduced_gradient(&g0, &dq0, &free, &half)
                    .iter()
                    .map(|g| if *g > 0.0 { -1.0 } else { 1.0 }),
            );
            let mut ranked: Vec<(f64, &DVector<f64>)> =
                points.iter().map(|(u, q)| (objective(q).0, u)).collect();
            ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (mut best, mut best_u) = (ranked[0].0, ranked[0].1.clone());
            let mut starts = vec![centre.clone(), linear_corner];
            starts.extend(
                ranked
                    .iter()
                    .filter(|(_, u)| !u.is_empty() && u.iter().all(|v| v.abs() == 1.0))
                    .take(options.corner_starts)
                    .map(|(_, u)| (*u).clone()),
            );
            let mut unique: Vec<DVector<f64>> = Vec::with_capacity(starts.len());
            for start in starts {
                if !unique.contains(&start) {
                    unique.push(start);
                }
            }
            for start in unique.iter().filter(|_| n > 0) {
                let Some(local) = minimize_on_unit_box(&reduced, start, &settings) else {
                    continue;
                };
                report.local_solves += 1;
                report.qp_solves += local.qp_solves;
                if !local.converged {
                    report.unconverged += 1;
                    report.worst_gap_rad = report.worst_gap_rad.max(local.gap);
                }
                if local.value < best {
                    (best, best_u) = (local.value, local.u);
                }
            }
            minima.push((best, deviation(&best_u)));
        }
        report.evaluations = evaluations.get();

        for (k, (value, d)) in minima[12..].iter().enumerate() {
            if *value < SINGULAR_MARGINS[k] {
                return Err(undefined(
                    *d,
                    GoalFailure::NearSingularity(SINGULARITY_NAMES[k]),
                ));
            }
        }
        let q_hat = self.q_goal_rad();
        let lower_rad: JointVector = std::array::from_fn(|j| minima[2 * j].0 - options.margin_rad);
        let upper_rad: JointVector =
            std::array::from_fn(|j| -minima[2 * j + 1].0 + options.margin_rad);
        for j in 0..6 {
            if upper_rad[j] - q_hat[j] > MAX_SWING_RAD || q_hat[j] - lower_rad[j] > MAX_SWING_RAD {
                let d = if upper_rad[j] - q_hat[j] > q_hat[j] - lower_rad[j] {
                    minima[2 * j + 1].1
                } else {
                    minima[2 * j].1
                };
                return Err(undefined(d, GoalFailure::JointSwing(j)));
            }
        }
        Ok(NonlinearBounds {
            q_goal_rad: q_hat,
            lower_rad,
            upper_rad,
            argmin: std::array::from_fn(|j| minima[2 * j].1),
            argmax: std::array::from_fn(|j| minima[2 * j + 1].1),
            margin_rad: options.margin_rad,
            branch_margins: BranchMargins {
                shoulder_m: minima[12].0,
                elbow: minima[13].0,
                wrist: minima[14].0,
            },
            report,
        })
    }
}

/// d objective / du for u the free box coordinates (d_k = Delta_k u_i).
fn reduced_gradient(
    g: &Matrix6<f64>,
    dq: &JointVector,
    free: &[usize],
    half: &nalgebra::Vector6<f64>,
) -> DVector<f64> {
    let row = nalgebra::RowVector6::from_row_slice(dq) * g;
    DVector::from_iterator(free.len(), free.iter().map(|&k| row[k] * half[k]))
}

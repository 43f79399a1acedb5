//! The linearised elastic FOV rows (6.18, 6.19) of one SQP subproblem,
//! u_min - s_i <= u_j + J_u dq(i|k) <= u_max + s_i (and v alike), and the
//! working set the QP is solved on.
//!
//! There are 4 n Np of them (400 for the conrod at Np = 10) and they cannot
//! be pruned by reach alone: within the velocity limits the features can
//! move hundreds of pixels over the horizon. But almost none bind. So the QP
//! is solved by constraint generation: first on the rows violated or nearly
//! so at the linearisation point, then, if the solution violates a dropped
//! row, again with the violated and nearly violated rows added. The reduced
//! QP's feasible set contains the full one's and the objective is the same,
//! so a solution satisfying every dropped row solves the full QP: the result
//! is exact, only the size of what Clarabel factorises changes (IPM work
//! grows with the row count; that dominated the step).

use crate::cost::{Linearisation, StepProblem};
use crate::horizon::Horizon;
use crate::qp::HardBounds;

/// Rows with less than this margin at the linearisation point start in the
/// working set, and rows the reduced solution brings this close to their
/// edge join it on a re-solve (so one re-solve usually settles it), px.
pub const NEAR_PX: f64 = 2.0;
/// A dropped row violated by more than this forces a re-solve, px: far below
/// any pixel error that matters, above the arithmetic noise.
pub const VIOLATION_TOL_PX: f64 = 1e-6;

/// One row grad . dq(i|k) - s_i <= rhs.
#[derive(Debug, Clone, Copy)]
pub struct FovRow {
    /// (step, feature, axis, side) as one index < 4 n Np, for the seed.
    pub id: usize,
    /// Prediction step i, 1..=Np.
    pub step: usize,
    /// +-d u/dq or +-d v/dq at the linearisation point, px/rad.
    pub grad: [f64; 6],
    /// Margin to the edge at the linearisation point, px (< 0: violated).
    pub rhs: f64,
}

impl FovRow {
    /// grad . dq(i|k) for the step d (joint-major, see `cost::flatten`).
    pub fn lhs(&self, h: &Horizon, d: &[f64]) -> f64 {
        (1..=h.nc())
            .map(|j| {
                let c = h.position_coef(self.step, j);
                if c == 0.0 {
                    return 0.0;
                }
                let dj = &d[6 * (j - 1)..6 * j];
                c * self.grad.iter().zip(dj).map(|(g, v)| g * v).sum::<f64>()
            })
            .sum()
    }

    /// Violation beyond the edge of the solution (d, slack of this step), px.
    pub fn excess(&self, h: &Horizon, d: &[f64], slack: f64) -> f64 {
        self.lhs(h, d) - slack - self.rhs
    }
}

/// Every FOV row that can become active within the hard bounds.
pub fn candidates(
    problem: &StepProblem<'_>,
    lin: &Linearisation,
    bounds: &HardBounds,
) -> Vec<FovRow> {
    let h = problem.horizon;
    let fov = &problem.fov;
    let mut rows = Vec::new();
    let n = problem.model.len();
    for (step, f) in lin.features.iter().enumerate() {
        let i = step + 1;
        // |q(i|k) - q_k| <= i qdot_max dt for both the linearisation point
        // and the solution (hard rows), so a row whose edge is farther than
        // the linearised feature can move is redundant.
        let reach_rad = bounds.qd_max_rad_s.map(|v| 2.0 * i as f64 * v * h.dt_s());
        for (feature, (uv, jac)) in f.uv_px.iter().zip(&f.d_uv_dq).enumerate() {
            for (axis, lo, hi) in [
                (0, fov.u_min_px, fov.u_max_px),
                (1, fov.v_min_px, fov.v_max_px),
            ] {
                let grad: [f64; 6] = std::array::from_fn(|r| jac[(axis, r)]);
                let reach_px: f64 = grad.iter().zip(&reach_rad).map(|(g, r)| g.abs() * r).sum();
                let id = 4 * (n * step + feature) + 2 * axis;
                if hi - uv[axis] <= reach_px {
                    rows.push(FovRow {
                        id,
                        step: i,
                        grad,
                        rhs: hi - uv[axis],
                    });
                }
                if uv[axis] - lo <= reach_px {
                    rows.push(FovRow {
                        id: id + 1,
                        step: i,
                        grad: grad.map(|g| -g),
                        rhs: uv[axis] - lo,
                    });
                }
            }
        }
    }
    rows
}

/// The working set: which candidates the next reduced QP carries.
#[derive(Debug, Clone)]
pub struct WorkingSet {
    pub member: Vec<bool>,
}

impl WorkingSet {
    /// Rows violated or within [`NEAR_PX`] of their edge at the
    /// linearisation point, and the rows of the seed.
    pub fn initial(rows: &[FovRow], seed: &Seed) -> Self {
        WorkingSet {
            member: rows
                .iter()
                .map(|r| r.rhs < NEAR_PX || seed.near.get(r.id).is_some_and(|s| *s))
                .collect(),
        }
    }

    /// Adds the dropped rows the solution (d, per-step slacks) violates
    /// or brings within [`NEAR_PX`]; false if none is violated (d solves
    /// the full QP).
    pub fn grow(&mut self, rows: &[FovRow], h: &Horizon, d: &[f64], slack: &[f64]) -> bool {
        let excess = |r: &FovRow| r.excess(h, d, slack[r.step - 1]);
        let violated = rows
            .iter()
            .zip(&self.member)
            .any(|(r, m)| !m && excess(r) > VIOLATION_TOL_PX);
        if violated {
            for (r, m) in rows.iter().zip(self.member.iter_mut()) {
                *m |= excess(r) > -NEAR_PX;
            }
        }
        violated
    }

    pub fn fill(&mut self) {
        self.member.fill(true);
    }
}

/// The rows that were within [`NEAR_PX`] of binding at the last solution,
/// by [`FovRow::id`]. They start the next working set (the next SQP
/// iteration, or the next control step, whose plan is much the same), which
/// saves the re-solve that would otherwise discover them again. A superset
/// of the needed rows costs a little Clarabel time, never exactness.
#[derive(Debug, Clone, Default)]
pub struct Seed {
    near: Vec<bool>,
}

impl Seed {
    /// Remembers the rows near binding at the solution (d, per-step slacks).
    pub fn remember(&mut self, rows: &[FovRow], h: &Horizon, d: &[f64], slack: &[f64]) {
        self.near.clear();
        for r in rows {
            if r.excess(h, d, slack[r.step - 1]) > -NEAR_PX {
                if self.near.len() <= r.id {
                    self.near.resize(r.id + 1, false);
                }
                self.near[r.id] = true;
            }
        }
    }

    pub fn clear(&mut self) {
        self.near.clear();
    }
}

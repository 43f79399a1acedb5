//! One SQP subproblem as a Clarabel QP in the step d = x - x_bar and one
//! FOV slack s_i >= 0 per prediction step:
//!
//! min 1/2 d^T H d + g^T d + rho sum_i s_i
//! s.t. q_lo <= q(i|k) <= q_hi                 (6.16 and the DCC box 6.62, hard)
//!      |qdot(i|k)| <= qdot_max, i < Nc        (6.17, hard; the rest repeat)
//!      u_min <= u_j + J_u dq(i|k) + ...       (6.18/6.19 linearised, -s_i elastic)
//!
//! Positions and velocities are affine in x (see `horizon`), so the hard rows
//! are exact; d = x_hold - x_bar (zero velocity) satisfies them whenever q_k does.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use common::robot::JointVector;
use nalgebra::DVector;

use crate::cost::{Linearisation, StepProblem};

/// Hard joint-position bounds of every predicted q(i|k) and the velocity
/// limits, rad and rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardBounds {
    pub q_lo_rad: JointVector,
    pub q_hi_rad: JointVector,
    pub qd_max_rad_s: JointVector,
}

/// Sparse rows `a^T z <= b` collected as triplets.
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    fn push(&mut self, entries: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        let r = self.b.len();
        for (c, val) in entries {
            if val != 0.0 {
                self.i.push(r);
                self.j.push(c);
                self.v.push(val);
            }
        }
        self.b.push(rhs);
    }
}

/// Builds and solves the subproblem at the linearisation `lin`; returns d.
pub fn solve(
    problem: &StepProblem<'_>,
    lin: &Linearisation,
    bounds: &HardBounds,
) -> Result<DVector<f64>, String> {
    let h = problem.horizon;
    let (np, nc) = (h.np(), h.nc());
    let nd = 6 * nc;
    let nz = nd + np;
    let mut rows = Rows {
        i: Vec::new(),
        j: Vec::new(),
        v: Vec::new(),
        b: Vec::new(),
    };
    let pos = |i: usize, r: usize, sign: f64| {
        (1..=nc).map(move |j| (6 * (j - 1) + r, sign * h.position_coef(i, j)))
    };
    for (step, q) in lin.positions.iter().enumerate() {
        let i = step + 1;
        // Past Nc, q(i|k) lies between q(Nc|k) and q(Np|k): those rows suffice.
        if i > nc && i < np {
            continue;
        }
        for (r, qr) in q.iter().enumerate() {
            rows.push(pos(i, r, 1.0), bounds.q_hi_rad[r] - qr);
            rows.push(pos(i, r, -1.0), qr - bounds.q_lo_rad[r]);
        }
    }
    for (i, v) in lin
        .velocities
        .iter()
        .enumerate()
        .take(h.distinct_velocities())
    {
        for (r, vr) in v.iter().enumerate() {
            let vel =
                |sign: f64| (1..=nc).map(move |j| (6 * (j - 1) + r, sign * h.velocity_coef(i, j)));
            rows.push(vel(1.0), bounds.qd_max_rad_s[r] - vr);
            rows.push(vel(-1.0), bounds.qd_max_rad_s[r] + vr);
        }
    }
    let fov = &problem.fov;
    for (step, f) in lin.features.iter().enumerate() {
        let i = step + 1;
        let slack = nd + step;
        // |q(i|k) - q_k| <= i qdot_max dt (hard rows), so a row whose edge
        // is farther than the linearised feature can move is redundant.
        let reach_rad = bounds.qd_max_rad_s.map(|v| 2.0 * i as f64 * v * h.dt_s());
        for (uv, jac) in f.uv_px.iter().zip(&f.d_uv_dq) {
            for (axis, lo, hi) in [
                (0, fov.u_min_px, fov.u_max_px),
                (1, fov.v_min_px, fov.v_max_px),
            ] {
                let reach_px: f64 = (0..6).map(|r| jac[(axis, r)].abs() * reach_rad[r]).sum();
                if uv[axis] - lo > reach_px && hi - uv[axis] > reach_px {
                    continue;
                }
                let grad = |sign: f64| {
                    (1..=nc)
                        .flat_map(move |j| {
                            let c = h.position_coef(i, j);
                            (0..6).map(move |r| (6 * (j - 1) + r, sign * c * jac[(axis, r)]))
                        })
                        .chain(std::iter::once((slack, -1.0)))
                };
                rows.push(grad(1.0), hi - uv[axis]);
                rows.push(grad(-1.0), uv[axis] - lo);
            }
        }
        rows.push([(slack, -1.0)], 0.0);
    }
    let m = rows.b.len();
    let a = CscMatrix::new_from_triplets(m, nz, rows.i, rows.j, rows.v);
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..nd {
        for r in 0..=c {
            let val = lin.hessian[(r, c)];
            if val != 0.0 {
                pi.push(r);
                pj.push(c);
                pv.push(val);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(nz, nz, pi, pj, pv);
    let mut q: Vec<f64> = lin.gradient.iter().copied().collect();
    q.extend(std::iter::repeat_n(problem.fov_penalty, np));
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 100,
        tol_gap_abs: 1e-6,
        tol_gap_rel: 1e-6,
        tol_feas: 1e-6,
        max_threads: 1,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(m)];
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &rows.b, &cones, settings).map_err(|e| format!("{e:?}"))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        status => return Err(format!("{status:?}")),
    }
    if sol.x.iter().any(|v| !v.is_finite()) {
        return Err("non-finite QP solution".into());
    }
    Ok(DVector::from_column_slice(&sol.x[..nd]))
}

//! One SQP subproblem as a Clarabel QP in the step d = x - x_bar and one
//! FOV slack s_i >= 0 per prediction step that has FOV rows:
//!
//! min 1/2 d^T H d + g^T d + rho sum_i s_i
//! s.t. q_lo <= q(i|k) <= q_hi                 (6.16 and the DCC box 6.62, hard)
//!      |qdot(i|k)| <= qdot_max, i < Nc        (6.17, hard; the rest repeat)
//!      u_min <= u_j + J_u dq(i|k) + ...       (6.18/6.19 linearised, -s_i elastic)
//!
//! Positions and velocities are affine in x (see `horizon`), so the hard rows
//! are exact; d = x_hold - x_bar (zero velocity) satisfies them whenever q_k does.
//! Hard rows on one variable (all of them for Nc = 1) are merged into one
//! bound per variable and side; the FOV rows go through the working set of
//! `elastic`, so Clarabel usually sees a dozen rows instead of hundreds.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use common::robot::JointVector;
use nalgebra::DVector;

use crate::cost::{Linearisation, StepProblem};
use crate::elastic::{self, FovRow, Seed, WorkingSet};

/// Hard joint-position bounds of every predicted q(i|k) and the velocity
/// limits, rad and rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardBounds {
    pub q_lo_rad: JointVector,
    pub q_hi_rad: JointVector,
    pub qd_max_rad_s: JointVector,
}

/// Constraint-generation rounds before every candidate row goes in (each
/// round adds at least one row, so this only caps pathological cases).
const MAX_ROUNDS: usize = 4;

/// Sparse rows `a^T z <= b` collected as triplets.
#[derive(Default)]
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

/// The hard rows of one linearisation: per-variable bounds lo <= d <= hi
/// and the rows on several variables.
struct HardRows {
    lo: Vec<f64>,
    hi: Vec<f64>,
    multi: Vec<(Vec<(usize, f64)>, f64)>,
}

impl HardRows {
    fn new(problem: &StepProblem<'_>, lin: &Linearisation, bounds: &HardBounds) -> Self {
        let h = problem.horizon;
        let (np, nc) = (h.np(), h.nc());
        let nd = 6 * nc;
        let mut rows = HardRows {
            lo: vec![f64::NEG_INFINITY; nd],
            hi: vec![f64::INFINITY; nd],
            multi: Vec::new(),
        };
        for (step, q) in lin.positions.iter().enumerate() {
            let i = step + 1;
            // Past Nc, q(i|k) lies between q(Nc|k) and q(Np|k): those rows suffice.
            if i > nc && i < np {
                continue;
            }
            for (r, qr) in q.iter().enumerate() {
                let a: Vec<_> = (1..=nc)
                    .map(|j| (6 * (j - 1) + r, h.position_coef(i, j)))
                    .collect();
                rows.push(&a, bounds.q_lo_rad[r] - qr, bounds.q_hi_rad[r] - qr);
            }
        }
        for (i, v) in lin
            .velocities
            .iter()
            .enumerate()
            .take(h.distinct_velocities())
        {
            for (r, vr) in v.iter().enumerate() {
                let a: Vec<_> = (1..=nc)
                    .map(|j| (6 * (j - 1) + r, h.velocity_coef(i, j)))
                    .collect();
                let lim = bounds.qd_max_rad_s[r];
                rows.push(&a, -lim - vr, lim - vr);
            }
        }
        rows
    }

    /// lo <= a^T d <= hi.
    fn push(&mut self, a: &[(usize, f64)], lo: f64, hi: f64) {
        let nz: Vec<_> = a.iter().copied().filter(|(_, v)| *v != 0.0).collect();
        match nz.as_slice() {
            [] => {}
            [(c, v)] => {
                let (l, u) = if *v > 0.0 {
                    (lo / v, hi / v)
                } else {
                    (hi / v, lo / v)
                };
                self.lo[*c] = self.lo[*c].max(l);
                self.hi[*c] = self.hi[*c].min(u);
            }
            _ => {
                let neg: Vec<_> = nz.iter().map(|(c, v)| (*c, -v)).collect();
                self.multi.push((nz, hi));
                self.multi.push((neg, -lo));
            }
        }
    }
}

/// Builds and solves the subproblem at the linearisation `lin`; returns d.
/// `seed` carries the nearly binding FOV rows from one call to the next.
pub fn solve(
    problem: &StepProblem<'_>,
    lin: &Linearisation,
    bounds: &HardBounds,
    seed: &mut Seed,
) -> Result<DVector<f64>, String> {
    let h = problem.horizon;
    let hard = HardRows::new(problem, lin, bounds);
    let fov = elastic::candidates(problem, lin, bounds);
    let mut working = WorkingSet::initial(&fov, seed);
    let mut round = 0;
    loop {
        let last = round == MAX_ROUNDS;
        if last {
            working.fill();
        }
        let (d, slack) = solve_reduced(problem, lin, &hard, &fov, &working)?;
        if last || !working.grow(&fov, h, &d, &slack) {
            seed.remember(&fov, h, &d, &slack);
            return Ok(DVector::from_vec(d));
        }
        round += 1;
    }
}

/// The subproblem with every candidate FOV row, for checking [`solve`].
#[cfg(test)]
pub fn solve_all_rows(
    problem: &StepProblem<'_>,
    lin: &Linearisation,
    bounds: &HardBounds,
) -> Result<DVector<f64>, String> {
    let hard = HardRows::new(problem, lin, bounds);
    let fov = elastic::candidates(problem, lin, bounds);
    let mut working = WorkingSet::initial(&fov, &Seed::default());
    working.fill();
    let (d, _) = solve_reduced(problem, lin, &hard, &fov, &working)?;
    Ok(DVector::from_vec(d))
}

/// The QP on the hard rows and the working FOV rows; returns d and the
/// slack of every prediction step (0 where the step has no working row).
fn solve_reduced(
    problem: &StepProblem<'_>,
    lin: &Linearisation,
    hard: &HardRows,
    fov: &[FovRow],
    working: &WorkingSet,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let build = tracing::trace_span!("mpc.qp_build").entered();
    let h = problem.horizon;
    let nd = 6 * h.nc();
    // Slack columns only for the steps that have working rows.
    let mut slack_col = vec![None; h.np()];
    let mut nz = nd;
    for (r, _) in fov.iter().zip(&working.member).filter(|(_, m)| **m) {
        if slack_col[r.step - 1].is_none() {
            slack_col[r.step - 1] = Some(nz);
            nz += 1;
        }
    }
    let mut rows = Rows::default();
    for c in 0..nd {
        if hard.hi[c].is_finite() {
            rows.push([(c, 1.0)], hard.hi[c]);
        }
        if hard.lo[c].is_finite() {
            rows.push([(c, -1.0)], -hard.lo[c]);
        }
    }
    for (a, b) in &hard.multi {
        rows.push(a.iter().copied(), *b);
    }
    for (r, _) in fov.iter().zip(&working.member).filter(|(_, m)| **m) {
        let slack = slack_col[r.step - 1].ok_or("working row without a slack")?;
        let entries = (1..=h.nc()).flat_map(|j| {
            let c = h.position_coef(r.step, j);
            (0..6).map(move |k| (6 * (j - 1) + k, c * r.grad[k]))
        });
        rows.push(entries.chain(std::iter::once((slack, -1.0))), r.rhs);
    }
    for c in nd..nz {
        rows.push([(c, -1.0)], 0.0);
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
    q.resize(nz, problem.fov_penalty);
    let cones = [NonnegativeConeT(m)];
    drop(build);
    let setup = tracing::trace_span!("mpc.qp_setup").entered();
    let mut solver = DefaultSolver::new(&p, &q, &a, &rows.b, &cones, settings())
        .map_err(|e| format!("{e:?}"))?;
    drop(setup);
    let _solve = tracing::trace_span!("mpc.qp_solve").entered();
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        status => return Err(format!("{status:?}")),
    }
    if sol.x.iter().any(|v| !v.is_finite()) {
        return Err("non-finite QP solution".into());
    }
    let slack = slack_col
        .iter()
        .map(|c| c.map_or(0.0, |c| sol.x[c].max(0.0)))
        .collect();
    Ok((sol.x[..nd].to_vec(), slack))
}

fn settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: 100,
        tol_gap_abs: 1e-8,
        tol_gap_rel: 1e-8,
        tol_feas: 1e-8,
        max_threads: 1,
        ..DefaultSettings::default()
    }
}

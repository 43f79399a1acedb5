//! A trust-region SQP for a smooth function on the unit box [-1, 1]^n:
//! each step minimises the quadratic model g^T p + 1/2 p^T B p over the box
//! intersected with the trust region |p|_inf <= radius, one Clarabel QP.
//!
//! B is the finite-difference Hessian of the analytic gradient with its
//! eigenvalues clipped at a small positive floor: the objectives (a joint
//! angle, a singularity margin) are nearly linear with curvature of either
//! sign, and clipping keeps the QP convex while the trust region stops the
//! nearly linear steps. A step is accepted when the actual decrease is at
//! least `ACCEPT_RATIO` of the predicted one.
//!
//! Termination: the Frank-Wolfe gap max_{v in box} g^T (u - v) = sum_k
//! (g_k u_k + |g_k|) at or below the tolerance (converged). It is zero
//! exactly at KKT points, it is in the objective's units, and for an
//! objective convex near the solution it bounds the improvement still
//! possible in the whole box. Otherwise the solve stops on no predicted
//! decrease, a trust region below `MIN_RADIUS` or the iteration cap
//! (reported as not converged, with the gap reached). Every iterate is
//! clamped into the box, so the value returned is attained at a feasible
//! point.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use nalgebra::{DMatrix, DVector};

/// Value and gradient at a point, `None` where the function is undefined.
pub(crate) type ValueGradient<'a> = dyn Fn(&DVector<f64>) -> Option<(f64, DVector<f64>)> + 'a;

const ACCEPT_RATIO: f64 = 1e-4;
const INITIAL_RADIUS: f64 = 0.5;
/// The box has width 2: a trust region of 2 covers all of it.
const MAX_RADIUS: f64 = 2.0;
const MIN_RADIUS: f64 = 1e-12;
/// Central-difference step of the Hessian, in box units.
const HESSIAN_STEP: f64 = 1e-5;
/// QP step components this close to a bound (box units) are put on it.
const SNAP_TOLERANCE: f64 = 1e-7;
/// Floor of the clipped Hessian's eigenvalues, relative to the largest |eigenvalue|.
const CURVATURE_FLOOR: f64 = 1e-9;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SqpSettings {
    pub max_iterations: usize,
    pub gap_tolerance: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LocalResult {
    pub u: DVector<f64>,
    pub value: f64,
    pub qp_solves: usize,
    pub gap: f64,
    pub converged: bool,
}

fn clamp_unit(u: &DVector<f64>) -> DVector<f64> {
    u.map(|v| v.clamp(-1.0, 1.0))
}

pub(crate) fn frank_wolfe_gap(u: &DVector<f64>, g: &DVector<f64>) -> f64 {
    u.iter()
        .zip(g.iter())
        .map(|(u, g)| g * u + g.abs())
        .sum::<f64>()
        .max(0.0)
}

/// B: the symmetrised central-difference Jacobian of the gradient, clipped
/// to positive semi-definite; the identity (scaled to the gradient) where a
/// neighbouring point is undefined.
fn model_hessian(f: &ValueGradient, u: &DVector<f64>, g: &DVector<f64>) -> DMatrix<f64> {
    let n = u.len();
    let fallback = || DMatrix::identity(n, n) * g.amax().max(1e-12);
    let mut h = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut plus = u.clone();
        let mut minus = u.clone();
        plus[k] += HESSIAN_STEP;
        minus[k] -= HESSIAN_STEP;
        let (Some((_, gp)), Some((_, gm))) = (f(&plus), f(&minus)) else {
            return fallback();
        };
        h.set_column(k, &((gp - gm) / (2.0 * HESSIAN_STEP)));
    }
    let sym = (&h + h.transpose()) * 0.5;
    let eigen = sym.symmetric_eigen();
    let largest = eigen.eigenvalues.amax();
    if !largest.is_finite() {
        return fallback();
    }
    let floor = CURVATURE_FLOOR * largest.max(1e-12);
    let clipped = eigen.eigenvalues.map(|l| l.max(floor));
    &eigen.eigenvectors * DMatrix::from_diagonal(&clipped) * eigen.eigenvectors.transpose()
}

/// argmin 1/2 p^T B p + g^T p over lo <= p <= hi, by Clarabel.
fn box_qp(
    b: &DMatrix<f64>,
    g: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
) -> Option<DVector<f64>> {
    let n = g.len();
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..n {
        for r in 0..=c {
            pi.push(r);
            pj.push(c);
            pv.push(b[(r, c)]);
        }
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    // p <= hi, then -p <= -lo.
    let rows: Vec<usize> = (0..2 * n).collect();
    let cols: Vec<usize> = (0..n).chain(0..n).collect();
    let vals: Vec<f64> = std::iter::repeat_n(1.0, n)
        .chain(std::iter::repeat_n(-1.0, n))
        .collect();
    let a = CscMatrix::new_from_triplets(2 * n, n, rows, cols, vals);
    let rhs: Vec<f64> = hi.iter().copied().chain(lo.iter().map(|v| -v)).collect();
    let q: Vec<f64> = g.iter().copied().collect();
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 100,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        max_threads: 1,
        ..DefaultSettings::default()
    };
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &rhs, &[NonnegativeConeT(2 * n)], settings).ok()?;
    solver.solve();
    let sol = &solver.solution;
    if !matches!(
        sol.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) {
        return None;
    }
    let step = DVector::from_column_slice(&sol.x);
    // The interior-point solution stops just short of the active bounds:
    // snapping onto them puts vertex optima exactly on the box's corners.
    let snap = |v: f64, l: f64, h: f64| {
        if v - l < SNAP_TOLERANCE {
            l
        } else if h - v < SNAP_TOLERANCE {
            h
        } else {
            v
        }
    };
    step.iter()
        .all(|v| v.is_finite())
        .then(|| step.zip_zip_map(lo, hi, |v, l, h| snap(v.clamp(l, h), l, h)))
}

/// Local minimum of `f` on [-1, 1]^n from `start` (clamped into the box);
/// `None` if `f` is undefined at the start.
pub(crate) fn minimize_on_unit_box(
    f: &ValueGradient,
    start: &DVector<f64>,
    settings: &SqpSettings,
) -> Option<LocalResult> {
    let mut u = clamp_unit(start);
    let (mut value, mut g) = f(&u)?;
    let mut b = model_hessian(f, &u, &g);
    let mut radius = INITIAL_RADIUS;
    let mut qp_solves = 0;
    let mut gap = frank_wolfe_gap(&u, &g);
    let mut converged = gap <= settings.gap_tolerance;
    while !converged && qp_solves < settings.max_iterations && radius >= MIN_RADIUS {
        let lo = u.map(|v| (-1.0 - v).max(-radius));
        let hi = u.map(|v| (1.0 - v).min(radius));
        qp_solves += 1;
        let Some(p) = box_qp(&b, &g, &lo, &hi) else {
            radius *= 0.25;
            continue;
        };
        let predicted = -(g.dot(&p) + 0.5 * (p.transpose() * &b * &p)[(0, 0)]);
        let step = p.amax();
        if predicted.is_nan() || predicted <= 0.0 || step == 0.0 {
            break;
        }
        let candidate = clamp_unit(&(&u + &p));
        let Some((new_value, new_g)) = f(&candidate) else {
            radius = 0.25 * step;
            continue;
        };
        let ratio = (value - new_value) / predicted;
        if ratio > ACCEPT_RATIO && new_value < value {
            u = candidate;
            value = new_value;
            g = new_g;
            b = model_hessian(f, &u, &g);
            gap = frank_wolfe_gap(&u, &g);
            converged = gap <= settings.gap_tolerance;
        }
        if ratio < 0.25 {
            radius = 0.25 * step;
        } else if ratio > 0.75 && step >= 0.99 * radius {
            radius = (2.0 * radius).min(MAX_RADIUS);
        }
    }
    Some(LocalResult {
        u,
        value,
        qp_solves,
        gap,
        converged,
    })
}

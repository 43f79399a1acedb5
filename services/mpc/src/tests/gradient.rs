//! The analytic cost gradient (pixel Jacobians chained through the horizon)
//! against central finite differences of the nonlinear cost.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::scenario::{Q0, desired_px, estimated_b_t_o, model, true_b_t_o};
use crate::cost::{FovBox, StepProblem, flatten, unflatten};
use crate::horizon::Horizon;

#[test]
fn gradient_matches_finite_differences() {
    let model = model();
    let b_t_o = estimated_b_t_o();
    let desired = desired_px();
    let measured = model.features(&Q0, &true_b_t_o()).expect("projects");
    let p0 = model.features(&Q0, &b_t_o).expect("projects");
    let mut rng = StdRng::seed_from_u64(7);
    for (np, nc) in [(5, 1), (4, 2), (3, 3)] {
        let horizon = Horizon::new(np, nc, 0.1).expect("valid");
        // One lost feature: its rows must drop out of both.
        let target_px = (0..model.len())
            .map(|j| {
                (j != 3).then(|| {
                    [
                        desired[j][0] - measured[j][0] + p0[j][0],
                        desired[j][1] - measured[j][1] + p0[j][1],
                    ]
                })
            })
            .collect();
        let problem = StepProblem {
            horizon: &horizon,
            model: &model,
            b_t_o: &b_t_o,
            object_twist: None,
            q_k: Q0,
            target_px,
            q_weight: 1.0,
            w_weight: 10_000.0,
            fov: FovBox {
                u_min_px: 20.0,
                u_max_px: 1004.0,
                v_min_px: 20.0,
                v_max_px: 748.0,
            },
            fov_penalty: 1e6,
        };
        let x: Vec<_> = (0..nc)
            .map(|_| Q0.map(|v| v + rng.random_range(-0.02..0.02)))
            .collect();
        let lin = problem.linearise(&x).expect("projects");
        let x0 = flatten(&x);
        let h = 1e-6;
        let mut worst = 0.0_f64;
        for k in 0..x0.len() {
            let mut xp = x0.clone();
            let mut xm = x0.clone();
            xp[k] += h;
            xm[k] -= h;
            let cost = |x| problem.evaluate(&unflatten(x)).expect("projects").cost;
            let (cp, cm) = (cost(&xp), cost(&xm));
            let fd = (cp - cm) / (2.0 * h);
            let err = (fd - lin.gradient[k]).abs() / (1.0 + fd.abs().max(lin.gradient[k].abs()));
            worst = worst.max(err);
        }
        println!("np {np} nc {nc}: worst relative gradient error {worst:.2e}");
        assert!(worst < 1e-5, "gradient mismatch {worst}");
        // The Gauss-Newton Hessian is symmetric positive definite (W > 0).
        let sym = (&lin.hessian - lin.hessian.transpose()).amax();
        assert!(sym <= 1e-9 * lin.hessian.amax(), "asymmetric {sym}");
        assert!(
            lin.hessian.clone().cholesky().is_some(),
            "not positive definite"
        );
    }
}

//! The shortcuts of the fast step against the plain computations they
//! replace: one-pass kinematics against the camera model's chain, and the
//! QP on a working set of FOV rows against the QP with every row.

use super::scenario::{Q0, QD, desired_px, estimated_b_t_o, model, qd_max, true_b_t_o};
use crate::cost::{FovBox, StepProblem};
use crate::elastic::{self, NEAR_PX, Seed};
use crate::horizon::Horizon;
use crate::qp::{self, HardBounds};

#[test]
fn jacobians_match_the_camera_model() {
    let m = model();
    let b_t_o = estimated_b_t_o();
    for q in [Q0, QD, Q0.map(|v| v + 0.1)] {
        let ours = m.features_and_jacobians(&q, &b_t_o).expect("projects");
        let theirs = m
            .camera
            .pixel_jacobians(&m.arm, &q, &m.e_t_c, &b_t_o, &m.object_points_m);
        for ((uv, jac), t) in ours.uv_px.iter().zip(&ours.d_uv_dq).zip(theirs) {
            let (tuv, tjac) = t.expect("projects");
            assert!((uv[0] - tuv[0]).abs() + (uv[1] - tuv[1]).abs() < 1e-9);
            let err = (jac - tjac).amax();
            assert!(err <= 1e-9 * (1.0 + tjac.amax()), "{jac} vs {tjac}");
        }
    }
}

/// Starts whose features sit near or beyond a wide FOV margin, pulled
/// toward the goal view: FOV rows bind, some only after the first solve.
#[test]
fn working_set_qp_matches_the_full_qp() {
    let m = model();
    let b_t_o = true_b_t_o();
    let desired = desired_px();
    let lim = *m.arm.limits();
    let mut binding_cases = 0;
    for (np, nc) in [(10, 1), (5, 1), (4, 2)] {
        let horizon = Horizon::new(np, nc, 0.1).expect("valid");
        for (offset, margin) in [(0.0, 20.0), (-0.19, 150.0), (-0.1, 250.0), (0.15, 200.0)] {
            let mut q_k = Q0;
            q_k[0] += offset;
            let problem = StepProblem {
                horizon: &horizon,
                model: &m,
                b_t_o: &b_t_o,
                object_twist: None,
                q_k,
                target_px: desired.iter().map(|p| Some(*p)).collect(),
                q_weight: 1.0,
                w_weight: 10_000.0,
                fov: FovBox {
                    u_min_px: margin,
                    u_max_px: 1024.0 - margin,
                    v_min_px: margin,
                    v_max_px: 768.0 - margin,
                },
                fov_penalty: 1e6,
            };
            let bounds = HardBounds {
                q_lo_rad: lim.q_min_rad,
                q_hi_rad: lim.q_max_rad,
                qd_max_rad_s: qd_max(0.5),
            };
            let x = vec![q_k; nc];
            let lin = problem.linearise(&x).expect("projects");
            let full = qp::solve_all_rows(&problem, &lin, &bounds).expect("solves");
            let mut seed = Seed::default();
            let fast = qp::solve(&problem, &lin, &bounds, &mut seed).expect("solves");
            let err = (&fast - &full).amax();
            println!(
                "np {np} nc {nc} offset {offset} margin {margin}: |d| {:.2e}, |d - d_full| {err:.2e}",
                full.amax()
            );
            assert!(err <= 1e-6 * (1.0 + full.amax()), "{fast} vs {full}");
            // Count the cases where a row the first working set lacked binds.
            let rows = elastic::candidates(&problem, &lin, &bounds);
            binding_cases += usize::from(
                rows.iter()
                    .any(|r| r.rhs >= NEAR_PX && r.lhs(&horizon, full.as_slice()) - r.rhs > -1e-3),
            );
        }
    }
    println!("{binding_cases} cases needed rows beyond the first working set");
    assert!(binding_cases > 0, "no case exercised the re-solve");
}

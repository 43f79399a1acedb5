//! The DCC box (eq. 6.62) as extra bounds, and what bad input gets.

use common::config::MpcConfig;

use super::scenario::{Q0, desired_px, model, qd_max, true_b_t_o};
use crate::{JointBox, MpcController, MpcError, StepInputs};

fn controller() -> MpcController {
    MpcController::new(&MpcConfig::default(), model(), qd_max(0.5)).expect("valid")
}

#[test]
fn extra_box_bounds_every_predicted_step() {
    let mut ctrl = controller();
    let measured: Vec<_> = model()
        .features(&Q0, &true_b_t_o())
        .expect("projects")
        .into_iter()
        .map(Some)
        .collect();
    let desired = desired_px();
    let half = 0.01;
    let dcc = JointBox {
        q_min_rad: Q0.map(|v| v - half),
        q_max_rad: Q0.map(|v| v + half),
    };
    let out = ctrl
        .step(&StepInputs {
            q_rad: Q0,
            measured_px: &measured,
            desired_px: &desired,
            b_t_o: &true_b_t_o(),
            extra_bounds: Some(&dcc),
            object_twist: None,
            velocity_scale: 1.0,
            deadline_passed: Some(&|| true),
        })
        .expect("step");
    for q in &out.predicted_q_rad {
        for r in 0..6 {
            assert!((q[r] - Q0[r]).abs() <= half + 1e-7, "joint {r}: {q:?}");
        }
    }
    assert!(out.active.extra_bounds, "{:?}", out.active);
    assert_eq!(
        out.iterations, 1,
        "the deadline stops after one SQP iteration"
    );
}

#[test]
fn rejects_bad_input() {
    let mut ctrl = controller();
    let desired = desired_px();
    let measured: Vec<_> = desired.iter().map(|p| Some(*p)).collect();
    let b_t_o = true_b_t_o();
    let base = StepInputs {
        q_rad: Q0,
        measured_px: &measured,
        desired_px: &desired,
        b_t_o: &b_t_o,
        extra_bounds: None,
        object_twist: None,
        velocity_scale: 1.0,
        deadline_passed: None,
    };
    let short = &measured[..3];
    let e = ctrl.step(&StepInputs {
        measured_px: short,
        ..base
    });
    assert!(
        matches!(e, Err(MpcError::DimensionMismatch { .. })),
        "{e:?}"
    );
    let mut q = Q0;
    q[2] = f64::NAN;
    let e = ctrl.step(&StepInputs { q_rad: q, ..base });
    assert_eq!(e.err(), Some(MpcError::NonFinite("q_rad")));
    let mut q = Q0;
    q[1] = -0.5;
    let e = ctrl.step(&StepInputs { q_rad: q, ..base });
    assert_eq!(e.err(), Some(MpcError::StartOutsideBounds { joint: 1 }));
    let none = vec![None; measured.len()];
    let e = ctrl.step(&StepInputs {
        measured_px: &none,
        ..base
    });
    assert_eq!(e.err(), Some(MpcError::NoFeatures));
    let cfg = MpcConfig {
        horizon_nc: 3,
        horizon_np: 2,
        ..MpcConfig::default()
    };
    assert!(MpcController::new(&cfg, model(), qd_max(0.5)).is_err());
}

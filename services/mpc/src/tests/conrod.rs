//! The conrod experiment of 6.9 on the kinematic plant (model = truth but
//! for the object pose): the thesis-pure mode (rough pose + image-offset
//! correction) stalls at a spurious equilibrium; refreshing the model's bTo
//! (here: with the true pose, as a perfect observer would) converges.

use common::config::MpcConfig;
use common::geometry::{ry, rz, txyz};
use common::robot::JointVector;
use nalgebra::Isometry3;

use super::scenario::{Scene, model, run_scene};

const Q_START: JointVector = [1.603, 1.337, -2.604, 0.016, -1.765, 0.499];
const Q_GOAL: JointVector = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];

fn true_b_t_o() -> Isometry3<f64> {
    txyz(0.13, 0.46, 0.17) * rz(135_f64.to_radians()) * ry(10_f64.to_radians())
}

fn rough_b_t_o() -> Isometry3<f64> {
    txyz(0.10, 0.40, 0.15) * rz(90_f64.to_radians())
}

fn scene() -> Scene {
    Scene {
        true_b_t_o: true_b_t_o(),
        desired_px: model().features(&Q_GOAL, &true_b_t_o()).expect("goal view"),
    }
}

/// 6.9.1 tuning at 5 % velocity; 60 s of control steps.
const STEPS: usize = 600;

#[test]
fn conrod_refreshed_mode_converges() {
    let r = run_scene(
        &scene(),
        &MpcConfig::default(),
        0.05,
        Q_START,
        &true_b_t_o(),
        STEPS,
        0.5,
    );
    let last = *r.rms_px.last().expect("steps");
    println!(
        "conrod refreshed: {} steps, first {:.1} px, final {last:.3} px",
        r.steps, r.rms_px[0]
    );
    assert!(last < 0.5, "refreshed mode did not converge: {last} px");
    let q_err = (0..6)
        .map(|j| (r.q_final[j] - Q_GOAL[j]).abs())
        .fold(0.0, f64::max);
    // 0.5 px leaves the joints about 0.02 rad from the goal here.
    assert!(q_err < 0.05, "joints {q_err} rad from the goal");
}

#[test]
fn conrod_thesis_pure_mode_stalls_above_1_px() {
    let r = run_scene(
        &scene(),
        &MpcConfig::default(),
        0.05,
        Q_START,
        &rough_b_t_o(),
        STEPS,
        0.5,
    );
    let tail = &r.rms_px[r.rms_px.len() - 50..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::MAX, 0.0_f64), |(a, b), v| (a.min(*v), b.max(*v)));
    let q_err = (0..6)
        .map(|j| (r.q_final[j] - Q_GOAL[j]).abs())
        .fold(0.0, f64::max);
    println!(
        "conrod thesis-pure: first {:.1} px, last 50 steps in [{lo:.2}, {hi:.2}] px, joints {q_err:.3} rad from the goal, q_final {:?}",
        r.rms_px[0], r.q_final
    );
    // The stall: well above 1 px and no longer improving.
    assert!(lo > 1.0, "pure mode reached {lo} px: no stall");
    assert!(
        hi - lo < 0.05 * lo,
        "pure mode still moving: [{lo}, {hi}] px"
    );
}

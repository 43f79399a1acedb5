//! Closed loop on the kinematic plant, 6.5 setting.

use super::scenario::{Q0, config_6_5, estimated_b_t_o, model, run, true_b_t_o};
use common::config::MpcConfig;

fn summary(name: &str, r: &super::scenario::Run) {
    let last = r.rms_px.last().copied().unwrap_or(f64::NAN);
    println!(
        "{name}: {} steps, first {:.1} px, final {last:.3} px, slack steps {}, q_final {:?}",
        r.steps, r.rms_px[0], r.slack_steps, r.q_final
    );
    let marks: Vec<String> = (1..=10)
        .map(|k| {
            let i = (k * r.steps / 10).saturating_sub(1);
            format!("{}:{:.2}", i + 1, r.rms_px[i])
        })
        .collect();
    println!("  rms by step: {}", marks.join(" "));
}

fn converged(r: &super::scenario::Run) -> bool {
    r.rms_px.last().is_some_and(|v| *v < 1.0)
}

#[test]
fn converges_with_refreshed_pose_dt_0_1_at_5_percent_velocity() {
    let r = run(&config_6_5(0.1), 0.05, Q0, &true_b_t_o(), 600, 0.5);
    summary("6.5 tuning, refreshed, dt 0.1, scale 0.05", &r);
    assert!(converged(&r), "did not converge");
}

#[test]
fn converges_with_refreshed_pose_dt_0_1_at_50_percent_velocity() {
    let r = run(&config_6_5(0.1), 0.5, Q0, &true_b_t_o(), 600, 0.5);
    summary("6.5 tuning, refreshed, dt 0.1, scale 0.5", &r);
    assert!(converged(&r), "did not converge");
}

/// 6.5 exactly as printed (dt = 10 ms): W weighs velocities, so per step
/// the effort term is w/dt^2 |dq|^2 and the slow directions crawl.
#[test]
fn converges_slowly_with_refreshed_pose_dt_0_01() {
    let r = run(&config_6_5(0.01), 0.05, Q0, &true_b_t_o(), 4000, 0.5);
    summary("6.5 tuning, refreshed, dt 0.01, scale 0.05", &r);
    assert!(
        r.rms_px.last().is_some_and(|v| *v < 1.5),
        "did not approach the goal"
    );
}

#[test]
fn converges_with_thesis_6_9_1_tuning() {
    let cfg = MpcConfig::default();
    let r = run(&cfg, 0.05, Q0, &true_b_t_o(), 400, 0.5);
    summary("refreshed, defaults (Np 10, dt 0.1, W 1e4), scale 0.05", &r);
    assert!(
        r.rms_px.last().is_some_and(|v| *v < 1.0),
        "did not converge"
    );
}

#[test]
fn thesis_pure_mode_reports_its_stall() {
    let r = run(&config_6_5(0.1), 0.5, Q0, &estimated_b_t_o(), 600, 0.5);
    summary(
        "pure (rough pose + offset), 6.5 tuning, dt 0.1, scale 0.5",
        &r,
    );
    let tail = &r.rms_px[r.rms_px.len().saturating_sub(50)..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::MAX, 0.0_f64), |(a, b), v| (a.min(*v), b.max(*v)));
    println!("pure mode: last 50 steps RMS in [{lo:.2}, {hi:.2}] px");
    // Must not diverge: it ends much closer than it started.
    assert!(hi < 0.5 * r.rms_px[0], "pure mode diverged");
}

/// Start with the object near the image border (beyond the FOV margin):
/// the linearisation far along the horizon is poor, the QP must stay
/// feasible (elastic FOV) and the loop must still succeed.
#[test]
fn stays_feasible_with_features_near_the_border() {
    let m = model();
    let b_t_o = true_b_t_o();
    let w = f64::from(m.camera.width_px);
    let h = f64::from(m.camera.height_px);
    let border = |q: &[f64; 6]| {
        m.features(q, &b_t_o).map(|p| {
            p.iter()
                .map(|[u, v]| u.min(w - u).min(*v).min(h - v))
                .fold(f64::MAX, f64::min)
        })
    };
    let mut start = None;
    'search: for joint in [0, 4, 3] {
        for k in 1..400 {
            for sign in [1.0, -1.0] {
                let mut q = Q0;
                q[joint] += sign * 0.002 * f64::from(k);
                if let Some(d) = border(&q)
                    && (3.0..10.0).contains(&d)
                {
                    start = Some(q);
                    break 'search;
                }
            }
        }
    }
    let start = start.expect("a start near the border");
    println!(
        "border start {start:?}, {:.1} px from the border",
        border(&start).unwrap_or(0.0)
    );
    // A 150 px margin puts the start ~140 px inside the forbidden band (a
    // hard FOV row would make the first QPs infeasible); the goal view itself
    // touches the band, so the loop ends at the constrained optimum.
    let cfg = MpcConfig {
        fov_margin_px: 150.0,
        ..MpcConfig::default()
    };
    let r = run(&cfg, 0.05, start, &b_t_o, 300, 0.5);
    summary("border start, defaults + 150 px margin, scale 0.05", &r);
    assert!(
        r.slack_steps > 0,
        "the start violates the margin: slack expected"
    );
    let last = r.rms_px.last().copied().unwrap_or(f64::NAN);
    assert!(r.slack_steps < 30, "did not recover into the margin");
    assert!(last < 0.2 * r.rms_px[0], "no progress from the border");
}

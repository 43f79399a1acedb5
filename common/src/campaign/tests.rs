use super::*;
use crate::geometry::pose_from_spec;
use nalgebra::{Translation3, UnitQuaternion, Vector3};

#[test]
fn the_same_seed_gives_the_same_perturbation_and_others_differ() {
    let a = Perturbation::sample("thesis-6.7.4", run_seed(1, 0)).expect("known");
    let b = Perturbation::sample("thesis-6.7.4", run_seed(1, 0)).expect("known");
    let c = Perturbation::sample("thesis-6.7.4", run_seed(1, 1)).expect("known");
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!(Perturbation::sample("none", 5), Ok(Perturbation::NONE));
    let e = Perturbation::sample("thesis", 1).expect_err("unknown");
    assert!(e.contains("thesis-6.7.4, none"), "{e}");
}

#[test]
fn thesis_perturbations_have_the_thesis_spread() {
    let n = 4000;
    let samples: Vec<_> = (0..n)
        .map(|i| Perturbation::sample("thesis-6.7.4", run_seed(7, i)).expect("known"))
        .collect();
    let sd = |f: &dyn Fn(&Perturbation) -> f64| {
        let mean = samples.iter().map(f).sum::<f64>() / n as f64;
        (samples.iter().map(|p| (f(p) - mean).powi(2)).sum::<f64>() / n as f64).sqrt()
    };
    let want = [
        0.025 / 3.0,
        0.025 / 3.0,
        0.05 / 3.0,
        20.0 / 3.0,
        20.0 / 3.0,
        10.0 / 3.0,
    ];
    let got = [
        sd(&|p| p.dxyz_m[0]),
        sd(&|p| p.dxyz_m[1]),
        sd(&|p| p.dxyz_m[2]),
        sd(&|p| p.dzyx_deg[0]),
        sd(&|p| p.dzyx_deg[1]),
        sd(&|p| p.dzyx_deg[2]),
    ];
    for (g, w) in got.iter().zip(want) {
        assert!((g / w - 1.0).abs() < 0.06, "sd {got:?} vs {want:?}");
    }
}

#[test]
fn a_perturbation_is_applied_in_the_frame_of_the_pose() {
    let pose = PoseSpec {
        xyz_m: [0.13, 0.46, 0.17],
        rot_deg: "Rz(135) Rx(10)".into(),
    };
    let p = Perturbation {
        dxyz_m: [0.01, -0.02, 0.03],
        dzyx_deg: [5.0, -4.0, 3.0],
    };
    let out = p.apply(&pose).expect("valid");
    let got = pose_from_spec(out.xyz_m, &out.rot_deg).expect("valid");
    let base = pose_from_spec(pose.xyz_m, &pose.rot_deg).expect("valid");
    let d = Translation3::from(Vector3::from(p.dxyz_m))
        * UnitQuaternion::from_euler_angles(0.0, 0.0, 5f64.to_radians())
        * UnitQuaternion::from_euler_angles(0.0, (-4f64).to_radians(), 0.0)
        * UnitQuaternion::from_euler_angles(3f64.to_radians(), 0.0, 0.0);
    let want = base * d;
    assert!((got.translation.vector - want.translation.vector).norm() < 1e-12);
    assert!(got.rotation.angle_to(&want.rotation) < 1e-12);
    assert_eq!(
        Perturbation::NONE.apply(&pose).map(|q| q.xyz_m),
        Ok(pose.xyz_m)
    );
}

fn run(index: usize, outcome: Outcome, time_s: Option<f64>, collision: bool) -> CampaignRun {
    CampaignRun {
        index,
        seed: index as u64,
        perturbation: Perturbation::NONE,
        run_dir: format!("run-{index:02}"),
        exit_code: Some(0),
        outcome,
        converged: outcome == Outcome::Converged,
        reason: "why".into(),
        time_to_converge_s: time_s,
        final_rms_px: Some(0.4),
        min_true_clearance_m: Some(if collision { 0.0 } else { 0.05 }),
        collision,
        limits_respected: true,
        fov_exits: 0,
        time_optimal_bound_s: Some(4.0),
        convergence_ratio: time_s.map(|t| t / 5.0),
        commands_rejected: 0,
        pipeline_latency_p99_ms: Some(1.5),
        faults: None,
        process_restarts: 0,
    }
}

#[test]
fn totals_count_outcomes_and_pass_only_without_failures_collisions_or_violations() {
    let mut runs: Vec<_> = (1..=10)
        .map(|i| run(i, Outcome::Converged, Some(i as f64), false))
        .collect();
    runs.push(run(11, Outcome::Stopped, None, false));
    runs.push(run(12, Outcome::TeachFailed, None, false));
    let t = totals(&runs);
    assert_eq!(
        (t.runs, t.converged, t.stopped_with_reason, t.teach_failures),
        (12, 10, 2, 1)
    );
    let times = t.time_to_converge_s.expect("converged runs");
    assert_eq!((times.p50, times.p90, times.max), (5.0, 9.0, 10.0));
    assert!(t.passed);
    runs.push(run(13, Outcome::Converged, Some(3.0), true));
    assert!(!totals(&runs).passed);
    runs.pop();
    runs.push(run(13, Outcome::Failed, None, false));
    assert!(!totals(&runs).passed);
    assert!(!totals(&[]).passed);
}

#[test]
fn the_table_has_the_totals_and_a_row_per_run() {
    let runs = vec![
        run(1, Outcome::Converged, Some(6.5), false),
        run(2, Outcome::Stopped, None, false),
    ];
    let c = Campaign {
        scenario: "conrod".into(),
        perturbation: "thesis-6.7.4".into(),
        seed: 1,
        run_options: vec!["--replace".into(), "mpc=ibvs".into()],
        faults: "none".into(),
        interrupted: false,
        totals: totals(&runs),
        runs,
    };
    let md = markdown(&c);
    assert!(md.contains("| 2 | 1 | 1 | 0 | 0 | 0 | 0 | 0 | 0 |"), "{md}");
    assert!(md.contains("| 1 | 1 | 0.0, 0.0, 0.0 |"), "{md}");
    assert!(md.contains("`--replace mpc=ibvs`"));
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        2 + 1 + 2
    );
}

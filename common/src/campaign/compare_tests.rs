//! The comparison's aggregation and tables on synthetic runs.

use super::*;
use crate::campaign::{Campaign, Perturbation, totals};

fn controller(name: &str) -> Controller {
    Controller {
        name: name.into(),
        binary: name.into(),
    }
}

/// Run `index` of `name`: converged in `time_s` when given, else stopped.
fn compared(name: &str, index: usize, time_s: Option<f64>) -> ComparedRun {
    let outcome = if time_s.is_some() {
        Outcome::Converged
    } else {
        Outcome::Stopped
    };
    ComparedRun {
        controller: name.into(),
        run: CampaignRun {
            index,
            seed: 100 + index as u64,
            perturbation: Perturbation {
                dxyz_m: [0.001 * index as f64, 0.0, 0.0],
                dzyx_deg: [0.0; 3],
            },
            run_dir: format!("{name}/run-{index:02}"),
            exit_code: Some(if time_s.is_some() { 0 } else { 1 }),
            outcome,
            converged: time_s.is_some(),
            reason: if time_s.is_some() {
                "converged".into()
            } else {
                "stopped: features lost | hold".into()
            },
            time_to_converge_s: time_s,
            final_rms_px: Some(0.4),
            min_true_clearance_m: Some(0.01 * index as f64),
            collision: false,
            limits_respected: true,
            fov_exits: 1,
            time_optimal_bound_s: Some(4.0),
            convergence_ratio: time_s.map(|t| t / 5.0),
            commands_rejected: 2,
            pipeline_latency_p99_ms: Some(index as f64),
            faults: None,
            process_restarts: 0,
        },
        joint_path_length_rad: Some(index as f64),
        camera_path_length_m: Some(0.1 * index as f64),
        max_joint_limit_ratio: Some(0.1 * index as f64),
        max_velocity_limit_ratio: Some(0.5),
    }
}

fn comparison(controllers: &[&str], runs: Vec<ComparedRun>) -> Comparison {
    let controllers: Vec<Controller> = controllers.iter().map(|n| controller(n)).collect();
    let plain: Vec<CampaignRun> = runs.iter().map(|r| r.run.clone()).collect();
    Comparison {
        scenario: "conrod".into(),
        perturbation: "thesis-6.7.4".into(),
        seed: 1,
        run_options: vec!["--pipeline".into(), "config/pipeline.toml".into()],
        faults: "none".into(),
        comparison: controller_rows(&controllers, &runs),
        controllers,
        worlds: 10,
        interrupted: false,
        totals: totals(&plain),
        runs,
    }
}

#[test]
fn a_row_has_the_success_rate_and_the_converged_runs_percentiles() {
    // mpc converges in 1..=10 s on worlds 1..=10; ibvs on the odd ones only.
    let mut runs = Vec::new();
    for i in 1..=10 {
        runs.push(compared("mpc", i, Some(i as f64)));
        runs.push(compared("ibvs", i, (i % 2 == 1).then_some(i as f64)));
    }
    let c = comparison(&["mpc", "ibvs"], runs);
    let [mpc, ibvs] = c.comparison.as_slice() else {
        panic!("{:?}", c.comparison)
    };
    assert_eq!(
        (mpc.runs, mpc.converged, mpc.success_rate),
        (10, 10, Some(1.0))
    );
    let t = mpc.time_to_converge_s.expect("converged runs");
    assert_eq!((t.p50, t.p90, t.max), (5.0, 9.0, 10.0));
    assert_eq!(mpc.joint_path_length_rad, Some(5.0));
    assert_eq!(
        (ibvs.runs, ibvs.converged, ibvs.success_rate),
        (10, 5, Some(0.5))
    );
    // Converged: 1, 3, 5, 7, 9 s; nearest rank p50 = 3rd, p90 = 5th.
    let t = ibvs.time_to_converge_s.expect("converged runs");
    assert_eq!((t.p50, t.p90, t.max), (5.0, 9.0, 9.0));
    // Paths over the converged runs only; clearance, latency, limits over all.
    assert_eq!(ibvs.joint_path_length_rad, Some(5.0));
    assert_eq!(ibvs.min_true_clearance_m, Some(0.01));
    assert_eq!(ibvs.pipeline_latency_p99_ms, Some(10.0));
    assert_eq!(ibvs.max_joint_limit_ratio, Some(1.0));
    assert_eq!((ibvs.fov_exits, ibvs.commands_rejected), (10, 20));
    assert_eq!((ibvs.collisions, ibvs.limit_violations), (0, 0));
    let md = table(&c.comparison);
    assert!(
        md.contains("| mpc | 10 | 10/10 (100 %) | 5.00 | 9.00 | 5.000 | 0.500 | 10.0 | 10 | 0 | 1.00 | 10.00 | 0 | 20 |"),
        "{md}"
    );
    assert!(
        md.contains("| ibvs | 10 | 5/10 (50 %) | 5.00 | 9.00 |"),
        "{md}"
    );
}

#[test]
fn collisions_and_limit_hits_are_counted_per_controller() {
    let mut hit = compared("pbvs", 1, Some(3.0));
    hit.run.collision = true;
    hit.run.min_true_clearance_m = Some(0.0);
    let mut out = compared("pbvs", 2, None);
    out.run.limits_respected = false;
    out.max_joint_limit_ratio = Some(1.04);
    let c = comparison(
        &["mpc", "pbvs"],
        vec![compared("mpc", 1, Some(2.0)), hit, out],
    );
    let pbvs = &c.comparison[1];
    assert_eq!((pbvs.collisions, pbvs.limit_violations), (1, 1));
    assert_eq!(pbvs.max_joint_limit_ratio, Some(1.04));
    assert_eq!(pbvs.min_true_clearance_m, Some(0.0));
    assert!(!c.totals.passed);
}

#[test]
fn missing_values_are_a_dash() {
    // ibvs never converged and one mpc run had no record at all.
    let mut bare = compared("mpc", 2, None);
    bare.run.outcome = Outcome::Failed;
    bare.run.min_true_clearance_m = None;
    bare.run.pipeline_latency_p99_ms = None;
    bare.joint_path_length_rad = None;
    bare.max_joint_limit_ratio = None;
    let only = comparison(&["mpc"], vec![bare]);
    assert_eq!(
        table(&only.comparison).lines().nth(2),
        Some("| mpc | 1 | 0/1 (0 %) | - | - | - | - | - | 1 | 0 | - | - | 0 | 2 |")
    );
    let c = comparison(
        &["mpc", "ibvs", "vs25d"],
        vec![compared("mpc", 1, Some(4.0)), compared("ibvs", 1, None)],
    );
    let md = table(&c.comparison);
    assert!(
        md.contains("| ibvs | 1 | 0/1 (0 %) | - | - | - | - | 10.0 |"),
        "{md}"
    );
    // A controller without runs (interrupted before its first) is all dashes.
    assert!(
        md.contains("| vs25d | 0 | - | - | - | - | - | - | 0 | 0 | - | - | 0 | 0 |"),
        "{md}"
    );
    assert_eq!(md.lines().filter(|l| l.starts_with("| ")).count(), 1 + 3);
}

#[test]
fn the_runs_table_puts_each_world_on_one_row() {
    let c = comparison(
        &["mpc", "ibvs"],
        vec![
            compared("mpc", 1, Some(4.0)),
            compared("ibvs", 1, None),
            compared("mpc", 2, Some(5.5)),
        ],
    );
    let md = markdown(&c);
    assert!(
        md.starts_with("# Controller comparison: conrod x 10 worlds"),
        "{md}"
    );
    assert!(md.contains("mpc (`--replace mpc=mpc`), ibvs"), "{md}");
    assert!(
        md.contains("| # | seed | dxyz (mm) | dzyx (deg) | mpc | ibvs |"),
        "{md}"
    );
    assert!(
        md.contains("| 1 | 101 | 1.0, 0.0, 0.0 | 0.0, 0.0, 0.0 | converged 4.00 s | stopped |"),
        "{md}"
    );
    assert!(md.contains("| 2 | 102 | 2.0, 0.0, 0.0 | 0.0, 0.0, 0.0 | converged 5.50 s | - |"));
    assert!(
        md.contains("- ibvs run 1 (ibvs/run-01): stopped: features lost / hold"),
        "{md}"
    );
}

#[test]
fn campaign_json_of_a_comparison_carries_the_controllers_and_reads_as_a_campaign() {
    let c = comparison(
        &["mpc", "ibvs"],
        vec![compared("mpc", 1, Some(4.0)), compared("ibvs", 1, None)],
    );
    let json = serde_json::to_string_pretty(&c).expect("encodes");
    let back: Comparison = serde_json::from_str(&json).expect("decodes");
    assert_eq!(back, c);
    let value: serde_json::Value = serde_json::from_str(&json).expect("json");
    assert_eq!(value["runs"][1]["controller"], "ibvs");
    assert_eq!(value["runs"][1]["run_dir"], "ibvs/run-01");
    let plain: Campaign = serde_json::from_str(&json).expect("a campaign too");
    assert_eq!(plain.runs[0], c.runs[0].run);
    assert_eq!(plain.totals, c.totals);
}

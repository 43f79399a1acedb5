//! `planner bounds`: the closed-loop goal's bounds under the thesis's 6.7.4
//! pose spread, against goals found by servoing on the model (Figs.
//! 6.11-6.13).

use std::path::PathBuf;

use common::campaign::Perturbation;
use common::cli::fatal;
use common::config::Scenario;
use nalgebra::Vector6;
use planner::bounds::{ClosedLoopGoal, NonlinearOptions, PoseDelta, PoseDeviation};
use planner::model_side::ModelSide;
use planner::virtual_ibvs::{
    IbvsEnd, IbvsScene, VirtualIbvsOptions, features_px, joint_distance_rad, simulate,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use report::joint_bounds::{JointBounds, write_joint_bounds};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Draw {
    Gaussian,
    Uniform,
}

#[derive(Debug, clap::Args)]
pub struct BoundsArgs {
    /// Scenario file (TOML, see config/conrod.toml).
    #[arg(long, default_value = "config/conrod.toml", env = "CAVS_SCENARIO")]
    scenario: PathBuf,
    /// Perturbed object poses drawn (thesis 6.7.4 spread, seeded).
    #[arg(long, default_value_t = 100)]
    samples: usize,
    /// Seed of the first draw (draw i uses the campaign's seed rule).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Draw the perturbations from the Gaussian spread (`gaussian`, as the
    /// campaigns do) or uniformly in the bounded box (`uniform`: reaches its
    /// corners, where the linear bounds are weakest).
    #[arg(long, value_enum, default_value_t = Draw::Gaussian)]
    draw: Draw,
    /// Bounds for this many sigmas of the spread (3: the thesis's box).
    #[arg(long, default_value_t = 3.0)]
    k_sigma: f64,
    /// Directory for `goal_bounds.png`/`.svg`; none if absent.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// A servoed configuration this close to an IK solution converges to it, rad.
const SAME_BRANCH_RAD: f64 = 0.01;

pub fn bounds(args: &BoundsArgs) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("planner", e) };
    if !(args.k_sigma.is_finite() && args.k_sigma > 0.0) {
        fail(&format!(
            "--k-sigma {}: expected a positive number",
            args.k_sigma
        ));
    }
    let file = args.scenario.display().to_string();
    let s = Scenario::load_or_exit(&args.scenario);
    let m = ModelSide::from_scenario(&s).unwrap_or_else(|e| fail(&format!("{file}: {e}")));
    let (arm, e_t_c, b_t_o, o_t_c) = (&m.arm, m.e_t_c, m.b_t_o, m.o_t_c_desired);
    let scene_at = |b_t_o: &nalgebra::Isometry3<f64>| IbvsScene {
        arm: arm.clone(),
        camera: m.camera,
        e_t_c,
        points_b_m: m.points_in_base_m(b_t_o),
    };
    // Servoing converges to the view, not to a point: tight, then snapped to
    // the exact IK solution of its branch (the configuration it tends to).
    let options = VirtualIbvsOptions {
        tolerance_px: 0.01,
        max_steps: 6000,
        ..VirtualIbvsOptions::default()
    };
    // The nominal goal: where servoing on the model from the start ends.
    let nominal = scene_at(&b_t_o);
    let q_start = m.q_start_rad;
    let ik_goal = m
        .nearest_goal(&b_t_o, &o_t_c, &q_start)
        .unwrap_or_else(|| fail(&format!("{file}: the taught view is out of reach")));
    let desired_px = features_px(&nominal, &ik_goal).unwrap_or_else(|e| fail(&e));
    let servoed = |b_t_o: &nalgebra::Isometry3<f64>| {
        let q = simulate(&scene_at(b_t_o), &q_start, &desired_px, &options)
            .ok()
            .filter(|t| t.end == IbvsEnd::Converged)
            .and_then(|t| t.q_rad.last().copied())?;
        m.nearest_goal(b_t_o, &o_t_c, &q)
            .filter(|exact| joint_distance_rad(exact, &q) < SAME_BRANCH_RAD)
    };
    let q_goal = servoed(&b_t_o)
        .unwrap_or_else(|| fail(&"servoing on the model does not converge to the taught view"));
    let goal = ClosedLoopGoal::new(arm.clone(), b_t_o, o_t_c, e_t_c, q_goal)
        .unwrap_or_else(|e| fail(&format!("closed-loop goal: {e}")));
    let delta = PoseDelta::thesis_6_7_4()
        .scaled(args.k_sigma / 3.0)
        .unwrap_or_else(|e| fail(&e));
    let linear = goal
        .linear_bounds(&delta)
        .unwrap_or_else(|e| fail(&format!("linear bounds: {e}")));
    let nonlinear = goal
        .nonlinear_bounds(&delta, &NonlinearOptions::default())
        .unwrap_or_else(|e| fail(&format!("nonlinear bounds: {e}")));
    let (mut goals, mut failed, mut beyond) = (Vec::new(), 0, 0);
    for i in 0..args.samples {
        let seed = common::campaign::run_seed(args.seed, i + 1);
        let d = match args.draw {
            Draw::Gaussian => {
                let p = Perturbation::sample("thesis-6.7.4", seed).unwrap_or_else(|e| fail(&e));
                PoseDeviation::from_perturbation(&p)
            }
            Draw::Uniform => {
                let mut rng = StdRng::seed_from_u64(seed);
                let h = delta.to_vector();
                let v = Vector6::from_fn(|k, _| h[k] * rng.random_range(-1.0..=1.0));
                PoseDeviation::from_vector(&v)
            }
        };
        if !delta.contains(&d) {
            beyond += 1;
            continue;
        }
        match servoed(&(b_t_o * d.to_isometry())) {
            Some(q) => goals.push(q),
            None => failed += 1,
        }
        if (i + 1) % 25 == 0 {
            eprintln!(
                "planner bounds: {} of {} perturbations servoed",
                i + 1,
                args.samples
            );
        }
    }
    let inside = |lo: &[f64; 6], hi: &[f64; 6]| {
        goals
            .iter()
            .filter(|q| (0..6).all(|j| lo[j] <= q[j] && q[j] <= hi[j]))
            .count()
    };
    let (li_lo, li_hi) = (linear.lower_rad(), linear.upper_rad());
    println!(
        "nominal closed-loop goal q = {:?}",
        q_goal.map(|v| (v * 1e4).round() / 1e4)
    );
    println!("joint  linear bounds (rad)      nonlinear bounds (rad)");
    for j in 0..6 {
        println!(
            "q{}     [{:7.4}, {:7.4}]      [{:7.4}, {:7.4}]",
            j + 1,
            li_lo[j],
            li_hi[j],
            nonlinear.lower_rad[j],
            nonlinear.upper_rad[j]
        );
    }
    println!(
        "{} servoed goals ({} beyond {} sigma skipped, {} did not converge): {} inside the nonlinear bounds, {} inside the linear bounds",
        goals.len(),
        beyond,
        args.k_sigma,
        failed,
        inside(&nonlinear.lower_rad, &nonlinear.upper_rad),
        inside(&li_lo, &li_hi)
    );
    if let Some(dir) = &args.plot {
        let data = JointBounds {
            goals_rad: goals,
            linear_rad: (li_lo, li_hi),
            nonlinear_rad: (nonlinear.lower_rad, nonlinear.upper_rad),
        };
        let title = format!(
            "{}: servoed goals under the 6.7.4 spread and their bounds",
            s.scenario.name
        );
        crate::save_plot(dir, |dir| {
            write_joint_bounds(dir, "goal_bounds", &title, &data)
        });
    }
}

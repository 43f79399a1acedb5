//! Timing of the collision service's work per request: d(q) alone, and a
//! full answer (eq. 6.43 over a 10-step plan plus the bisection when the
//! first step does not pass), near the conrod obstacles; and the truth
//! side's oracle distance the joint server publishes.
//! Run: `cargo bench -p dcc --bench dcc` (target: query median <= 0.5 ms).

use std::hint::black_box;
use std::time::Instant;

use common::config::CollisionConfig;
use common::msg::{CollisionRequest, collision_verdict};
use common::timing::Summary;
use dcc::{CollisionModel, answer};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sim::clearance::TrueClearance;

const QUERIES: usize = 5_000;
/// Between the conrod start and goal configurations (config/conrod.toml):
/// the arm reaches down toward textbook 1.
const Q_START: [f64; 6] = [1.603, 1.337, -2.604, 0.016, -1.765, 0.499];
const Q_GOAL: [f64; 6] = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];

fn report(name: &str, samples_ns: &mut [u64]) {
    println!("{}", Summary::of(samples_ns).bench_line(name, 1e3, "us", 1));
}

fn main() {
    let model = CollisionModel::new(&CollisionConfig::default()).expect("default geometry");
    let mut rng = StdRng::seed_from_u64(3);
    let oracle = TrueClearance::new(&model);
    let mut oracle_ns = Vec::with_capacity(QUERIES);
    let mut distance_ns = Vec::with_capacity(QUERIES);
    let mut answer_ns = Vec::with_capacity(QUERIES);
    let mut verdicts = [0_usize; 3];
    for _ in 0..QUERIES {
        let t: f64 = rng.random_range(0.0..=1.0);
        let mut q = [0.0; 6];
        for j in 0..6 {
            q[j] = Q_START[j] + t * (Q_GOAL[j] - Q_START[j]) + rng.random_range(-0.05..0.05);
        }
        let start = Instant::now();
        black_box(model.distance(black_box(&q)));
        distance_ns.push(start.elapsed().as_nanos() as u64);
        let start = Instant::now();
        black_box(oracle.distance(black_box(&q)));
        oracle_ns.push(start.elapsed().as_nanos() as u64);
        // A 10-step plan at a velocity of up to 0.5 rad/s over dt = 0.1 s.
        let mut request = CollisionRequest {
            q_current_rad: q,
            steps: 10,
            ..CollisionRequest::default()
        };
        let step: Vec<f64> = (0..6).map(|_| rng.random_range(-0.05..0.05)).collect();
        for i in 0..10 {
            for j in 0..6 {
                request.plan_rad[i][j] = q[j] + (i + 1) as f64 * step[j];
            }
        }
        let start = Instant::now();
        let response = answer(&model, black_box(&request));
        answer_ns.push(start.elapsed().as_nanos() as u64);
        verdicts[(response.verdict as usize).min(collision_verdict::COLLISION as usize)] += 1;
    }
    report("d(q)", &mut distance_ns);
    report(
        "true clearance (sim oracle, joint server at 100 Hz)",
        &mut oracle_ns,
    );
    report("request (10-step plan + bisection)", &mut answer_ns);
    println!(
        "verdicts: free {}, bounded {}, collision {}",
        verdicts[0], verdicts[1], verdicts[2]
    );
}

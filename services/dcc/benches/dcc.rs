//! Timing of the collision service's work per request: d(q) alone, and a
//! full answer (eq. 6.43 over a 10-step plan plus the bisection when the
//! first step does not pass), near the conrod obstacles; and the truth
//! side's oracle distance the joint server publishes. Then the cost sweep
//! (issue 10, item 8): d(q) and a request against 5 (the conrod scene), 50
//! and 500 obstacles (random boxes on the table top, each at least 5 cm
//! from the arm along the whole start-goal segment) and plans of 1, 4, 10
//! and 16 (= MAX_PLAN_STEPS) steps, one line per size point.
//! Run: `cargo bench -p dcc --bench dcc` (target: query median <= 0.5 ms).

use std::hint::black_box;
use std::time::Instant;

use common::config::CollisionConfig;
use common::config::PoseSpec;
use common::msg::{CollisionRequest, MAX_PLAN_STEPS, collision_verdict};
use common::timing::Summary;
use dcc::{CollisionModel, answer};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sim::clearance::TrueClearance;

const QUERIES: usize = 5_000;
/// Queries per size point of the sweep.
const SWEEP_QUERIES: usize = 2_000;
/// Obstacle counts of the sweep; the first is the default scene.
const SWEEP_OBSTACLES: [usize; 3] = [5, 50, 500];
/// Plan lengths of the sweep.
const SWEEP_STEPS: [usize; 4] = [1, 4, 10, MAX_PLAN_STEPS];
/// Every added box keeps this distance from the arm at the start, the goal
/// and three configurations between them, m.
const MIN_ADDED_CLEARANCE_M: f64 = 0.05;
/// Between the conrod start and goal configurations (config/conrod.toml):
/// the arm reaches down toward textbook 1.
const Q_START: [f64; 6] = [1.603, 1.337, -2.604, 0.016, -1.765, 0.499];
const Q_GOAL: [f64; 6] = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];

fn report(name: &str, samples_ns: &mut [u64]) {
    println!("{}", Summary::of(samples_ns).bench_line(name, 1e3, "us", 1));
}

/// A configuration near the start-goal segment (+-0.05 rad per joint).
fn random_q(rng: &mut StdRng) -> [f64; 6] {
    let t: f64 = rng.random_range(0.0..=1.0);
    let mut q = [0.0; 6];
    for j in 0..6 {
        q[j] = Q_START[j] + t * (Q_GOAL[j] - Q_START[j]) + rng.random_range(-0.05..0.05);
    }
    q
}

/// A `steps`-step plan from q at a constant velocity of up to 0.5 rad/s
/// per joint over dt = 0.1 s.
fn plan_request(q: [f64; 6], steps: usize, rng: &mut StdRng) -> CollisionRequest {
    let mut request = CollisionRequest {
        q_current_rad: q,
        steps: steps as u32,
        ..CollisionRequest::default()
    };
    let step: Vec<f64> = (0..6).map(|_| rng.random_range(-0.05..0.05)).collect();
    for i in 0..steps {
        for j in 0..6 {
            request.plan_rad[i][j] = q[j] + (i + 1) as f64 * step[j];
        }
    }
    request
}

/// The default scene plus `count` random boxes on the table top (2 to
/// 15 cm wide, 2 to 10 cm high, any yaw), each farther than
/// [`MIN_ADDED_CLEARANCE_M`] from the arm at the start, the goal and three
/// configurations between them (a box is kept only if it alone is that far,
/// so the start stays collision free). Nested: the first boxes of a longer
/// list are those of a shorter one.
fn scene_with_boxes(count: usize) -> CollisionConfig {
    let mut cfg = CollisionConfig::default();
    let template = cfg.obstacles[0].clone();
    let table_top_m = 0.10;
    let mut rng = StdRng::seed_from_u64(11);
    let path: Vec<[f64; 6]> = (0..=4)
        .map(|k| {
            let t = f64::from(k) / 4.0;
            std::array::from_fn(|j| Q_START[j] + t * (Q_GOAL[j] - Q_START[j]))
        })
        .collect();
    let mut added = 0;
    while added < count {
        let mut o = template.clone();
        let h = rng.random_range(0.02..0.10);
        o.name = format!("box_{added}");
        o.size_m = [
            rng.random_range(0.02..0.15),
            rng.random_range(0.02..0.15),
            h,
        ];
        o.pose = PoseSpec {
            xyz_m: [
                rng.random_range(-0.95..0.95),
                rng.random_range(-0.95..0.95),
                table_top_m + 0.5 * h,
            ],
            rot_deg: format!("Rz({:.1})", rng.random_range(0.0..180.0)),
        };
        o.excluded_parts.clear();
        let alone = CollisionConfig {
            obstacles: vec![o.clone()],
            ..CollisionConfig::default()
        };
        let model = CollisionModel::new(&alone).expect("valid box");
        if path
            .iter()
            .all(|q| model.distance(q) > MIN_ADDED_CLEARANCE_M)
        {
            cfg.obstacles.push(o);
            added += 1;
        }
    }
    cfg
}

/// The sweep over obstacle count and plan length.
fn sweep() {
    let base = CollisionConfig::default().obstacles.len();
    for obstacles in SWEEP_OBSTACLES {
        let cfg = scene_with_boxes(obstacles - base);
        let model = CollisionModel::new(&cfg).expect("valid scene");
        println!(
            "{obstacles} obstacles ({} checked pairs): d(q_start) {:.3} m, d(q_goal) {:.3} m",
            model.checked_pairs().len(),
            model.distance(&Q_START),
            model.distance(&Q_GOAL)
        );
        let mut rng = StdRng::seed_from_u64(5);
        let mut samples = Vec::with_capacity(SWEEP_QUERIES);
        for _ in 0..SWEEP_QUERIES {
            let q = random_q(&mut rng);
            let start = Instant::now();
            black_box(model.distance(black_box(&q)));
            samples.push(start.elapsed().as_nanos() as u64);
        }
        report(&format!("d(q), {obstacles:>3} obstacles"), &mut samples);
        for steps in SWEEP_STEPS {
            // The same queries for every plan length.
            let mut rng = StdRng::seed_from_u64(6);
            let mut verdicts = [0_usize; 3];
            let mut certified = 0_u64;
            samples.clear();
            for _ in 0..SWEEP_QUERIES {
                let q = random_q(&mut rng);
                let request = plan_request(q, steps, &mut rng);
                let start = Instant::now();
                let response = answer(&model, black_box(&request));
                samples.push(start.elapsed().as_nanos() as u64);
                verdicts[(response.verdict as usize).min(collision_verdict::COLLISION as usize)] +=
                    1;
                certified += u64::from(response.certified_steps);
            }
            let line = Summary::of(&mut samples).bench_line(
                &format!("request, {obstacles:>3} obstacles, {steps:>2} steps"),
                1e3,
                "us",
                1,
            );
            println!(
                "{line}; free/bounded/collision {}/{}/{}, certified steps mean {:.1}",
                verdicts[0],
                verdicts[1],
                verdicts[2],
                certified as f64 / SWEEP_QUERIES as f64
            );
        }
    }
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
        let q = random_q(&mut rng);
        let start = Instant::now();
        black_box(model.distance(black_box(&q)));
        distance_ns.push(start.elapsed().as_nanos() as u64);
        let start = Instant::now();
        black_box(oracle.distance(black_box(&q)));
        oracle_ns.push(start.elapsed().as_nanos() as u64);
        let request = plan_request(q, 10, &mut rng);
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
    sweep();
}

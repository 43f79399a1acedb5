//! Timing of the planning library on the conrod scenario (config/conrod.toml,
//! model side): the dynamic visibility check of one joint segment
//! (`DvcCheck::certify_segment`) for segments certified in one piece, ones
//! that need bisection and ones that leave the view; the roadmap build
//! (`Roadmap::build`) on the scenario's collision geometry for 250, 500,
//! 1000 and 2000 vertex samples with both sweep bounds; queries
//! (`Roadmap::query`) on the prebuilt 2000-sample roadmap from the conrod
//! start to the taught goal and to random collision-free goals, without and
//! with visibility; and full `planner::service::answer` requests on the
//! conrod task. Every line is median, p99 and max over the repetitions; all
//! inputs come from fixed seeds.
//!
//! Run: `cargo bench -p planner --bench planner` (target: a query <= 200 ms
//! with a prebuilt roadmap of <= 2000 vertices). Counts scale with
//! PLANNER_BENCH_DVC (segments per DVC class), PLANNER_BENCH_BUILD_REPS
//! (builds per size point), PLANNER_BENCH_QUERIES (queries per goal set)
//! and PLANNER_BENCH_ANSWERS (service requests).

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use common::config::Scenario;
use common::msg::{Joints, PlanRequest, Pose, plan_status, plan_uncertainty, read_text};
use common::timing::Summary;
use dcc::{CollisionModel, DynamicCollisionCheck};
use planner::dvc::{DvcCheck, DvcOutcome, Roi};
use planner::model_side::ModelSide;
use planner::prm::{
    JointMetric, PrmOptions, QueryError, Roadmap, SweepBound, VisibilityRequirement,
};
use planner::service::{PlannerModel, answer};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Vertex samples of the build sweep; the last one is the query roadmap.
const BUILD_SAMPLES: [usize; 4] = [250, 500, 1000, 2000];
/// Near plane of the DVC, m (as the service's).
const Z_MIN_M: f64 = 0.02;
/// Roadmap seed (same seed, same roadmap).
const ROADMAP_SEED: u64 = 11;
/// The service tests' small configured pose uncertainty (xyz m, zyx rad).
const SMALL_DELTA: [f64; 6] = [0.0005, 0.0005, 0.0005, 0.002, 0.002, 0.002];
/// Query target of the issue, ms.
const QUERY_TARGET_MS: f64 = 200.0;

fn env_count(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn report(name: &str, samples_ns: &mut [u64], ns_per_unit: f64, unit: &str, decimals: usize) {
    let line = Summary::of(samples_ns).bench_line(name, ns_per_unit, unit, decimals);
    println!("{line}");
}

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
    Scenario::load(&path).expect("config/conrod.toml loads")
}

/// The DVC the service builds for the conrod task: the Table 6.4 features
/// at the model object pose (base frame) in the ROI frustum with a 2 cm
/// near plane (`service`'s `DVC_NEAR_M`), default bisection depth 12.
fn conrod_dvc(s: &Scenario) -> DvcCheck {
    let side = ModelSide::from_scenario(s).expect("model side");
    let roi = Roi::from_image(&s.model.camera, s.model.mpc.fov_margin_px).expect("valid ROI");
    side.visibility_check(&side.b_t_o, &roi, Z_MIN_M)
        .expect("valid check")
}

fn visible(dvc: &DvcCheck, q: &Joints) -> bool {
    dvc.margin(q)
        .is_ok_and(|m| m.margin_m > dvc.config().tolerance_m)
}

/// What a segment is, by the DVC's own answer.
#[derive(Clone, Copy, PartialEq, Eq)]
enum SegmentClass {
    OnePiece,
    Bisected,
    /// Both ends in view, not certified: a proven exit (`LeavesView`) or
    /// the bisection gave up (`NotCertified`).
    Leaves,
    /// qb out of view (`EndpointOutside`): refused before any piece.
    EndOutside,
}

const CLASSES: usize = 4;

/// `per_class` segments of each class, qa in view: qa within +-0.1 rad of
/// the start, qb = qa + a random direction of log-uniform length 0.003 to
/// 1 rad (L2), classified by an untimed first call.
fn dvc_segments(
    dvc: &DvcCheck,
    q_start: &Joints,
    per_class: usize,
) -> [Vec<(Joints, Joints)>; CLASSES] {
    let mut rng = StdRng::seed_from_u64(21);
    let mut classes: [Vec<(Joints, Joints)>; CLASSES] = Default::default();
    let mut tries = 0_usize;
    while classes.iter().any(|c| c.len() < per_class) {
        tries += 1;
        assert!(
            tries < 200_000 * per_class.max(1),
            "DVC segment sampling: {:?} of {per_class} per class",
            classes.each_ref().map(Vec::len)
        );
        let qa: Joints = std::array::from_fn(|j| q_start[j] + rng.random_range(-0.1..0.1));
        let dir: Joints = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
        let length = (rng.random_range(0.003_f64.ln()..1.0_f64.ln())).exp();
        let qb: Joints = std::array::from_fn(|j| qa[j] + length * dir[j] / norm);
        if !visible(dvc, &qa) {
            continue;
        }
        let result = dvc.certify_segment(&qa, &qb).expect("finite segment");
        let class = match result.outcome {
            DvcOutcome::Certified { .. } if result.pieces == 1 => SegmentClass::OnePiece,
            DvcOutcome::Certified { .. } => SegmentClass::Bisected,
            DvcOutcome::LeavesView { .. } | DvcOutcome::NotCertified { .. } => SegmentClass::Leaves,
            DvcOutcome::EndpointOutside { .. } => SegmentClass::EndOutside,
        };
        let bucket = &mut classes[class as usize];
        if bucket.len() < per_class {
            bucket.push((qa, qb));
        }
    }
    classes
}

fn bench_dvc(s: &Scenario, dvc: &DvcCheck) {
    let per_class = env_count("PLANNER_BENCH_DVC", 500);
    let classes = dvc_segments(dvc, &s.robot.q_start_rad, per_class);
    println!(
        "DVC: {} conrod features, max depth {}",
        dvc.points_b_m().len(),
        dvc.config().max_depth
    );
    let names = [
        "certified in one piece",
        "certified by bisection",
        "ends in view, not certified",
        "end out of view",
    ];
    for (name, segments) in names.iter().zip(&classes) {
        let mut samples = Vec::with_capacity(segments.len());
        let (mut pieces, mut max_pieces, mut length, mut exits) = (0_usize, 0_usize, 0.0, 0);
        for (qa, qb) in segments {
            let start = Instant::now();
            let result = black_box(dvc.certify_segment(black_box(qa), black_box(qb)));
            samples.push(start.elapsed().as_nanos() as u64);
            let result = result.expect("finite segment");
            pieces += result.pieces;
            max_pieces = max_pieces.max(result.pieces);
            exits += usize::from(matches!(result.outcome, DvcOutcome::LeavesView { .. }));
            length += qa
                .iter()
                .zip(qb)
                .map(|(a, b)| (b - a).powi(2))
                .sum::<f64>()
                .sqrt();
        }
        let n = segments.len().max(1) as f64;
        let line = Summary::of(&mut samples).bench_line(
            &format!("DVC certify_segment, {name}"),
            1e3,
            "us",
            1,
        );
        println!(
            "{line}; pieces/call mean {:.1}, max {max_pieces}; |qb - qa| mean {:.3} rad; proven exits {exits}",
            pieces as f64 / n,
            length / n
        );
    }
}

/// Longest roadmap edge, sweep-weighted metric (sum_j r_j |dq_j|), m:
/// PLANNER_BENCH_MAX_EDGE_CM, default 150 cm.
fn max_edge_m() -> f64 {
    env_count("PLANNER_BENCH_MAX_EDGE_CM", 150) as f64 / 100.0
}

fn prm_options(vertex_samples: usize, bound: SweepBound) -> PrmOptions {
    PrmOptions {
        vertex_samples,
        neighbours: 8,
        connect_neighbours: 8,
        metric: JointMetric::SweepWeightedM {
            max_edge_m: max_edge_m(),
        },
        bisection_depth: 5,
        bound,
        region: None,
    }
}

/// The build sweep; returns the largest PerPartSegment roadmap.
fn bench_build(model: &CollisionModel) -> Roadmap {
    let reps = env_count("PLANNER_BENCH_BUILD_REPS", 5).max(1);
    let mut largest = None;
    for bound in [SweepBound::RadiusBounds, SweepBound::PerPartSegment] {
        for samples_n in BUILD_SAMPLES {
            let options = prm_options(samples_n, bound);
            let mut samples = Vec::with_capacity(reps);
            let mut roadmap = None;
            for _ in 0..reps {
                let start = Instant::now();
                let built = Roadmap::build(model, &options, ROADMAP_SEED).expect("valid options");
                samples.push(start.elapsed().as_nanos() as u64);
                roadmap = Some(black_box(built));
            }
            let roadmap = roadmap.expect("at least one build");
            let st = *roadmap.stats();
            let summary = Summary::of(&mut samples);
            let median_s = summary.p50 as f64 * 1e-9;
            let line = summary.bench_line(
                &format!("build {bound:?}, {samples_n:>4} samples"),
                1e6,
                "ms",
                1,
            );
            println!(
                "{line}; kept {} vertices, edges {} tried / {} certified, {} pieces; {:.0} vertices/s, {:.0} certified edges/s",
                st.vertices_kept,
                st.edges_tried,
                st.edges_certified,
                st.pieces_tested,
                st.vertices_tried as f64 / median_s,
                st.edges_certified as f64 / median_s,
            );
            if bound == SweepBound::PerPartSegment && samples_n == BUILD_SAMPLES[3] {
                largest = Some(roadmap);
            }
        }
    }
    largest.expect("the sweep builds the largest roadmap")
}

/// `n` collision-free configurations that `accept`: uniform in the joint
/// limits, or (`task`) within +-0.3 rad of a point of the start-goal
/// segment.
fn random_goals(
    model: &CollisionModel,
    task: Option<(&Joints, &Joints)>,
    n: usize,
    seed: u64,
    accept: &dyn Fn(&Joints) -> bool,
) -> Vec<Joints> {
    let mut rng = StdRng::seed_from_u64(seed);
    let limits = *model.arm().limits();
    let mut goals = Vec::with_capacity(n);
    let mut tries = 0_usize;
    while goals.len() < n {
        tries += 1;
        assert!(tries < 100_000 * n.max(1), "goal sampling");
        let q: Joints = match task {
            None => {
                std::array::from_fn(|j| rng.random_range(limits.q_min_rad[j]..=limits.q_max_rad[j]))
            }
            Some((a, b)) => {
                let t: f64 = rng.random_range(0.0..=1.0);
                std::array::from_fn(|j| a[j] + t * (b[j] - a[j]) + rng.random_range(-0.3..0.3))
            }
        };
        if limits.first_violation(&q).is_some() || model.usable_distance_m(&q) <= 0.0 {
            continue;
        }
        if !accept(&q) {
            continue;
        }
        goals.push(q);
    }
    goals
}

/// One query line: every goal `repeat` times.
fn bench_queries(
    name: &str,
    roadmap: &Roadmap,
    q_start: &Joints,
    goals: &[Joints],
    repeat: usize,
    visibility: &VisibilityRequirement<'_>,
) -> u64 {
    let mut samples = Vec::with_capacity(goals.len() * repeat);
    let (mut found, mut no_path, mut other, mut dvc_checks, mut waypoints) = (0, 0, 0, 0, 0);
    for _ in 0..repeat {
        for goal in goals {
            let start = Instant::now();
            let result = black_box(roadmap.query(black_box(q_start), black_box(goal), visibility));
            samples.push(start.elapsed().as_nanos() as u64);
            match result {
                Ok(path) => {
                    found += 1;
                    dvc_checks += path.stats.dvc_checks;
                    waypoints += path.waypoints_rad.len();
                }
                Err(QueryError::NoPath { .. }) => no_path += 1,
                Err(_) => other += 1,
            }
        }
    }
    let summary = Summary::of(&mut samples);
    let line = summary.bench_line(name, 1e6, "ms", 2);
    let per_found = |v: usize| v as f64 / f64::from(found.max(1));
    println!(
        "{line}; found {found}, no path {no_path}, refused {other}; per found path: {:.1} waypoints, {:.1} DVC checks",
        per_found(waypoints),
        per_found(dvc_checks)
    );
    summary.p99
}

fn conrod_request(s: &Scenario, keep_visible: bool) -> PlanRequest {
    PlanRequest {
        q_start_rad: s.robot.q_start_rad,
        b_t_o: Pose::from_isometry(&s.model.object_pose.to_isometry().expect("bTo")),
        o_t_c_desired: Pose::from_isometry(&s.teach.camera_in_object.to_isometry().expect("oTc")),
        uncertainty: plan_uncertainty::CONFIGURED,
        keep_visible: u32::from(keep_visible),
        delta: SMALL_DELTA,
        ..PlanRequest::default()
    }
}

fn planner_model(s: &Scenario, collision: CollisionModel, roadmap: Roadmap) -> PlannerModel {
    let side = ModelSide::from_scenario(s).expect("model side");
    let roi = Roi::from_image(&s.model.camera, s.model.mpc.fov_margin_px).expect("ROI");
    PlannerModel::new(
        side,
        collision,
        roadmap,
        roi,
        1.0,
        planner::bounds::CalibrationTolerances::HAND_MEASURED,
    )
}

fn main() {
    let total = Instant::now();
    let s = scenario();
    let dvc = conrod_dvc(&s);
    let q_start = s.robot.q_start_rad;

    bench_dvc(&s, &dvc);

    let collision = CollisionModel::new(&s.model.collision).expect("conrod geometry");
    println!(
        "conrod workspace: {} obstacles, {} checked pairs, d(q_start) {:.3} m",
        collision.obstacles().len(),
        collision.checked_pairs().len(),
        collision.distance(&q_start)
    );
    let roadmap = bench_build(&collision);

    // The taught goal: the service's own IK choice for the teach pose.
    let model = planner_model(&s, collision.clone(), roadmap.clone());
    let taught = answer(&model, &conrod_request(&s, false));
    assert_eq!(
        taught.status,
        plan_status::PLANNED,
        "{}",
        read_text(&taught.reason)
    );
    let q_goal = taught.q_goal_rad;
    println!(
        "query roadmap: {} vertices, {} edges; taught goal {q_goal:.3?}, in view {}",
        roadmap.vertices().len(),
        roadmap.edges().len(),
        visible(&dvc, &q_goal)
    );

    let queries = env_count("PLANNER_BENCH_QUERIES", 200).max(1);
    let uniform = random_goals(&collision, None, queries, 31, &|_| true);
    // Goals the start cannot reach in one certified segment: the search runs.
    let detour = random_goals(&collision, None, queries, 33, &|q| {
        !roadmap.segment_certified(&q_start, q)
    });
    let near = random_goals(&collision, Some((&q_start, &q_goal)), queries, 32, &|q| {
        visible(&dvc, q)
    });
    let ignore = VisibilityRequirement::Ignore;
    let keep = VisibilityRequirement::KeepInView(&dvc);
    let mut worst_p99 = 0;
    for (name, goals, repeat, visibility) in [
        (
            "query taught goal, no DVC",
            std::slice::from_ref(&q_goal),
            queries,
            &ignore,
        ),
        (
            "query taught goal, DVC",
            std::slice::from_ref(&q_goal),
            queries,
            &keep,
        ),
        ("query uniform free goals, no DVC", &uniform[..], 1, &ignore),
        (
            "query uniform free goals off the direct segment, no DVC",
            &detour[..],
            1,
            &ignore,
        ),
        (
            "query free visible goals near task, no DVC",
            &near[..],
            1,
            &ignore,
        ),
        (
            "query free visible goals near task, DVC",
            &near[..],
            1,
            &keep,
        ),
    ] {
        let p99 = bench_queries(name, &roadmap, &q_start, goals, repeat, visibility);
        worst_p99 = worst_p99.max(p99);
    }
    let worst_ms = worst_p99 as f64 * 1e-6;
    println!(
        "query target <= {QUERY_TARGET_MS} ms with {} vertices: {} (worst p99 {worst_ms:.2} ms)",
        roadmap.vertices().len(),
        if worst_ms <= QUERY_TARGET_MS {
            "holds"
        } else {
            "MISSED"
        }
    );

    let answers = env_count("PLANNER_BENCH_ANSWERS", 50).max(1);
    for keep_visible in [false, true] {
        let request = conrod_request(&s, keep_visible);
        let mut samples = Vec::with_capacity(answers);
        let mut planned = 0;
        let mut reason = String::new();
        for _ in 0..answers {
            let start = Instant::now();
            let r = black_box(answer(black_box(&model), black_box(&request)));
            samples.push(start.elapsed().as_nanos() as u64);
            planned += usize::from(r.status == plan_status::PLANNED);
            reason = read_text(&r.reason).to_string();
        }
        report(
            &format!("service answer, conrod task, keep_visible {keep_visible}"),
            &mut samples,
            1e6,
            "ms",
            2,
        );
        println!("  planned {planned} of {answers}: {reason}");
    }
    bench_blocked_answer(answers);
    println!("total {:.1} s", total.elapsed().as_secs_f64());
}

/// Where the MPC stops in front of the bar of config/blocked.toml (a
/// recorded run's plan start), and the observer's estimate there.
const BLOCKED_STOP: Joints = [1.68495, 1.24094, -2.69311, -0.06164, -1.67312, 0.40753];
const BLOCKED_ESTIMATE: Pose = Pose {
    xyz_m: [0.13488, 0.46990, 0.17505],
    zyx_rad: [2.37651, 0.16504, -0.02697],
};

/// The plan-then-servo request of a blocked run: from the stop at the bar,
/// kept in view (the query's view samples, shortcutting), on the roadmap
/// `planner serve` builds by default (600 samples, per-part bound).
fn bench_blocked_answer(answers: usize) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/blocked.toml");
    let s = Scenario::load(&path).expect("config/blocked.toml");
    let collision = CollisionModel::new(&s.model.collision).expect("blocked geometry");
    let options = PrmOptions {
        vertex_samples: 600,
        bound: SweepBound::PerPartSegment,
        metric: JointMetric::SweepWeightedM { max_edge_m: 1.5 },
        ..PrmOptions::default()
    };
    let roadmap = Roadmap::build(&collision, &options, 1).expect("roadmap");
    let model = planner_model(&s, collision, roadmap);
    let mut request = conrod_request(&s, true);
    request.q_start_rad = BLOCKED_STOP;
    request.b_t_o = BLOCKED_ESTIMATE;
    let mut samples = Vec::with_capacity(answers);
    let mut reason = String::new();
    let mut with_path = 0;
    for k in 0..answers {
        // Each request number seeds its own view samples.
        request.header.seq = k as u64 + 1;
        let start = Instant::now();
        let r = black_box(answer(black_box(&model), black_box(&request)));
        samples.push(start.elapsed().as_nanos() as u64);
        with_path += usize::from(r.waypoints >= 2);
        reason = read_text(&r.reason).to_string();
    }
    report(
        "service answer, blocked stop at the bar, keep_visible true (600-sample roadmap)",
        &mut samples,
        1e6,
        "ms",
        2,
    );
    println!("  a path in {with_path} of {answers}: {reason}");
}

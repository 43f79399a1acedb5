//! Soundness of `dcc::answer` judged by the independent oracle: every
//! certified segment of random and adversarial plans is sampled densely, and
//! every returned box at its corners and inside; the oracle distance must
//! keep the margin everywhere.

use common::msg::{
    CollisionRequest, Joints, MAX_PLAN_STEPS, collision_request_kind, collision_verdict,
};
use rand::Rng;
use rand::rngs::StdRng;
use sim::clearance::TrueClearance;

use super::aligned::flange_down_over;
use super::{default_model, random_in_limits, rng};
use crate::{CollisionModel, answer};

/// Plans of each kind; `DCC_PLANS=10000` for the full run.
fn plan_count() -> usize {
    std::env::var("DCC_PLANS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1500)
}

/// Oracle distances may fall below the margin by at most this (rounding).
const SLACK_M: f64 = 1e-6;

#[derive(Default, Debug)]
struct Tally {
    plans: usize,
    free: usize,
    bounded: usize,
    collision: usize,
    certified_steps: usize,
    samples: usize,
    min_oracle_m: f64,
    /// First steps not certified FREE along which the oracle keeps the
    /// margin anyway: the DCC's conservatism (reported, not asserted).
    refused_first_steps_actually_free: usize,
}

struct Judge<'a> {
    model: &'a CollisionModel,
    oracle: TrueClearance,
    tally: Tally,
}

impl<'a> Judge<'a> {
    fn new(model: &'a CollisionModel) -> Self {
        Judge {
            model,
            oracle: TrueClearance::new(model),
            tally: Tally {
                min_oracle_m: f64::INFINITY,
                ..Tally::default()
            },
        }
    }

    /// Whether the oracle keeps the margin along [a, b] (dense samples).
    fn actually_free(&self, a: &Joints, b: &Joints) -> bool {
        let n = 200;
        (0..=n).all(|i| {
            let t = i as f64 / n as f64;
            let q: Joints = std::array::from_fn(|j| a[j] + t * (b[j] - a[j]));
            self.oracle.distance(&q) >= self.model.safety_margin_m()
        })
    }

    fn sample(&mut self, q: &Joints, what: &str) {
        let d = self.oracle.distance(q);
        self.tally.samples += 1;
        self.tally.min_oracle_m = self.tally.min_oracle_m.min(d);
        assert!(
            d >= self.model.safety_margin_m() - SLACK_M,
            "{what}: oracle distance {d} m at {q:?}, margin {} m",
            self.model.safety_margin_m()
        );
    }

    /// Samples [a, b] so that no robot point moves more than 0.5 mm between
    /// samples (by the r_j bound).
    fn sample_segment(&mut self, a: &Joints, b: &Joints, what: &str) {
        let r = self.model.radius_bounds();
        let sweep_m: f64 = (0..6).map(|j| r[j] * (b[j] - a[j]).abs()).sum();
        let n = ((sweep_m / 5e-4).ceil() as usize).clamp(1, 400);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let q: Joints = std::array::from_fn(|j| a[j] + t * (b[j] - a[j]));
            self.sample(&q, what);
        }
    }

    fn sample_box(&mut self, lo: &Joints, hi: &Joints, rng: &mut StdRng) {
        for c in 0..64 {
            let q: Joints = std::array::from_fn(|j| if c & (1 << j) == 0 { lo[j] } else { hi[j] });
            self.sample(&q, "box corner");
        }
        for _ in 0..64 {
            let q: Joints = std::array::from_fn(|j| {
                if hi[j] > lo[j] {
                    rng.random_range(lo[j]..=hi[j])
                } else {
                    lo[j]
                }
            });
            self.sample(&q, "box interior");
        }
    }

    fn judge(&mut self, q: &Joints, plan: &[Joints], rng: &mut StdRng) {
        let mut request = CollisionRequest {
            q_current_rad: *q,
            steps: plan.len() as u32,
            ..CollisionRequest::default()
        };
        request.plan_rad[..plan.len()].copy_from_slice(plan);
        let response = answer(self.model, &request);
        self.tally.plans += 1;
        if response.verdict != collision_verdict::FREE && self.actually_free(q, &plan[0]) {
            self.tally.refused_first_steps_actually_free += 1;
        }
        match response.verdict {
            collision_verdict::COLLISION => {
                self.tally.collision += 1;
                return;
            }
            collision_verdict::FREE => self.tally.free += 1,
            _ => self.tally.bounded += 1,
        }
        let steps = response.certified_steps as usize;
        self.tally.certified_steps += steps;
        let mut from = *q;
        for to in &plan[..steps] {
            self.sample_segment(&from, to, "certified segment");
            from = *to;
        }
        self.sample_box(&response.box_min_rad, &response.box_max_rad, rng);
    }
}

/// A start outside the margin but within `near_m` of an obstacle.
fn random_start_near(model: &CollisionModel, oracle: &TrueClearance, rng: &mut StdRng) -> Joints {
    loop {
        let q = random_in_limits(model, rng);
        let d = oracle.distance(&q);
        if d > model.safety_margin_m() && d < 0.1 {
            return q;
        }
    }
}

/// A flange-down start 0-5 cm above an obstacle's face, parallel to it.
fn aligned_start(model: &CollisionModel, oracle: &TrueClearance, rng: &mut StdRng) -> Joints {
    loop {
        let obstacle = rng.random_range(0..model.obstacles().len());
        let gap_m = rng.random_range(0.0..0.05);
        let solutions = flange_down_over(model, obstacle, gap_m, rng);
        if let Some(q) = solutions
            .into_iter()
            .find(|q| oracle.distance(q) > model.safety_margin_m())
        {
            return q;
        }
    }
}

/// A plan of up to 10 steps at a constant joint step of up to `step_rad`.
fn straight_plan(q: &Joints, step_rad: f64, rng: &mut StdRng) -> Vec<Joints> {
    let steps = rng.random_range(1..=MAX_PLAN_STEPS.min(10));
    let dq: Joints = std::array::from_fn(|_| rng.random_range(-step_rad..step_rad));
    (1..=steps)
        .map(|i| std::array::from_fn(|j| q[j] + i as f64 * dq[j]))
        .collect()
}

/// A plan straight down (flange z) toward the face, in 10 joint-space steps
/// toward the IK solution of the same flange 2-6 cm lower.
fn plan_down(model: &CollisionModel, q: &Joints, rng: &mut StdRng) -> Option<Vec<Joints>> {
    let mut pose = model.arm().flange_pose(q);
    pose.translation.vector.z -= rng.random_range(0.02..0.06);
    let target = model
        .arm()
        .inverse_kinematics(&pose)
        .into_iter()
        .min_by(|a, b| {
            let da: f64 = (0..6).map(|j| (a[j] - q[j]).abs()).sum();
            let db: f64 = (0..6).map(|j| (b[j] - q[j]).abs()).sum();
            da.total_cmp(&db)
        })?;
    Some(
        (1..=10)
            .map(|i| std::array::from_fn(|j| q[j] + i as f64 / 10.0 * (target[j] - q[j])))
            .collect(),
    )
}

#[test]
fn certified_motion_keeps_the_margin_by_the_oracle() {
    let model = default_model();
    let mut judge = Judge::new(&model);
    let mut rng = rng(6043);
    let n = plan_count();
    for _ in 0..n {
        let q = random_start_near(&model, &judge.oracle, &mut rng);
        let plan = straight_plan(&q, 0.05, &mut rng);
        judge.judge(&q, &plan, &mut rng);
    }
    for _ in 0..n {
        let q = aligned_start(&model, &judge.oracle, &mut rng);
        let plan = if rng.random_bool(0.5) {
            plan_down(&model, &q, &mut rng).unwrap_or_else(|| straight_plan(&q, 0.02, &mut rng))
        } else {
            straight_plan(&q, 0.02, &mut rng)
        };
        judge.judge(&q, &plan, &mut rng);
    }
    let t = &judge.tally;
    eprintln!("{t:?}");
    assert_eq!(t.plans, 2 * n);
    // The adversarial half must reach the interesting cases.
    assert!(t.free > n / 10 && t.bounded > n / 10, "{t:?}");
}

/// Box requests (the controller's speculative question while it solves):
/// every returned box, from starts near obstacles and aligned with their
/// faces and with half widths from tiny to far beyond what d(q) allows,
/// keeps the margin at its 64 corners and inside by the oracle.
#[test]
fn certified_centred_boxes_keep_the_margin_by_the_oracle() {
    let model = default_model();
    let mut judge = Judge::new(&model);
    let mut rng = rng(6062);
    let n = plan_count();
    let (mut free, mut bounded) = (0, 0);
    for i in 0..2 * n {
        let q = if i % 2 == 0 {
            random_start_near(&model, &judge.oracle, &mut rng)
        } else {
            aligned_start(&model, &judge.oracle, &mut rng)
        };
        let scale = 10f64.powf(rng.random_range(-3.0..-0.5));
        let request = CollisionRequest {
            q_current_rad: q,
            kind: collision_request_kind::BOX,
            box_half_rad: std::array::from_fn(|_| scale * rng.random_range(0.0..1.0)),
            ..CollisionRequest::default()
        };
        let response = answer(&model, &request);
        match response.verdict {
            collision_verdict::FREE => free += 1,
            collision_verdict::BOUNDED => bounded += 1,
            _ => continue,
        }
        for (j, qj) in q.iter().enumerate() {
            let (lo, hi) = (response.box_min_rad[j], response.box_max_rad[j]);
            assert!(
                lo <= *qj && *qj <= hi,
                "box {lo}..{hi} misses q[{j}] = {qj}"
            );
        }
        judge.sample_box(&response.box_min_rad, &response.box_max_rad, &mut rng);
    }
    eprintln!(
        "centred boxes: {free} free, {bounded} shrunk, {:?}",
        judge.tally
    );
    assert!(
        free > n / 10 && bounded > n / 10,
        "{free} free, {bounded} shrunk"
    );
}

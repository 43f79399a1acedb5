//! Shared test helpers: seeded sampling and brute-force geometry.

mod aligned;
mod boxes;
mod distance;
mod radius;
mod soundness;

use common::config::CollisionConfig;
use common::msg::Joints;
use nalgebra::Point3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::CollisionModel;
use common::collision::RobotPart;

pub(crate) fn default_model() -> CollisionModel {
    CollisionModel::new(&CollisionConfig::default()).expect("default geometry builds")
}

pub(crate) fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// Uniform within the arm's joint limits.
pub(crate) fn random_in_limits(model: &CollisionModel, rng: &mut StdRng) -> Joints {
    let l = model.arm().limits();
    let mut q = [0.0; 6];
    for (j, v) in q.iter_mut().enumerate() {
        *v = rng.random_range(l.q_min_rad[j]..=l.q_max_rad[j]);
    }
    q
}

/// Points of the part's core (segment or box surface), `n` per edge/axis.
pub(crate) fn core_samples(part: &RobotPart, n: usize) -> Vec<Point3<f64>> {
    let h = &part.hull_points_m;
    if h.len() == 2 {
        return (0..=n)
            .map(|i| h[0] + (h[1] - h[0]) * (i as f64 / n as f64))
            .collect();
    }
    // Box: trilinear in its corners (bit 1 = x, 2 = y, 4 = z); faces only.
    let at = |u: f64, v: f64, w: f64| {
        let x = h[0] + (h[1] - h[0]) * u;
        let y = (h[2] - h[0]) * v;
        let z = (h[4] - h[0]) * w;
        x + y + z
    };
    let mut pts = Vec::new();
    for a in 0..=n {
        for b in 0..=n {
            let (s, t) = (a as f64 / n as f64, b as f64 / n as f64);
            for e in [0.0, 1.0] {
                pts.push(at(e, s, t));
                pts.push(at(s, e, t));
                pts.push(at(s, t, e));
            }
        }
    }
    pts
}

/// Brute-force d(q): min over sampled part points of the exact point-to-box
/// distance, minus the sweep radius, clamped at 0; and whether any sampled
/// point is inside an obstacle (penetration).
pub(crate) fn brute_distance(model: &CollisionModel, q: &Joints, n: usize) -> f64 {
    let frames = model.arm().link_frames(q);
    let mut best = f64::INFINITY;
    for part in model.parts() {
        let pts: Vec<_> = core_samples(part, n)
            .into_iter()
            .map(|p| frames[part.frame] * p)
            .collect();
        for o in model.obstacles() {
            if part.name == "shoulder" && o.name == "table" {
                continue;
            }
            let inv = o.pose.inverse();
            for p in &pts {
                let l = inv * p;
                let excess = l.coords.abs() - o.half_extents_m;
                let d = excess.map(|v| v.max(0.0)).norm() - part.sweep_radius_m;
                best = best.min(d.max(0.0));
            }
        }
    }
    best
}

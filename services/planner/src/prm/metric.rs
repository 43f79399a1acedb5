//! The joint-space distance of the roadmap.

use common::msg::{JOINTS, Joints};

use super::JointMetric;

/// Smallest weight of the sweep metric, m/rad: keeps it a metric (not a
/// pseudo-metric) should a joint carry no robot part.
const MIN_WEIGHT_M: f64 = 1e-6;

/// A metric on joint space: weighted L1 or plain L2 (both satisfy the
/// triangle inequality, which the A* heuristic of the query relies on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metric {
    kind: Kind,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Euclidean,
    WeightedL1 { weights_m: Joints },
}

impl Metric {
    pub fn new(metric: &JointMetric, radii_m: &Joints) -> Self {
        let kind = match metric {
            JointMetric::EuclideanRad { .. } => Kind::Euclidean,
            JointMetric::SweepWeightedM { .. } => Kind::WeightedL1 {
                weights_m: radii_m.map(|r| r.max(MIN_WEIGHT_M)),
            },
        };
        Metric { kind }
    }

    /// rad (Euclidean) or m (sweep-weighted).
    pub fn distance(&self, a: &Joints, b: &Joints) -> f64 {
        match &self.kind {
            Kind::Euclidean => (0..JOINTS)
                .map(|j| (b[j] - a[j]).powi(2))
                .sum::<f64>()
                .sqrt(),
            Kind::WeightedL1 { weights_m } => (0..JOINTS)
                .map(|j| weights_m[j] * (b[j] - a[j]).abs())
                .sum(),
        }
    }

    /// Indices and distances of `points` within `max` of `q`, nearest first
    /// (ties by index, so the order is deterministic).
    pub fn nearest(&self, points: &[Joints], q: &Joints, max: f64) -> Vec<(usize, f64)> {
        let mut near: Vec<(usize, f64)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (i, self.distance(q, p)))
            .filter(|(_, d)| *d <= max)
            .collect();
        near.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
        near
    }
}

//! The independent judge: `sim::clearance::TrueClearance` on the model's
//! geometry, sampled densely along segments.

use common::collision::CollisionModel;
use common::msg::Joints;
use sim::clearance::TrueClearance;

pub struct Oracle {
    truth: TrueClearance,
    margin_m: f64,
}

impl Oracle {
    pub fn new(model: &CollisionModel) -> Self {
        Oracle {
            truth: TrueClearance::new(model),
            margin_m: model.safety_margin_m(),
        }
    }

    pub fn assert_free(&self, q: &Joints) {
        let d = self.truth.distance(q);
        assert!(d > self.margin_m, "{q:?}: true clearance {d} m");
    }

    /// The first of `samples` + 1 evenly spaced configurations (ends
    /// included) whose true clearance is within the margin: (t, distance).
    pub fn segment_violation(
        &self,
        qa: &Joints,
        qb: &Joints,
        samples: usize,
    ) -> Option<(f64, f64)> {
        (0..=samples).find_map(|i| {
            let t = i as f64 / samples as f64;
            let q: Joints = std::array::from_fn(|j| qa[j] + t * (qb[j] - qa[j]));
            let d = self.truth.distance(&q);
            (d <= self.margin_m).then_some((t, d))
        })
    }

    pub fn assert_segment_free(&self, qa: &Joints, qb: &Joints, samples: usize) {
        if let Some((t, d)) = self.segment_violation(qa, qb, samples) {
            panic!("{qa:?} -> {qb:?}: true clearance {d} m at t = {t}");
        }
    }
}

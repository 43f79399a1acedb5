//! Dynamic collision check (eq. 6.43) and the bisection for a collision-free
//! joint box (thesis 6.6.2, 6.8.2).
//!
//! With d'(q) = d(q) - margin - tolerance, a segment passes when
//! sum_j r_j |qb_j - qa_j| < d'(qa) + d'(qb). Then every q in the box with
//! corners qa, qb has d'(q) > 0: d'(q) >= d'(qa) - sum r_j |q_j - qa_j| and
//! likewise for qb, and inside the box the two weighted L1 distances add up
//! to the left side (docs/DESIGN.md §8 (collision)). So any path inside the box keeps the margin.

use common::msg::Joints;

use common::collision::{CollisionModel, DISTANCE_TOLERANCE_M};

/// An axis-aligned box in joint space, rad (used as joint bounds, eq. 6.62).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointBox {
    pub lower_rad: Joints,
    pub upper_rad: Joints,
}

impl JointBox {
    /// The box with corners `a` and `b`.
    pub fn from_corners(a: &Joints, b: &Joints) -> Self {
        let mut lower_rad = *a;
        let mut upper_rad = *a;
        for j in 0..a.len() {
            lower_rad[j] = a[j].min(b[j]);
            upper_rad[j] = a[j].max(b[j]);
        }
        JointBox {
            lower_rad,
            upper_rad,
        }
    }

    /// Whether `q` lies in the box (inclusive).
    pub fn contains(&self, q: &Joints) -> bool {
        (0..q.len()).all(|j| q[j] >= self.lower_rad[j] && q[j] <= self.upper_rad[j])
    }
}

/// Outcome of the DCC bisection from the current configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BoxResult {
    /// d(q_current) <= margin: the robot must not move.
    Collision { distance_m: f64 },
    /// The whole segment passed eq. 6.43: corners q_current, q_target.
    Free { joint_box: JointBox },
    /// Only the sub-segment to `certified_rad` = q_current + fraction (q_target
    /// - q_current) passed; its box has corners q_current, certified_rad.
    ///
    /// `fraction` is 0 (a point box) when no halving within the depth passed.
    Bounded {
        joint_box: JointBox,
        certified_rad: Joints,
        fraction: f64,
    },
}

impl BoxResult {
    /// The certified box, `None` for a collision.
    pub fn joint_box(&self) -> Option<&JointBox> {
        match self {
            BoxResult::Collision { .. } => None,
            BoxResult::Free { joint_box } | BoxResult::Bounded { joint_box, .. } => Some(joint_box),
        }
    }
}

/// Result of checking a planned sequence q(1|k)..q(N|k) (6.8.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanCertificate {
    /// Consecutive segments q_k -> q(1|k) -> q(2|k) ... that pass eq. 6.43.
    pub certified_steps: usize,
    /// Box for the next step q_k -> q(1|k): Free when it passes, else the
    /// bisection box (the MPC's joint bounds, eq. 6.62).
    pub first_step: BoxResult,
}

/// Eq. 6.43: sum_j r_j |qb_j - qa_j| < d_a + d_b (distances already reduced by
/// the margin). False for non-finite input.
pub fn segment_is_free(radii_m: &Joints, qa: &Joints, qb: &Joints, da_m: f64, db_m: f64) -> bool {
    let sweep_m: f64 = (0..qa.len())
        .map(|j| radii_m[j] * (qb[j] - qa[j]).abs())
        .sum();
    // Written so that NaN fails.
    sweep_m < da_m + db_m
}

fn lerp(a: &Joints, b: &Joints, t: f64) -> Joints {
    let mut q = *a;
    for j in 0..a.len() {
        q[j] = a[j] + t * (b[j] - a[j]);
    }
    q
}

/// The DCC on a collision model (the geometry lives in `common::collision`).
pub trait DynamicCollisionCheck {
    /// d'(q) = d(q) - margin - tolerance: the distance eq. 6.43 may spend.
    fn usable_distance_m(&self, q: &Joints) -> f64;
    /// Eq. 6.43 for [qa, qb] with the model's r_j and margin.
    fn segment_free(&self, qa: &Joints, qb: &Joints) -> bool;
    /// The DCC bisection toward `q_target` (6.6.2).
    fn collision_free_box(&self, q_current: &Joints, q_target: &Joints) -> BoxResult;
    /// Checks a planned sequence segment by segment (6.8.2).
    fn certify_plan(&self, q_current: &Joints, plan: &[Joints]) -> PlanCertificate;
    /// The largest box [q - s h, q + s h], s <= 1, that keeps the margin,
    /// with its s; `None` when d(q) is within the margin.
    fn centred_box(&self, q_current: &Joints, half_rad: &Joints) -> Option<(JointBox, f64)>;
}

/// The share s <= 1 of the half widths `half_rad` that keeps a box centred
/// on q free, given the usable distance `da_m` there: every q' in the box is
/// within sum_j r_j s h_j of q (the r_j bound), so d'(q') >= da - s sum r_j h_j,
/// which stays positive for s < da / sum r_j h_j. `None`: nothing certified.
pub fn centred_box_share(radii_m: &Joints, half_rad: &Joints, da_m: f64) -> Option<f64> {
    // Written so that NaN gives None.
    let usable = da_m > 0.0;
    if !usable || !half_rad.iter().all(|h| h.is_finite() && *h >= 0.0) {
        return None;
    }
    let reach_m: f64 = (0..half_rad.len()).map(|j| radii_m[j] * half_rad[j]).sum();
    if reach_m < da_m {
        return Some(1.0);
    }
    // Strictly inside the bound: the box edge must not touch d' = 0.
    let share = SHARE_BELOW_BOUND * da_m / reach_m;
    (share > 0.0).then_some(share)
}

/// How far below the exact bound a shrunk box stays (relative).
const SHARE_BELOW_BOUND: f64 = 0.999;

impl DynamicCollisionCheck for CollisionModel {
    fn usable_distance_m(&self, q: &Joints) -> f64 {
        self.distance(q) - self.safety_margin_m() - DISTANCE_TOLERANCE_M
    }

    /// Eq. 6.43 for [qa, qb] with the model's r_j and margin.
    fn segment_free(&self, qa: &Joints, qb: &Joints) -> bool {
        let da = self.usable_distance_m(qa);
        da > 0.0
            && segment_is_free(
                &self.radius_bounds(),
                qa,
                qb,
                da,
                self.usable_distance_m(qb),
            )
    }

    /// The DCC bisection (6.6.2): tries t = 1, 1/2, 1/4, ... (up to the max
    /// depth) toward `q_target`; after the first pass, refines between the
    /// passing and failing fractions to grow the certified sub-segment.
    fn collision_free_box(&self, q_current: &Joints, q_target: &Joints) -> BoxResult {
        let d0 = self.distance(q_current);
        let da = d0 - self.safety_margin_m() - DISTANCE_TOLERANCE_M;
        if da <= 0.0 || !q_target.iter().all(|v| v.is_finite()) {
            return BoxResult::Collision { distance_m: d0 };
        }
        let passes = |t: f64| {
            let q = lerp(q_current, q_target, t);
            let db = self.usable_distance_m(&q);
            segment_is_free(&self.radius_bounds(), q_current, &q, da, db).then_some(q)
        };
        if passes(1.0).is_some() {
            return BoxResult::Free {
                joint_box: JointBox::from_corners(q_current, q_target),
            };
        }
        let mut fail_t = 1.0;
        let mut found = None;
        for _ in 0..self.bisection_max_depth() {
            let t = fail_t / 2.0;
            if let Some(q) = passes(t) {
                found = Some((t, q));
                break;
            }
            fail_t = t;
        }
        let Some((mut ok_t, mut ok_q)) = found else {
            return BoxResult::Bounded {
                joint_box: JointBox::from_corners(q_current, q_current),
                certified_rad: *q_current,
                fraction: 0.0,
            };
        };
        for _ in 0..self.bisection_refine_steps() {
            let t = 0.5 * (ok_t + fail_t);
            match passes(t) {
                Some(q) => (ok_t, ok_q) = (t, q),
                None => fail_t = t,
            }
        }
        BoxResult::Bounded {
            joint_box: JointBox::from_corners(q_current, &ok_q),
            certified_rad: ok_q,
            fraction: ok_t,
        }
    }

    /// Checks the planned sequence segment by segment (6.8.2); see
    /// [`PlanCertificate`]. An empty plan gives the point box at q_current.
    fn certify_plan(&self, q_current: &Joints, plan: &[Joints]) -> PlanCertificate {
        let first_target = plan.first().unwrap_or(q_current);
        let first_step = self.collision_free_box(q_current, first_target);
        let mut certified_steps = 0;
        if let BoxResult::Free { .. } = first_step {
            // Each configuration's distance once: consecutive segments share ends.
            let radii = self.radius_bounds();
            let mut from = q_current;
            let mut d_from = self.usable_distance_m(q_current);
            for q in plan {
                let d_to = self.usable_distance_m(q);
                if !(d_from > 0.0 && segment_is_free(&radii, from, q, d_from, d_to)) {
                    break;
                }
                certified_steps += 1;
                from = q;
                d_from = d_to;
            }
        }
        PlanCertificate {
            certified_steps,
            first_step,
        }
    }

    fn centred_box(&self, q_current: &Joints, half_rad: &Joints) -> Option<(JointBox, f64)> {
        if !q_current.iter().all(|v| v.is_finite()) {
            return None;
        }
        let da = self.usable_distance_m(q_current);
        let share = centred_box_share(&self.radius_bounds(), half_rad, da)?;
        let mut joint_box = JointBox::from_corners(q_current, q_current);
        for (j, h) in half_rad.iter().enumerate() {
            joint_box.lower_rad[j] -= share * h;
            joint_box.upper_rad[j] += share * h;
        }
        Some((joint_box, share))
    }
}

//! Collision certificate of one joint segment: eq. 6.43 with the DCC's r_j,
//! or a tighter per-part, per-segment travel bound.
//!
//! # The per-part bound and why it is sound
//!
//! Let part P be rigidly fixed in DH frame k (0-based frames; joints
//! 0..k-1 move it, joint j turning about the z axis of frame j), and let
//! x be any point of P (its core's convex hull swept by its radius). On the
//! segment q(t) = qa + t dq, t in [0, 1]:
//!
//! 1. |dx/dt| <= sum_{j<k} |dq_j| D_j(t), with D_j(t) the distance from x to
//!    axis j at q(t) (x moves with velocity sum_j dq_j z_j x (x - o_j)).
//! 2. In frame j the axis is fixed and x's coordinates change only with the
//!    joints i in j+1..k-1 (joint j turns about that very axis and does not
//!    change the distance to it), at a speed <= sum_{j<i<k} |dq_i| D_i(t).
//!    The distance to a line is 1-Lipschitz, so with rho_i >= D_i(t) for all
//!    t and all x of P, and S_j = sum_{j<i<k} |dq_i| rho_i:
//!    D_j(t) <= D_j^P(0) + t S_j and D_j(t) <= D_j^P(1) + (1 - t) S_j, where
//!    D_j^P(end) is the largest distance from P to axis j at that end
//!    (exact: the distance to a line is convex, so its maximum over P is at
//!    a hull vertex, plus the sweep radius). The smaller of the two never
//!    exceeds their mean, so
//!    rho_j = min(D_j^P(0) + S_j, D_j^P(1) + S_j, (D_j^P(0) + D_j^P(1) + S_j) / 2)
//!    bounds D_j for every x of P and every t. The recursion runs from the
//!    last joint that moves P (S = 0 there: D_{k-1} is constant) to joint 0.
//!    The DCC's r_j bounds D_j for every configuration, so min(rho_j, r_j)
//!    is a bound too: the test then passes whenever eq. 6.43 does.
//! 3. So every point of P moves no faster than the constant
//!    L_P = sum_{j<k} |dq_j| rho_j (per unit t). A rigid motion in which every
//!    point moves at most s changes P's distance to a fixed obstacle by at
//!    most s, hence d_P(t) >= d_P(0) - t L_P and d_P(t) >= d_P(1) - (1 - t) L_P,
//!    and adding them, 2 d_P(t) >= d_P(0) + d_P(1) - L_P. With d'_P the part's
//!    distance minus margin and tolerance (its own checked obstacle pairs),
//!    L_P < d'_P(qa) + d'_P(qb) for every part keeps every part clear by more
//!    than the margin on the whole segment: the DCC's argument (eq. 6.43)
//!    with r_j replaced by rho_j and the whole robot by one part.
//!
//! Both r_j (max over all joint values and parts) and the robot-wide d(q)
//! (min over parts) are conservative in a way this is not: a far-away
//! wrist does not lose the segment for a forearm close to a book. Unlike
//! r_j, the rho_j hold for this segment only. Rounding of the kinematics
//! (~1e-15 m) is covered by the DCC's 1 mm distance tolerance, which is
//! also subtracted here.

use common::collision::distance::{box_box, segment_box};
use common::collision::{CollisionModel, DISTANCE_TOLERANCE_M, PartShape};
use common::msg::{JOINTS, Joints};
use dcc::DynamicCollisionCheck;
use nalgebra::{Isometry3, Point3, Vector3};

use super::SweepBound;

/// What one configuration contributes to a piece test.
#[derive(Debug, Clone)]
pub(crate) struct Sample {
    pub q: Joints,
    /// d'(q) of the whole robot, m.
    pub usable_m: f64,
    /// Per part: its own d'_P(q) and its distance bounds D_j^P(q) (only
    /// j < part frame are meaningful), m. Empty for `RadiusBounds`.
    pub part_usable_m: Vec<f64>,
    pub part_axis_m: Vec<Joints>,
}

/// Certifies joint segments against one collision model.
#[derive(Debug, Clone)]
pub(crate) struct SegmentCertifier {
    model: CollisionModel,
    radii_m: Joints,
    bound: SweepBound,
    depth: u32,
    /// Obstacle inverse poses, so part poses need one product per pair.
    obstacle_inverse: Vec<Isometry3<f64>>,
}

/// Result of certifying one segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Certificate {
    pub certified: bool,
    pub pieces: usize,
}

impl SegmentCertifier {
    pub fn new(model: CollisionModel, bound: SweepBound, depth: u32) -> Self {
        let obstacle_inverse = model.obstacles().iter().map(|o| o.pose.inverse()).collect();
        SegmentCertifier {
            radii_m: model.radius_bounds(),
            model,
            bound,
            depth,
            obstacle_inverse,
        }
    }

    pub fn model(&self) -> &CollisionModel {
        &self.model
    }

    pub fn sample(&self, q: &Joints) -> Sample {
        let usable_m = self.model.usable_distance_m(q);
        if self.bound == SweepBound::RadiusBounds {
            return Sample {
                q: *q,
                usable_m,
                part_usable_m: Vec::new(),
                part_axis_m: Vec::new(),
            };
        }
        let frames = self.model.arm().link_frames(q);
        let parts = self.model.parts();
        let mut part_distance_m = vec![f64::INFINITY; parts.len()];
        for &(pi, oi) in self.model.checked_pairs() {
            let part = &parts[pi];
            let local = self.obstacle_inverse[oi] * frames[part.frame] * part.local;
            let h = &self.model.obstacles()[oi].half_extents_m;
            let d = match &part.shape {
                PartShape::Capsule { a_m, b_m, radius_m } => {
                    segment_box(&(local * a_m), &(local * b_m), h) - radius_m
                }
                PartShape::Cuboid { half_extents_m } => box_box(half_extents_m, &local, h),
            };
            // As in the model: contact is 0, and NaN is a collision.
            let d = if d.is_finite() { d.max(0.0) } else { 0.0 };
            part_distance_m[pi] = part_distance_m[pi].min(d);
        }
        let reduce = self.model.safety_margin_m() + DISTANCE_TOLERANCE_M;
        let part_usable_m = part_distance_m.iter().map(|d| d - reduce).collect();
        let part_axis_m = parts
            .iter()
            .map(|part| {
                let hull: Vec<Point3<f64>> = part
                    .hull_points_m
                    .iter()
                    .map(|p| frames[part.frame] * p)
                    .collect();
                std::array::from_fn(|j| {
                    if j >= part.frame {
                        return 0.0;
                    }
                    let o = Point3::from(frames[j].translation.vector);
                    let z = frames[j].rotation * Vector3::z();
                    let far = hull
                        .iter()
                        .map(|p| z.cross(&(p - o)).norm())
                        .fold(0.0, f64::max);
                    far + part.sweep_radius_m
                })
            })
            .collect();
        Sample {
            q: *q,
            usable_m,
            part_usable_m,
            part_axis_m,
        }
    }

    /// The plain test on one piece (no bisection).
    pub fn piece_passes(&self, a: &Sample, b: &Sample) -> bool {
        // Written so that NaN fails.
        if !(a.usable_m > 0.0 && b.usable_m > 0.0) {
            return false;
        }
        match self.bound {
            SweepBound::RadiusBounds => {
                dcc::segment_is_free(&self.radii_m, &a.q, &b.q, a.usable_m, b.usable_m)
            }
            SweepBound::PerPartSegment => {
                let dq: Joints = std::array::from_fn(|j| (b.q[j] - a.q[j]).abs());
                self.model.parts().iter().enumerate().all(|(pi, part)| {
                    let travel_m = part_travel_bound_m(
                        &dq,
                        &self.radii_m,
                        part.frame.min(JOINTS),
                        &a.part_axis_m[pi],
                        &b.part_axis_m[pi],
                    );
                    travel_m < a.part_usable_m[pi] + b.part_usable_m[pi]
                })
            }
        }
    }

    /// Certifies [qa, qb]: the plain test, else bisection into pieces that
    /// each pass, down to the configured depth.
    pub fn certify(&self, qa: &Joints, qb: &Joints) -> Certificate {
        let (a, b) = (self.sample(qa), self.sample(qb));
        self.certify_samples(&a, &b)
    }

    /// [`Self::certify`] with both ends already sampled.
    pub fn certify_samples(&self, a: &Sample, b: &Sample) -> Certificate {
        self.certify_samples_to_depth(a, b, self.depth)
    }

    /// [`Self::certify_samples`] with its own bisection depth: a query end
    /// near an obstacle (where a controller stopped) needs pieces as short
    /// as its clearance, about log2(sweep / clearance) halvings.
    pub fn certify_samples_to_depth(&self, a: &Sample, b: &Sample, max_depth: u32) -> Certificate {
        let mut done = Certificate {
            certified: false,
            pieces: 0,
        };
        if !(a.usable_m > 0.0 && b.usable_m > 0.0) {
            return done;
        }
        // Left to right: the stack holds the pending right ends with the
        // depth of the piece each closes, so it never exceeds depth + 1.
        let mut left = a.clone();
        let mut stack = vec![(b.clone(), 0_u32)];
        while let Some((right, depth)) = stack.last() {
            done.pieces += 1;
            if self.piece_passes(&left, right) {
                if let Some((next, _)) = stack.pop() {
                    left = next;
                }
                continue;
            }
            if *depth >= max_depth {
                return done;
            }
            let q_mid: Joints = std::array::from_fn(|j| 0.5 * (left.q[j] + right.q[j]));
            let mid = self.sample(&q_mid);
            let free = mid.usable_m > 0.0;
            if !free {
                return done;
            }
            let next_depth = depth + 1;
            if let Some(top) = stack.last_mut() {
                top.1 = next_depth;
            }
            stack.push((mid, next_depth));
        }
        done.certified = true;
        done
    }
}

/// L_P of the module doc for a part moved by joints 0..moved-1, given its
/// axis distances D_j^P at both ends, capped by the DCC's r_j.
pub(crate) fn part_travel_bound_m(
    dq: &Joints,
    radii_m: &Joints,
    moved: usize,
    da_m: &Joints,
    db_m: &Joints,
) -> f64 {
    let mut downstream_m = 0.0;
    for j in (0..moved).rev() {
        let (da, db) = (da_m[j], db_m[j]);
        let rho = (da + downstream_m)
            .min(db + downstream_m)
            .min(0.5 * (da + db + downstream_m))
            .min(radii_m[j]);
        downstream_m += dq[j] * rho;
    }
    downstream_m
}

/// The one-ended L_P for every segment from a box's centre q_c to any q in
/// it: with |dq_j| <= h_j (the box's reach from q_c) and only the centre's
/// axis distances known, rho_j = min(D_j^P(q_c) + S_j, r_j), which grows with
/// every |dq_i|, so L_P(h) bounds L_P(q - q_c) for every q in the box and
/// d'_P(q) >= d'_P(q_c) - L_P(h) (step 3 of the module doc with one end).
pub(crate) fn part_reach_bound_m(
    reach_rad: &Joints,
    radii_m: &Joints,
    moved: usize,
    centre_axis_m: &Joints,
) -> f64 {
    let mut downstream_m = 0.0;
    for j in (0..moved).rev() {
        let rho = (centre_axis_m[j] + downstream_m).min(radii_m[j]);
        downstream_m += reach_rad[j] * rho;
    }
    downstream_m
}

impl SegmentCertifier {
    /// Whether every configuration within `reach_rad` per joint of the
    /// sample's q keeps every part clear by more than the margin: for each
    /// part, [`part_reach_bound_m`] < d'_P(q). `false` for a sample taken
    /// with `RadiusBounds` (no per-part data) or any NaN.
    pub fn box_passes(&self, centre: &Sample, reach_rad: &Joints) -> bool {
        if centre.part_usable_m.len() != self.model.parts().len() {
            return false;
        }
        self.model.parts().iter().enumerate().all(|(pi, part)| {
            let reach_m = part_reach_bound_m(
                reach_rad,
                &self.radii_m,
                part.frame.min(JOINTS),
                &centre.part_axis_m[pi],
            );
            // Written so that NaN fails.
            reach_m < centre.part_usable_m[pi]
        })
    }
}

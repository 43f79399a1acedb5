//! Dynamic visibility check, DVC (thesis 5.5.3, eq. 5.13): certifies that
//! static object points (OBB corners or features, base frame) stay inside
//! the camera's ROI frustum along the joint segment
//! q(t) = qa + t (qb - qa), t in [0, 1], with bisection as in the DCC
//! (5.5.2, 6.6.2, eq. 6.43).
//!
//! # The test
//!
//! For a point p and a frustum plane with inward unit normal n and offset o
//! (fixed in the camera frame, see [`Frustum`]) let s(t) = n . p_c(t) - o,
//! where p_c(t) = cTb(q(t)) p is the point in camera coordinates. A piece
//! [qa, qb] passes when, for every point and every plane,
//! s(qa) > 0, s(qb) > 0 and sweep < s(qa) + s(qb) (eq. 5.13, with the
//! sweep below in the role of l~ and the plane distances in that of d~).
//!
//! # Why it is sound
//!
//! 1. s moves no faster than p_c: the plane is fixed in the camera frame, so
//!    |s(t) - s(t')| = |n . (p_c(t) - p_c(t'))| <= |p_c(t) - p_c(t')|, which
//!    is at most the length of the curve p_c traced between t and t'.
//! 2. The speed of p_c is that of the camera-fixed point passing through p
//!    (a point of the frustum seen as an extension of the arm, as the thesis
//!    puts it), which is the DCC's situation:
//!    |dp_c/dt| = |sum_j dq_j z_j x (p - o_j)| <= sum_j |dq_j| D_j(t), with
//!    dq = qb - qa (constant on the segment), z_j, o_j joint axis j (z axis of
//!    DH frame j-1) and D_j(t) the distance from p to that axis at q(t).
//! 3. Bounding D_j on the segment (the axis moves, p does not): D_j is the
//!    distance from p, expressed in DH frame j-1, to that frame's z axis;
//!    p's coordinates there move only with the upstream joints i < j, at a
//!    speed <= sum_{i<j} |dq_i| D_i, and the distance to a line is
//!    1-Lipschitz. With S_j = sum_{i<j} |dq_i| rho_i, D_j(t) <= D_j(0) + t S_j
//!    and D_j(t) <= D_j(1) + (1 - t) S_j; the smaller of the two never
//!    exceeds their mean, which is constant:
//!    rho_j = min(D_j(0) + S_j, D_j(1) + S_j, (D_j(0) + D_j(1) + S_j) / 2).
//!    D_1 is constant (the base axis does not move), so the recursion starts
//!    exact; D_j(0), D_j(1) come from the kinematics at the two ends.
//! 4. So the curve p_c has length L <= sweep = sum_j rho_j |dq_j|, and for
//!    any t, s(t) >= s(0) - L(0, t) and s(t) >= s(1) - L(t, 1) with
//!    L(0, t) + L(t, 1) = L: adding, 2 s(t) >= s(0) + s(1) - sweep > 0. The
//!    certified margin min_t s(t) >= (s(0) + s(1) - sweep) / 2 is reported.
//!
//! The sweep is per point (each point has its own D_j), not the largest
//! over the object, and the radii are not configuration-independent like the
//! DCC's r_j: they hold for this segment only. Nothing depends on the
//! time-scaling, so a certificate covers the geometric segment however it
//! is timed (e.g. a rest-to-rest quintic). The test uses s - tolerance
//! instead of s to absorb floating-point rounding of the kinematics.
//!
//! # Bisection
//!
//! A piece that fails is halved (thesis 5.5.3) left to right, up to the
//! configured depth. Outcomes: [`DvcOutcome::Certified`]; a proven exit
//! (an end or a bisection point outside: [`DvcOutcome::EndpointOutside`],
//! [`DvcOutcome::LeavesView`]); or [`DvcOutcome::NotCertified`]: nothing is
//! proven about the piece starting at `first_uncertified_t` (conservatism or
//! a real exit), while [0, first_uncertified_t] is certified.

mod frustum;
mod outcome;
mod sweep;
#[cfg(test)]
mod tests;

pub use frustum::{Frustum, FrustumPlane, PLANES, Roi, obb_corners_m};
pub use outcome::{DvcError, DvcOutcome, DvcResult, Margin, SegmentEnd};
pub use sweep::{axis_distance_bounds_m, segment_passes};

use common::msg::{JOINTS, Joints};
use common::robot::ArmModel;
use nalgebra::{Isometry3, Point3, Vector3};

/// Deepest accepted bisection: 2^20 pieces at most.
pub const MAX_BISECTION_DEPTH: u32 = 20;

/// Bisection depth and rounding allowance of the DVC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DvcConfig {
    /// Halvings per piece before giving up (like the DCC's
    /// `bisection_max_depth`); 0 = the plain eq. 5.13 test.
    pub max_depth: u32,
    /// Subtracted from every plane distance before the test, m: covers the
    /// rounding of the kinematics (~1e-15 m at arm scale).
    pub tolerance_m: f64,
}

impl Default for DvcConfig {
    fn default() -> Self {
        DvcConfig {
            max_depth: 12,
            tolerance_m: 1e-9,
        }
    }
}

/// Kinematics of one configuration, per point: plane and axis distances.
struct Sample {
    t: f64,
    q: Joints,
    s_m: Vec<[f64; PLANES]>,
    axis_m: Vec<Joints>,
    /// NaN when any distance is NaN.
    worst: Margin,
}

/// The DVC for one camera, ROI frustum and static object.
#[derive(Debug, Clone, PartialEq)]
pub struct DvcCheck {
    arm: ArmModel,
    e_t_c: Isometry3<f64>,
    frustum: Frustum,
    points_b_m: Vec<Point3<f64>>,
    config: DvcConfig,
}

impl DvcCheck {
    /// `points_b_m` are the object points in the base frame (the object is
    /// static); bTc(q) = fk(q) eTc.
    pub fn new(
        arm: ArmModel,
        e_t_c: Isometry3<f64>,
        frustum: Frustum,
        points_b_m: Vec<Point3<f64>>,
        config: DvcConfig,
    ) -> Result<Self, DvcError> {
        if points_b_m.is_empty() {
            return Err(DvcError::NoPoints);
        }
        for (index, p) in points_b_m.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                let value = [p.x, p.y, p.z];
                return Err(DvcError::NonFinitePoint { index, value });
            }
        }
        let pose = e_t_c.to_homogeneous();
        if !pose.iter().all(|v| v.is_finite()) {
            return Err(DvcError::NonFiniteCameraPose);
        }
        if config.max_depth > MAX_BISECTION_DEPTH {
            let max_depth = config.max_depth;
            return Err(DvcError::DepthTooLarge { max_depth });
        }
        if !(config.tolerance_m.is_finite() && config.tolerance_m >= 0.0) {
            let tolerance_m = config.tolerance_m;
            return Err(DvcError::InvalidTolerance { tolerance_m });
        }
        Ok(DvcCheck {
            arm,
            e_t_c,
            frustum,
            points_b_m,
            config,
        })
    }

    pub fn frustum(&self) -> &Frustum {
        &self.frustum
    }

    pub fn points_b_m(&self) -> &[Point3<f64>] {
        &self.points_b_m
    }

    pub fn config(&self) -> &DvcConfig {
        &self.config
    }

    /// The tightest point and plane at q (a "visible vertex", thesis 5.5.3,
    /// has margin_m > 0).
    pub fn margin(&self, q: &Joints) -> Result<Margin, DvcError> {
        check_finite(q, q)?;
        Ok(self.sample(q, 0.0).worst)
    }

    /// Per point, the sweep bound sum_j rho_j |qb_j - qa_j| of the whole
    /// segment (no bisection), m.
    pub fn sweep_bounds_m(&self, qa: &Joints, qb: &Joints) -> Result<Vec<f64>, DvcError> {
        check_finite(qa, qb)?;
        let (a, b) = (self.sample(qa, 0.0), self.sample(qb, 1.0));
        let dq = joint_steps(&a.q, &b.q);
        Ok((0..self.points_b_m.len())
            .map(|k| axis_distance_bounds_m(&dq, &a.axis_m[k], &b.axis_m[k]).1)
            .collect())
    }

    /// Certifies [qa, qb] by eq. 5.13 with bisection; see the module doc.
    pub fn certify_segment(&self, qa: &Joints, qb: &Joints) -> Result<DvcResult, DvcError> {
        check_finite(qa, qb)?;
        let tol = self.config.tolerance_m;
        let mut left = self.sample(qa, 0.0);
        let end = self.sample(qb, 1.0);
        let mut done = DvcResult {
            outcome: DvcOutcome::NotCertified {
                first_uncertified_t: 0.0,
            },
            min_margin_m: left.worst.margin_m.min(end.worst.margin_m),
            pieces: 0,
        };
        for (which, s) in [(SegmentEnd::A, &left), (SegmentEnd::B, &end)] {
            // Written so that NaN counts as outside.
            let inside = s.worst.margin_m > tol;
            if !inside {
                let (point, plane) = (s.worst.point, s.worst.plane);
                done.outcome = DvcOutcome::EndpointOutside {
                    which,
                    point,
                    plane,
                };
                return Ok(done);
            }
        }
        // Pieces are taken left to right, so a failure bounds the certified
        // prefix. The stack holds the right ends of the pending pieces
        // (nearest on top), each with the depth of the piece it closes: at
        // most max_depth + 1 samples, whatever the number of pieces.
        let mut stack = vec![(end, 0)];
        let mut guaranteed_margin_m = f64::INFINITY;
        while let Some((right, depth)) = stack.last_mut() {
            done.pieces += 1;
            if let Some(g) = self.piece_margin_m(&left, right) {
                guaranteed_margin_m = guaranteed_margin_m.min(g);
                if let Some((next, _)) = stack.pop() {
                    left = next;
                }
                continue;
            }
            let first_uncertified_t = left.t;
            done.outcome = DvcOutcome::NotCertified {
                first_uncertified_t,
            };
            if *depth >= self.config.max_depth {
                return Ok(done);
            }
            let t = 0.5 * (left.t + right.t);
            let mid = self.sample(&lerp(qa, qb, t), t);
            done.min_margin_m = done.min_margin_m.min(mid.worst.margin_m);
            let Margin {
                margin_m,
                point,
                plane,
            } = mid.worst;
            if margin_m <= tol {
                done.outcome = DvcOutcome::LeavesView {
                    t,
                    point,
                    plane,
                    first_uncertified_t,
                };
                return Ok(done);
            }
            if margin_m.is_nan() {
                return Ok(done);
            }
            *depth += 1;
            let depth = *depth;
            stack.push((mid, depth));
        }
        done.outcome = DvcOutcome::Certified {
            guaranteed_margin_m,
        };
        Ok(done)
    }

    /// Eq. 5.13 on one piece: the certified margin (module doc, step 4) when
    /// every point passes for every plane.
    fn piece_margin_m(&self, a: &Sample, b: &Sample) -> Option<f64> {
        let tol = self.config.tolerance_m;
        let dq = joint_steps(&a.q, &b.q);
        let mut margin_m = f64::INFINITY;
        let ends = a.s_m.iter().zip(&b.s_m);
        for ((s_a, s_b), (da, db)) in ends.zip(a.axis_m.iter().zip(&b.axis_m)) {
            let (_, sweep_m) = axis_distance_bounds_m(&dq, da, db);
            for (sa, sb) in s_a.iter().zip(s_b) {
                let (sa, sb) = (sa - tol, sb - tol);
                if !segment_passes(sweep_m, sa, sb) {
                    return None;
                }
                margin_m = margin_m.min(0.5 * (sa + sb - sweep_m));
            }
        }
        Some(margin_m)
    }

    fn sample(&self, q: &Joints, t: f64) -> Sample {
        let frames = self.arm.link_frames(q);
        let c_t_b = (frames[6] * self.e_t_c).inverse();
        // Index j (thesis joint j + 1) turns about the z axis of frames[j].
        let axes: [(Point3<f64>, Vector3<f64>); JOINTS] = std::array::from_fn(|j| {
            let f = &frames[j];
            (
                Point3::from(f.translation.vector),
                f.rotation * Vector3::z(),
            )
        });
        let n = self.points_b_m.len();
        let (mut s_m, mut axis_m) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut worst = Margin {
            margin_m: f64::INFINITY,
            point: 0,
            plane: FrustumPlane::Near,
        };
        for (k, p) in self.points_b_m.iter().enumerate() {
            let s = self.frustum.signed_distances_m(&(c_t_b * p));
            for (plane, &d) in FrustumPlane::ALL.into_iter().zip(&s) {
                // NaN sticks: it must not look like a margin.
                if d < worst.margin_m || (d.is_nan() && !worst.margin_m.is_nan()) {
                    worst = Margin {
                        margin_m: d,
                        point: k,
                        plane,
                    };
                }
            }
            s_m.push(s);
            axis_m.push(std::array::from_fn(|j| {
                let (o, z) = &axes[j];
                z.cross(&(p - o)).norm()
            }));
        }
        Sample {
            t,
            q: *q,
            s_m,
            axis_m,
            worst,
        }
    }
}

fn check_finite(qa: &Joints, qb: &Joints) -> Result<(), DvcError> {
    for (which, q) in [(SegmentEnd::A, qa), (SegmentEnd::B, qb)] {
        if let Some(joint) = (0..JOINTS).find(|&j| !q[j].is_finite()) {
            let value = q[joint];
            return Err(DvcError::NonFiniteJoints {
                which,
                joint,
                value,
            });
        }
    }
    if let Some(joint) = (0..JOINTS).find(|&j| !(qb[j] - qa[j]).is_finite()) {
        let (which, value) = (SegmentEnd::B, qb[joint]);
        return Err(DvcError::NonFiniteJoints {
            which,
            joint,
            value,
        });
    }
    Ok(())
}

fn joint_steps(a: &Joints, b: &Joints) -> Joints {
    std::array::from_fn(|j| (b[j] - a[j]).abs())
}

fn lerp(a: &Joints, b: &Joints, t: f64) -> Joints {
    std::array::from_fn(|j| a[j] + t * (b[j] - a[j]))
}

//! TRUE clearance: the robot-obstacle distance of the simulated world, and the
//! independent oracle the collision tests judge the controller side by.
//!
//! The geometry (parts, obstacles, checked pairs, kinematics) is the one a
//! `CollisionModel` was built from; the distances are computed here by
//! closed-form feature enumeration ([`primitives`]), with code that shares
//! nothing with `common::collision::distance`. So the controller side (dcc)
//! and the truth side (`sim/truth`, the summary's `min_true_clearance_m`)
//! cannot share one distance bug.

pub mod primitives;

use common::collision::{CollisionModel, PartShape};
use common::msg::Joints;
use common::robot::ArmModel;
use nalgebra::{Isometry3, Point3, Vector3};

use primitives::{box_box, point_box_sq, segment_box};

#[derive(Debug, Clone)]
enum Core {
    Segment {
        a: Point3<f64>,
        b: Point3<f64>,
        radius_m: f64,
    },
    Cuboid {
        half_m: Vector3<f64>,
    },
}

#[derive(Debug, Clone)]
struct Part {
    frame: usize,
    local: Isometry3<f64>,
    core: Core,
    /// Bounding sphere of the part about `local`'s origin, m.
    bound_m: f64,
}

#[derive(Debug, Clone)]
struct ObstacleBox {
    inverse_pose: Isometry3<f64>,
    half_m: Vector3<f64>,
}

/// The closest part/obstacle pair: distance (m, 0 = contact) and indices into
/// the model's `parts()` and `obstacles()`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    pub distance_m: f64,
    pub part: usize,
    pub obstacle: usize,
}

/// Exact robot-obstacle distance on a collision model's geometry.
#[derive(Debug, Clone)]
pub struct TrueClearance {
    arm: ArmModel,
    parts: Vec<Part>,
    obstacles: Vec<ObstacleBox>,
    pairs: Vec<(usize, usize)>,
}

impl TrueClearance {
    /// The oracle on `model`'s geometry and checked pairs.
    pub fn new(model: &CollisionModel) -> Self {
        let parts = model
            .parts()
            .iter()
            .map(|p| {
                let (core, bound_m) = match &p.shape {
                    PartShape::Capsule { a_m, b_m, radius_m } => (
                        Core::Segment {
                            a: *a_m,
                            b: *b_m,
                            radius_m: *radius_m,
                        },
                        a_m.coords.norm().max(b_m.coords.norm()) + radius_m,
                    ),
                    PartShape::Cuboid { half_extents_m } => (
                        Core::Cuboid {
                            half_m: *half_extents_m,
                        },
                        half_extents_m.norm(),
                    ),
                };
                Part {
                    frame: p.frame,
                    local: p.local,
                    core,
                    bound_m,
                }
            })
            .collect();
        let obstacles = model
            .obstacles()
            .iter()
            .map(|o| ObstacleBox {
                inverse_pose: o.pose.inverse(),
                half_m: o.half_extents_m,
            })
            .collect();
        TrueClearance {
            arm: model.arm().clone(),
            parts,
            obstacles,
            pairs: model.checked_pairs().to_vec(),
        }
    }

    /// The distance, m: 0 when touching or penetrating, and 0 for a
    /// non-finite q; infinite when no pair is checked.
    pub fn distance(&self, q: &Joints) -> f64 {
        self.closest(q).map_or(f64::INFINITY, |c| c.distance_m)
    }

    /// The closest checked pair at q; `None` when no pair is checked.
    pub fn closest(&self, q: &Joints) -> Option<Closest> {
        let first = *self.pairs.first()?;
        if !q.iter().all(|v| v.is_finite()) {
            return Some(Closest {
                distance_m: 0.0,
                part: first.0,
                obstacle: first.1,
            });
        }
        let frames = self.arm.link_frames(q);
        let poses: Vec<Isometry3<f64>> = self
            .parts
            .iter()
            .map(|p| frames[p.frame] * p.local)
            .collect();
        let mut best: Option<Closest> = None;
        for &(pi, oi) in &self.pairs {
            let part = &self.parts[pi];
            let obstacle = &self.obstacles[oi];
            let in_obstacle = obstacle.inverse_pose * poses[pi];
            // A pair whose bounding sphere is farther than the best cannot win.
            let lower_m = point_box_sq(
                &Point3::from(in_obstacle.translation.vector),
                &obstacle.half_m,
            )
            .sqrt()
                - part.bound_m;
            if best.is_some_and(|b| lower_m >= b.distance_m) {
                continue;
            }
            let d = match &part.core {
                Core::Segment { a, b, radius_m } => {
                    segment_box(&(in_obstacle * a), &(in_obstacle * b), &obstacle.half_m) - radius_m
                }
                Core::Cuboid { half_m } => box_box(half_m, &in_obstacle, &obstacle.half_m),
            };
            let d = d.max(0.0);
            if best.is_none_or(|b| d < b.distance_m) {
                best = Some(Closest {
                    distance_m: d,
                    part: pi,
                    obstacle: oi,
                });
            }
        }
        best
    }
}

#[cfg(test)]
mod tests;

//! Robot parts and obstacles; the distance d(q) of eq. 6.43.

use crate::config::CollisionConfig;
use crate::geometry::pose_from_spec;
use crate::msg::Joints;
use crate::robot::ArmModel;
use nalgebra::{Isometry3, Point3, Vector3};

use super::CollisionModelError as DccError;
use super::distance::{box_box, segment_box};
use super::radius::radius_bounds_m;

/// Subtracted from every distance before it is used in eq. 6.43. The
/// distances are exact in f64 now (they were parry's f32 GJK when this was
/// chosen); the millimetre stays as an allowance for the rounding of the
/// kinematics and of the measured geometry, and is not spent on speed.
pub const DISTANCE_TOLERANCE_M: f64 = 1e-3;

/// Number of DH frames a part can be fixed in.
const LINK_FRAMES: usize = 7;

/// A robot part's core shape in the part frame `local`. A capsule is queried
/// as its segment's distance minus the radius.
#[derive(Debug, Clone, PartialEq)]
pub enum PartShape {
    Capsule {
        a_m: Point3<f64>,
        b_m: Point3<f64>,
        radius_m: f64,
    },
    Cuboid {
        half_extents_m: Vector3<f64>,
    },
}

/// A robot part fixed in DH frame `frame` at `local` (frame-to-part).
#[derive(Debug, Clone)]
pub struct RobotPart {
    pub name: String,
    pub frame: usize,
    pub local: Isometry3<f64>,
    pub shape: PartShape,
    /// Vertices of the part's core in the link frame; the part is their convex
    /// hull swept by `sweep_radius_m` (capsule: 2 ends + radius; box: 8 corners).
    pub hull_points_m: Vec<Point3<f64>>,
    pub sweep_radius_m: f64,
}

impl RobotPart {
    /// Radius of a sphere about the part frame's origin that holds the part.
    fn bounding_radius_m(&self) -> f64 {
        let far = self
            .hull_points_m
            .iter()
            .map(|p| (self.local.inverse() * p).coords.norm())
            .fold(0.0, f64::max);
        far + self.sweep_radius_m
    }
}

/// An obstacle box in the base frame.
#[derive(Debug, Clone)]
pub struct Obstacle {
    pub name: String,
    pub pose: Isometry3<f64>,
    pub half_extents_m: Vector3<f64>,
    inverse_pose: Isometry3<f64>,
}

/// The closest robot part / obstacle pair at one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceReport {
    /// Distance, m; 0 when touching or penetrating (never negative).
    pub distance_m: f64,
    pub part: String,
    pub obstacle: String,
}

/// Robot and obstacle geometry, the radius bounds r_j and the DCC settings.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    arm: ArmModel,
    parts: Vec<RobotPart>,
    obstacles: Vec<Obstacle>,
    /// (part, obstacle) index pairs that are checked.
    pairs: Vec<(usize, usize)>,
    /// Per part, `bounding_radius_m`: culls pairs that cannot be the closest.
    part_bounds_m: Vec<f64>,
    radii_m: Joints,
    margin_m: f64,
    max_depth: u32,
    refine_steps: u32,
}

fn positive(name: &str, values: &[f64]) -> Result<(), DccError> {
    if values.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Ok(());
    }
    Err(DccError::BadSize {
        name: name.to_string(),
    })
}

fn parse_pose(name: &str, spec: &crate::config::PoseSpec) -> Result<Isometry3<f64>, DccError> {
    pose_from_spec(spec.xyz_m, &spec.rot_deg).map_err(|e| DccError::BadPose {
        name: name.to_string(),
        message: e.to_string(),
    })
}

fn check_frame(name: &str, frame: usize) -> Result<(), DccError> {
    if frame < LINK_FRAMES {
        return Ok(());
    }
    Err(DccError::BadFrame {
        name: name.to_string(),
        frame,
    })
}

fn box_corners(local: &Isometry3<f64>, half: &Vector3<f64>) -> Vec<Point3<f64>> {
    (0..8)
        .map(|i| {
            let s = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
            local * Point3::new(s(1) * half.x, s(2) * half.y, s(4) * half.z)
        })
        .collect()
}

fn build_parts(cfg: &CollisionConfig) -> Result<Vec<RobotPart>, DccError> {
    let mut parts = Vec::new();
    for c in &cfg.capsules {
        check_frame(&c.name, c.frame)?;
        positive(&c.name, &[c.radius_m])?;
        let a = Point3::from(c.a_m);
        let b = Point3::from(c.b_m);
        if !a
            .coords
            .iter()
            .chain(b.coords.iter())
            .all(|v| v.is_finite())
        {
            return Err(DccError::BadSize {
                name: c.name.clone(),
            });
        }
        parts.push(RobotPart {
            name: c.name.clone(),
            frame: c.frame,
            local: Isometry3::identity(),
            shape: PartShape::Capsule {
                a_m: a,
                b_m: b,
                radius_m: c.radius_m,
            },
            hull_points_m: vec![a, b],
            sweep_radius_m: c.radius_m,
        });
    }
    for b in &cfg.robot_boxes {
        check_frame(&b.name, b.frame)?;
        positive(&b.name, &b.size_m)?;
        let local = parse_pose(&b.name, &b.pose)?;
        let half = Vector3::from(b.size_m) / 2.0;
        parts.push(RobotPart {
            name: b.name.clone(),
            frame: b.frame,
            local,
            shape: PartShape::Cuboid {
                half_extents_m: half,
            },
            hull_points_m: box_corners(&local, &half),
            sweep_radius_m: 0.0,
        });
    }
    Ok(parts)
}

impl CollisionModel {
    /// Builds the shapes of `cfg` on the CRS A465 of docs/DESIGN.md §5 (kinematics).
    pub fn new(cfg: &CollisionConfig) -> Result<Self, DccError> {
        Self::with_arm(cfg, ArmModel::crs_a465())
    }

    /// Builds the shapes of `cfg` on the kinematics `arm`.
    pub fn with_arm(cfg: &CollisionConfig, arm: ArmModel) -> Result<Self, DccError> {
        let parts = build_parts(cfg)?;
        let mut obstacles = Vec::new();
        let mut pairs = Vec::new();
        for (oi, o) in cfg.obstacles.iter().enumerate() {
            positive(&o.name, &o.size_m)?;
            let half_extents_m = Vector3::from(o.size_m) / 2.0;
            for part in &o.excluded_parts {
                if !parts.iter().any(|p| &p.name == part) {
                    return Err(DccError::UnknownPart {
                        obstacle: o.name.clone(),
                        part: part.clone(),
                    });
                }
            }
            for (pi, p) in parts.iter().enumerate() {
                if !o.excluded_parts.contains(&p.name) {
                    pairs.push((pi, oi));
                }
            }
            let pose = parse_pose(&o.name, &o.pose)?;
            obstacles.push(Obstacle {
                name: o.name.clone(),
                pose,
                inverse_pose: pose.inverse(),
                half_extents_m,
            });
        }
        let radii_m = radius_bounds_m(&arm, &parts);
        let part_bounds_m = parts.iter().map(RobotPart::bounding_radius_m).collect();
        Ok(CollisionModel {
            arm,
            parts,
            part_bounds_m,
            obstacles,
            pairs,
            radii_m,
            margin_m: cfg.safety_margin_m,
            max_depth: cfg.bisection_max_depth,
            refine_steps: cfg.bisection_refine_steps,
        })
    }

    /// Per-joint radius bounds r_j, m (eq. 6.40): see the `radius` module.
    pub fn radius_bounds(&self) -> Joints {
        self.radii_m
    }

    /// The safety margin the DCC keeps, m.
    pub fn safety_margin_m(&self) -> f64 {
        self.margin_m
    }

    /// Obstacle boxes: name, centre pose in the base frame, half extents (m).
    pub fn obstacle_boxes(&self) -> impl Iterator<Item = (&str, &Isometry3<f64>, &Vector3<f64>)> {
        self.obstacles
            .iter()
            .map(|o| (o.name.as_str(), &o.pose, &o.half_extents_m))
    }

    /// Robot parts (capsule cores and flange boxes) in their link frames.
    pub fn parts(&self) -> &[RobotPart] {
        &self.parts
    }

    /// Obstacle boxes in the base frame.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Halvings the DCC bisection tries before giving up (6.6.2).
    pub fn bisection_max_depth(&self) -> u32 {
        self.max_depth
    }

    /// Refinement steps between the passing and failing fractions.
    pub fn bisection_refine_steps(&self) -> u32 {
        self.refine_steps
    }

    /// The (part, obstacle) index pairs d(q) checks: every pair but the
    /// obstacles' `excluded_parts`.
    pub fn checked_pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// The arm whose kinematics place the parts.
    pub fn arm(&self) -> &ArmModel {
        &self.arm
    }

    /// d(q): minimum distance between any checked robot part and obstacle, m
    /// (exact: see the `distance` module). Zero when touching or penetrating;
    /// also zero for a non-finite q (treated as a collision). Infinite when
    /// nothing is checked.
    pub fn distance(&self, q: &Joints) -> f64 {
        self.closest(q).map_or(f64::INFINITY, |(d, _, _)| d)
    }

    /// d(q) with the closest part and obstacle; `None` when no pair is checked.
    pub fn clearance_report(&self, q: &Joints) -> Option<ClearanceReport> {
        self.closest(q).map(|(distance_m, pi, oi)| ClearanceReport {
            distance_m,
            part: self.parts[pi].name.clone(),
            obstacle: self.obstacles[oi].name.clone(),
        })
    }

    /// Distance of part `pi` posed by `part_in_obstacle` to obstacle `oi`.
    fn pair_distance_m(&self, pi: usize, oi: usize, part_in_obstacle: &Isometry3<f64>) -> f64 {
        let h = &self.obstacles[oi].half_extents_m;
        match &self.parts[pi].shape {
            PartShape::Capsule { a_m, b_m, radius_m } => {
                segment_box(&(part_in_obstacle * a_m), &(part_in_obstacle * b_m), h) - radius_m
            }
            PartShape::Cuboid { half_extents_m } => box_box(half_extents_m, part_in_obstacle, h),
        }
    }

    fn closest(&self, q: &Joints) -> Option<(f64, usize, usize)> {
        let &(p0, o0) = self.pairs.first()?;
        if !q.iter().all(|v| v.is_finite()) {
            return Some((0.0, p0, o0));
        }
        let frames = self.arm.link_frames(q);
        let poses: Vec<_> = self
            .parts
            .iter()
            .map(|p| frames[p.frame] * p.local)
            .collect();
        // Lower bound per pair (the part's bounding sphere against the box),
        // then exact distances in increasing bound until no bound can win.
        let mut candidates: Vec<(f64, usize, usize, Isometry3<f64>)> = self
            .pairs
            .iter()
            .map(|&(pi, oi)| {
                let o = &self.obstacles[oi];
                let local = o.inverse_pose * poses[pi];
                let centre = local.translation.vector;
                let outside = (centre.abs() - o.half_extents_m).map(|v| v.max(0.0));
                (outside.norm() - self.part_bounds_m[pi], pi, oi, local)
            })
            .collect();
        candidates.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut best: Option<(f64, usize, usize)> = None;
        for (lower_m, pi, oi, local) in &candidates {
            if best.is_some_and(|(b, _, _)| *lower_m >= b) {
                break;
            }
            let d = self.pair_distance_m(*pi, *oi, local);
            let d = if d.is_finite() { d.max(0.0) } else { 0.0 };
            if best.is_none_or(|(b, _, _)| d < b) {
                best = Some((d, *pi, *oi));
            }
        }
        best
    }
}

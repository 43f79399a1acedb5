//! Robot parts and obstacles as parry3d shapes; the distance d(q) of eq. 6.43.

use crate::config::CollisionConfig;
use crate::geometry::pose_from_spec;
use crate::msg::Joints;
use crate::robot::ArmModel;
use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::Pose;
use parry3d::query;
use parry3d::shape::{Cuboid, Segment, Shape};

use super::CollisionModelError as DccError;
use super::convert::{point_to_vector, to_pose, to_vector};
use super::radius::radius_bounds_m;

/// Subtracted from every parry distance before it is used in eq. 6.43: parry
/// works in f32 (about 1e-7 m at arm scale) and GJK stops at a tolerance.
pub const DISTANCE_TOLERANCE_M: f64 = 1e-3;

/// Number of DH frames a part can be fixed in.
const LINK_FRAMES: usize = 7;

/// A robot part's core shape in its link frame. A capsule is its segment,
/// queried as segment distance minus radius: parry's GJK on the rounded
/// capsule overestimated distances by up to 4 mm here (tests).
#[derive(Debug, Clone)]
pub enum PartShape {
    Capsule(Segment),
    Cuboid(Cuboid),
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
    fn as_shape(&self) -> &dyn Shape {
        match &self.shape {
            PartShape::Capsule(c) => c,
            PartShape::Cuboid(c) => c,
        }
    }
}

/// An obstacle box in the base frame.
#[derive(Debug, Clone)]
pub struct Obstacle {
    pub name: String,
    pub pose: Isometry3<f64>,
    pub half_extents_m: Vector3<f64>,
    parry_pose: Pose,
    cuboid: Cuboid,
}

/// The closest robot part / obstacle pair at one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceReport {
    /// Parry distance, m; 0 when touching or penetrating (never negative).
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
        let shape = Segment::new(point_to_vector(&a), point_to_vector(&b));
        parts.push(RobotPart {
            name: c.name.clone(),
            frame: c.frame,
            local: Isometry3::identity(),
            shape: PartShape::Capsule(shape),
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
            shape: PartShape::Cuboid(Cuboid::new(to_vector(&half))),
            hull_points_m: box_corners(&local, &half),
            sweep_radius_m: 0.0,
        });
    }
    Ok(parts)
}

impl CollisionModel {
    /// Builds the shapes of `cfg` on the CRS A465 of DESIGN §7.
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
                parry_pose: to_pose(&pose),
                half_extents_m,
                cuboid: Cuboid::new(to_vector(&half_extents_m)),
            });
        }
        let radii_m = radius_bounds_m(&arm, &parts);
        Ok(CollisionModel {
            arm,
            parts,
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

    /// The arm whose kinematics place the parts.
    pub fn arm(&self) -> &ArmModel {
        &self.arm
    }

    /// d(q): minimum distance between any checked robot part and obstacle, m.
    /// Zero when touching or penetrating (parry's distance, never negative);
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

    fn closest(&self, q: &Joints) -> Option<(f64, usize, usize)> {
        let frames = self.arm.link_frames(q);
        let poses: Vec<_> = self
            .parts
            .iter()
            .map(|p| to_pose(&(frames[p.frame] * p.local)))
            .collect();
        let mut best: Option<(f64, usize, usize)> = None;
        for &(pi, oi) in &self.pairs {
            let o = &self.obstacles[oi];
            let d = query::distance(
                &poses[pi],
                self.parts[pi].as_shape(),
                &o.parry_pose,
                &o.cuboid,
            )
            // Unsupported pairs cannot occur (capsule/cuboid vs cuboid); if they
            // did, a zero distance keeps the robot still.
            .map_or(0.0, |s| {
                f64::from(s.distance) - self.parts[pi].sweep_radius_m
            });
            let d = if d.is_finite() { d.max(0.0) } else { 0.0 };
            if best.is_none_or(|(b, _, _)| d < b) {
                best = Some((d, pi, oi));
            }
        }
        best
    }
}

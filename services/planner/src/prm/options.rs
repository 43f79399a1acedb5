//! Settings, counts and errors of the roadmap.

use common::collision::CollisionModelError;
use common::msg::JOINTS;
use dcc::JointBox;
use thiserror::Error;

use crate::dvc::DvcError;

/// Deepest accepted edge bisection: 2^16 pieces at most per edge.
pub const MAX_EDGE_BISECTION_DEPTH: u32 = 16;

/// The joint-space distance used for neighbours, the edge length limit and
/// the search costs (thesis 5.5: "edges weighted by joint-space distance or
/// some other metric").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointMetric {
    /// ||qb - qa||_2, rad.
    EuclideanRad { max_edge_rad: f64 },
    /// sum_j r_j |qb_j - qa_j|, m: the DCC's own sweep bound (left side of
    /// eq. 6.43), an upper bound on how far any robot point travels. It
    /// weighs the base joints by their long lever arms and the wrist by its
    /// short ones, so "near" means "little Cartesian motion".
    SweepWeightedM { max_edge_m: f64 },
}

/// Which travel bound the collision certificate of a segment uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepBound {
    /// Eq. 6.43 as the DCC runs it: configuration-independent r_j against
    /// the smallest distance of the whole robot.
    RadiusBounds,
    /// The per-part, per-segment bound of `prm::sweep` (proof there):
    /// tighter, and each part is held against its own distance.
    PerPartSegment,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrmOptions {
    /// Uniform samples tried inside the joint limits (thesis 5.5.1).
    pub vertex_samples: usize,
    /// k of the k nearest neighbours each vertex tries to connect to.
    pub neighbours: usize,
    /// Roadmap vertices start and goal try to connect to at query time.
    pub connect_neighbours: usize,
    pub metric: JointMetric,
    /// Halvings of an edge that fails the plain test (thesis 5.5.2); an
    /// edge is kept only when every piece passes.
    pub bisection_depth: u32,
    pub bound: SweepBound,
    /// Where vertices are sampled: uniformly in this box intersected with
    /// the joint limits (5.5.1), e.g. around a task; `None`: the limits.
    pub region: Option<JointBox>,
}

impl Default for PrmOptions {
    fn default() -> Self {
        PrmOptions {
            vertex_samples: 400,
            neighbours: 10,
            connect_neighbours: 10,
            metric: JointMetric::SweepWeightedM { max_edge_m: 0.6 },
            bisection_depth: 6,
            bound: SweepBound::RadiusBounds,
            region: None,
        }
    }
}

impl PrmOptions {
    pub(crate) fn validate(&self) -> Result<(), PrmError> {
        let length = match self.metric {
            JointMetric::EuclideanRad { max_edge_rad } => max_edge_rad,
            JointMetric::SweepWeightedM { max_edge_m } => max_edge_m,
        };
        if !(length.is_finite() && length > 0.0) {
            return Err(PrmError::InvalidEdgeLength { length });
        }
        if self.bisection_depth > MAX_EDGE_BISECTION_DEPTH {
            let depth = self.bisection_depth;
            return Err(PrmError::DepthTooLarge { depth });
        }
        if let Some(region) = &self.region {
            let ordered = (0..JOINTS).all(|j| {
                let (lo, hi) = (region.lower_rad[j], region.upper_rad[j]);
                lo.is_finite() && hi.is_finite() && lo <= hi
            });
            if !ordered {
                return Err(PrmError::InvalidRegion { region: *region });
            }
        }
        Ok(())
    }

    pub(crate) fn max_edge(&self) -> f64 {
        match self.metric {
            JointMetric::EuclideanRad { max_edge_rad } => max_edge_rad,
            JointMetric::SweepWeightedM { max_edge_m } => max_edge_m,
        }
    }
}

/// What building the roadmap did (for the benchmark).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BuildStats {
    pub vertices_tried: usize,
    pub vertices_kept: usize,
    /// Distinct vertex pairs tested (each pair once).
    pub edges_tried: usize,
    pub edges_certified: usize,
    /// Eq. 6.43 tests over all edges, bisection pieces included.
    pub pieces_tested: usize,
}

/// What one query did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct QueryStats {
    /// Start and goal connection segments tested by the DCC.
    pub connections_tried: usize,
    pub start_links: usize,
    pub goal_links: usize,
    /// Edges the search relaxed that the DVC was asked about (cached).
    pub dvc_checks: usize,
    pub dvc_certified: usize,
    /// Roadmap waypoints the shortcutting removed.
    pub shortcut_removed: usize,
    /// Vertices added for this query only ([`super::Roadmap::query_with`]).
    pub extra_vertices: usize,
}

/// Which end of a query.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QueryEnd {
    Start,
    Goal,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum PrmError {
    #[error("maximum edge length {length}: expected a finite positive number")]
    InvalidEdgeLength { length: f64 },
    #[error("edge bisection depth {depth}: expected at most {MAX_EDGE_BISECTION_DEPTH}")]
    DepthTooLarge { depth: u32 },
    #[error("sampling region {region:?}: expected finite bounds with lower <= upper, rad")]
    InvalidRegion { region: JointBox },
    #[error("sampling region does not meet the joint limits at joint {joint} (0-based)")]
    EmptyRegion { joint: usize },
    #[error("collision model: {0}")]
    Collision(#[from] CollisionModelError),
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum QueryError {
    #[error("{which:?} joint {joint} (0-based) is {value}: expected a finite angle, rad")]
    NonFinite {
        which: QueryEnd,
        joint: usize,
        value: f64,
    },
    #[error("{which:?} joint {joint} (0-based) = {value_rad} rad is outside the joint limits")]
    OutOfLimits {
        which: QueryEnd,
        joint: usize,
        value_rad: f64,
    },
    #[error("{which:?} is in collision: usable distance {usable_distance_m} m <= 0")]
    InCollision {
        which: QueryEnd,
        usable_distance_m: f64,
    },
    #[error("{which:?} is not a visible vertex: DVC margin {margin_m} m <= tolerance")]
    NotVisible { which: QueryEnd, margin_m: f64 },
    #[error(
        "no certified path on the roadmap ({vertices} vertices, {edges} edges; start links {start_links}, goal links {goal_links})"
    )]
    NoPath {
        vertices: usize,
        edges: usize,
        start_links: usize,
        goal_links: usize,
    },
    #[error("the visibility check's arm differs from the roadmap's")]
    ArmMismatch,
    #[error("DVC: {0}")]
    Dvc(#[from] DvcError),
}

//! Probabilistic roadmap of a static workspace (thesis 5.5, Fig. 5.5):
//! vertices are collision-free configurations sampled uniformly inside the
//! joint limits (5.5.1), edges are linear joint segments certified
//! collision-free by the dynamic collision check (5.5.2, eq. 6.43), and a
//! query searches the graph weighted by joint-space distance.
//!
//! The roadmap captures the robot and the obstacles only, so it is built
//! once and reused. Visibility (5.5.3) depends on the object pose, so it is
//! checked per query: an edge the search relaxes is given to the DVC
//! (eq. 5.13) and the answer cached for that query only.
//!
//! Certification is sound, not complete: an edge is kept only when every
//! piece of its bisection passes the test, so every configuration on it
//! keeps the safety margin on the model. [`SweepBound::PerPartSegment`]
//! trades the DCC's configuration-independent r_j for a per-segment bound
//! (proof in `sweep`) that refuses fewer free edges.

mod metric;
mod options;
mod query;
mod shortcut;
pub(crate) mod sweep;
#[cfg(test)]
mod tests;

pub use metric::Metric;
pub use options::{
    BuildStats, JointMetric, MAX_EDGE_BISECTION_DEPTH, PrmError, PrmOptions, QueryEnd, QueryError,
    QueryStats, SweepBound,
};
pub use query::{PlannedPath, VisibilityRequirement};

use common::collision::CollisionModel;
use common::msg::{JOINTS, Joints};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::BTreeSet;

use sweep::SegmentCertifier;

/// One certified edge: vertex indices (smaller first) and its metric length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    pub a: usize,
    pub b: usize,
    pub length: f64,
}

/// The roadmap: collision-certified vertices and edges of one workspace.
#[derive(Debug, Clone)]
pub struct Roadmap {
    certifier: SegmentCertifier,
    options: PrmOptions,
    metric: Metric,
    vertices: Vec<Joints>,
    edges: Vec<Edge>,
    /// Per vertex: (neighbour, edge length).
    adjacency: Vec<Vec<(usize, f64)>>,
    stats: BuildStats,
}

impl Roadmap {
    /// Samples `options.vertex_samples` configurations uniformly in the
    /// arm's joint limits from `seed` (same seed, same roadmap), keeps those
    /// with a positive usable distance d'(q), and links each to its
    /// `options.neighbours` nearest kept vertices within the maximum edge
    /// length, keeping the links the certificate proves free.
    pub fn build(
        model: &CollisionModel,
        options: &PrmOptions,
        seed: u64,
    ) -> Result<Self, PrmError> {
        options.validate()?;
        let certifier =
            SegmentCertifier::new(model.clone(), options.bound, options.bisection_depth);
        let metric = Metric::new(&options.metric, &model.radius_bounds());
        let limits = *model.arm().limits();
        let (mut lower, mut upper) = (limits.q_min_rad, limits.q_max_rad);
        if let Some(region) = &options.region {
            for j in 0..JOINTS {
                lower[j] = lower[j].max(region.lower_rad[j]);
                upper[j] = upper[j].min(region.upper_rad[j]);
                if lower[j] > upper[j] {
                    return Err(PrmError::EmptyRegion { joint: j });
                }
            }
        }
        let mut rng = StdRng::seed_from_u64(seed);
        let mut stats = BuildStats::default();
        let mut samples = Vec::new();
        for _ in 0..options.vertex_samples {
            stats.vertices_tried += 1;
            let q: Joints = std::array::from_fn(|j| rng.random_range(lower[j]..=upper[j]));
            let sample = certifier.sample(&q);
            // Written so that NaN is refused.
            if sample.usable_m > 0.0 {
                samples.push(sample);
            }
        }
        stats.vertices_kept = samples.len();
        let vertices: Vec<Joints> = samples.iter().map(|s| s.q).collect();
        let max_edge = options.max_edge();
        let mut pairs = BTreeSet::new();
        for (i, q) in vertices.iter().enumerate() {
            for (j, _) in metric
                .nearest(&vertices, q, max_edge)
                .into_iter()
                .filter(|&(j, _)| j != i)
                .take(options.neighbours)
            {
                pairs.insert((i.min(j), i.max(j)));
            }
        }
        let mut edges = Vec::new();
        let mut adjacency = vec![Vec::new(); vertices.len()];
        for (a, b) in pairs {
            stats.edges_tried += 1;
            let certificate = certifier.certify_samples(&samples[a], &samples[b]);
            stats.pieces_tested += certificate.pieces;
            if certificate.certified {
                let length = metric.distance(&vertices[a], &vertices[b]);
                edges.push(Edge { a, b, length });
                adjacency[a].push((b, length));
                adjacency[b].push((a, length));
            }
        }
        stats.edges_certified = edges.len();
        tracing::debug!(?stats, "roadmap built");
        Ok(Roadmap {
            certifier,
            options: *options,
            metric,
            vertices,
            edges,
            adjacency,
            stats,
        })
    }

    pub fn vertices(&self) -> &[Joints] {
        &self.vertices
    }

    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    pub fn stats(&self) -> &BuildStats {
        &self.stats
    }

    pub fn options(&self) -> &PrmOptions {
        &self.options
    }

    pub fn metric(&self) -> &Metric {
        &self.metric
    }

    pub fn collision_model(&self) -> &CollisionModel {
        self.certifier.model()
    }

    /// The roadmap's collision certificate for any segment (the same test
    /// its edges passed): for checking a path, or a segment of another
    /// planner.
    pub fn segment_certified(&self, qa: &Joints, qb: &Joints) -> bool {
        self.certifier.certify(qa, qb).certified
    }

    /// [`Self::segment_certified`] with the deepest bisection, as the links
    /// of query ends and shortcuts are certified (ends near obstacles).
    pub fn segment_certified_deep(&self, qa: &Joints, qb: &Joints) -> bool {
        let (a, b) = (self.certifier.sample(qa), self.certifier.sample(qb));
        self.certifier
            .certify_samples_to_depth(&a, &b, MAX_EDGE_BISECTION_DEPTH)
            .certified
    }
}

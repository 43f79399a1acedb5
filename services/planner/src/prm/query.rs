//! Roadmap queries: connect start and goal, search with A* (thesis 5.5
//! uses Dijkstra; A* with the metric itself as heuristic returns an equally
//! short path, since the metric obeys the triangle inequality, and relaxes
//! fewer edges, which matters when each relaxation costs a DVC call).

use common::msg::{JOINTS, Joints};
use std::collections::HashMap;

use super::sweep::Sample;
use super::{QueryEnd, QueryError, QueryStats, Roadmap};
use crate::dvc::{DvcCheck, DvcError};

/// Search costs are integers (A* needs `Ord`): metric units times this.
const COST_SCALE: f64 = 1e9;
/// Candidate vertices tried per connection, as a multiple of
/// `connect_neighbours`: bounds the work when the nearest ones are blocked.
const CONNECT_TRIES_FACTOR: usize = 4;

/// Whether the plan must keep the object in view (thesis 5.5.3).
#[derive(Debug, Clone, Copy)]
pub enum VisibilityRequirement<'a> {
    /// Collision and joint limits only.
    Ignore,
    /// Every segment must also pass this DVC (object points, ROI frustum).
    KeepInView(&'a DvcCheck),
}

/// A certified path: every consecutive pair of waypoints passed the
/// roadmap's collision certificate (and the DVC when asked).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// q_start, roadmap vertices..., q_goal, rad.
    pub waypoints_rad: Vec<Joints>,
    /// Roadmap indices of the inner waypoints.
    pub vertex_indices: Vec<usize>,
    /// Sum of the segments' metric lengths (rad or m, see `JointMetric`).
    pub length: f64,
    pub stats: QueryStats,
}

impl Roadmap {
    /// Connects `start` and `goal` to their nearest certifiable vertices
    /// (and to each other), then searches the roadmap. With
    /// [`VisibilityRequirement::KeepInView`] every edge the search relaxes is
    /// also certified by the DVC, lazily and cached for this query only.
    pub fn query(
        &self,
        start: &Joints,
        goal: &Joints,
        visibility: &VisibilityRequirement<'_>,
    ) -> Result<PlannedPath, QueryError> {
        let start_sample = self.endpoint(start, QueryEnd::Start, visibility)?;
        let goal_sample = self.endpoint(goal, QueryEnd::Goal, visibility)?;
        let mut stats = QueryStats::default();
        let start_links = self.connect(&start_sample, &mut stats);
        let goal_links = self.connect(&goal_sample, &mut stats);
        stats.start_links = start_links.len();
        stats.goal_links = goal_links.len();
        stats.connections_tried += 1;
        let direct = self
            .certifier
            .certify_samples(&start_sample, &goal_sample)
            .certified;

        let n = self.vertices.len();
        let (s_node, g_node) = (n, n + 1);
        let position = |node: usize| match node {
            _ if node == s_node => start,
            _ if node == g_node => goal,
            _ => &self.vertices[node],
        };
        let mut goal_neighbours: HashMap<usize, f64> = HashMap::new();
        for &(v, length) in &goal_links {
            goal_neighbours.insert(v, length);
        }
        let mut visible: HashMap<(usize, usize), bool> = HashMap::new();
        let mut dvc_error: Option<DvcError> = None;
        let to_cost = |length: f64| (length * COST_SCALE).ceil() as u64;
        let successors = |&u: &usize| {
            let mut out: Vec<(usize, f64)> = if u == s_node {
                let mut links = start_links.clone();
                if direct {
                    links.push((g_node, self.metric.distance(start, goal)));
                }
                links
            } else if u == g_node {
                Vec::new()
            } else {
                let mut links = self.adjacency[u].clone();
                if let Some(&length) = goal_neighbours.get(&u) {
                    links.push((g_node, length));
                }
                links
            };
            if let VisibilityRequirement::KeepInView(dvc) = visibility {
                out.retain(|&(v, _)| {
                    let key = (u.min(v), u.max(v));
                    if let Some(&ok) = visible.get(&key) {
                        return ok;
                    }
                    stats.dvc_checks += 1;
                    let ok = match dvc.certify_segment(position(u), position(v)) {
                        Ok(result) => result.is_certified(),
                        Err(e) => {
                            dvc_error.get_or_insert(e);
                            false
                        }
                    };
                    stats.dvc_certified += usize::from(ok);
                    visible.insert(key, ok);
                    ok
                });
            }
            out.into_iter()
                .map(|(v, length)| (v, to_cost(length)))
                .collect::<Vec<_>>()
        };
        let heuristic =
            |&u: &usize| (self.metric.distance(position(u), goal) * COST_SCALE).floor() as u64;
        let found = pathfinding::prelude::astar(&s_node, successors, heuristic, |&u| u == g_node);
        if let Some(e) = dvc_error {
            return Err(QueryError::Dvc(e));
        }
        let Some((nodes, _)) = found else {
            return Err(QueryError::NoPath {
                vertices: n,
                edges: self.edges.len(),
                start_links: stats.start_links,
                goal_links: stats.goal_links,
            });
        };
        let waypoints_rad: Vec<Joints> = nodes.iter().map(|&u| *position(u)).collect();
        let length = waypoints_rad
            .windows(2)
            .map(|w| self.metric.distance(&w[0], &w[1]))
            .sum();
        let vertex_indices = nodes.into_iter().filter(|&u| u < n).collect();
        Ok(PlannedPath {
            waypoints_rad,
            vertex_indices,
            length,
            stats,
        })
    }

    /// Validates a query end and samples it for the certificate.
    fn endpoint(
        &self,
        q: &Joints,
        which: QueryEnd,
        visibility: &VisibilityRequirement<'_>,
    ) -> Result<Sample, QueryError> {
        if let Some(joint) = (0..JOINTS).find(|&j| !q[j].is_finite()) {
            let value = q[joint];
            return Err(QueryError::NonFinite {
                which,
                joint,
                value,
            });
        }
        let limits = self.collision_model().arm().limits();
        if let Some(v) = limits.first_violation(q) {
            return Err(QueryError::OutOfLimits {
                which,
                joint: v.joint,
                value_rad: v.value_rad,
            });
        }
        let sample = self.certifier.sample(q);
        let free = sample.usable_m > 0.0;
        if !free {
            let usable_distance_m = sample.usable_m;
            return Err(QueryError::InCollision {
                which,
                usable_distance_m,
            });
        }
        if let VisibilityRequirement::KeepInView(dvc) = visibility {
            let margin_m = dvc.margin(q)?.margin_m;
            let visible = margin_m > dvc.config().tolerance_m;
            if !visible {
                return Err(QueryError::NotVisible { which, margin_m });
            }
        }
        Ok(sample)
    }

    /// Up to `connect_neighbours` certified links from `end` to the nearest
    /// vertices within the maximum edge length: (vertex, length).
    fn connect(&self, end: &Sample, stats: &mut QueryStats) -> Vec<(usize, f64)> {
        let wanted = self.options.connect_neighbours;
        let candidates = self
            .metric
            .nearest(&self.vertices, &end.q, self.options.max_edge());
        let mut links = Vec::new();
        for (v, length) in candidates
            .into_iter()
            .take(wanted.saturating_mul(CONNECT_TRIES_FACTOR))
        {
            if links.len() >= wanted {
                break;
            }
            stats.connections_tried += 1;
            // Vertices were sampled with the same certifier: resampling
            // them costs one distance query and keeps the roadmap lean.
            let vertex = self.certifier.sample(&self.vertices[v]);
            if self.certifier.certify_samples(end, &vertex).certified {
                links.push((v, length));
            }
        }
        links
    }
}

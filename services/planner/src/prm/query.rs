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
/// Bisection depth of the start and goal links: an end a controller
/// stopped at lies near an obstacle, and its first pieces must be about as
/// short as its clearance (a few links per query, so depth is cheap).
const ENDPOINT_BISECTION_DEPTH: u32 = super::MAX_EDGE_BISECTION_DEPTH;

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
        self.query_with(start, goal, visibility, &[])
    }

    /// [`Self::query`] on the roadmap plus `extra` vertices of this query
    /// only (e.g. configurations that see the object, which a roadmap of the
    /// static workspace rarely has); each extra one is linked like a vertex
    /// of the roadmap, by certified segments to its nearest neighbours.
    pub fn query_with(
        &self,
        start: &Joints,
        goal: &Joints,
        visibility: &VisibilityRequirement<'_>,
        extra: &[Joints],
    ) -> Result<PlannedPath, QueryError> {
        let start_sample = self.endpoint(start, QueryEnd::Start, visibility)?;
        let goal_sample = self.endpoint(goal, QueryEnd::Goal, visibility)?;
        let mut stats = QueryStats::default();
        let n = self.vertices.len();
        let all: Vec<Joints> = self.vertices.iter().chain(extra).copied().collect();
        let (extra_links, roadmap_to_extra) = self.link_extra(&all, n, &mut stats);
        let start_links = self.connect(&all, &start_sample, ENDPOINT_BISECTION_DEPTH, &mut stats);
        let goal_links = self.connect(&all, &goal_sample, ENDPOINT_BISECTION_DEPTH, &mut stats);
        stats.start_links = start_links.len();
        stats.goal_links = goal_links.len();
        stats.connections_tried += 1;
        let direct = self
            .certifier
            .certify_samples_to_depth(&start_sample, &goal_sample, ENDPOINT_BISECTION_DEPTH)
            .certified;

        let (s_node, g_node) = (all.len(), all.len() + 1);
        let position = |node: usize| match node {
            _ if node == s_node => start,
            _ if node == g_node => goal,
            _ => &all[node],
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
                let mut links = if u < n {
                    let mut l = self.adjacency[u].clone();
                    l.extend(roadmap_to_extra.get(&u).into_iter().flatten());
                    l
                } else {
                    extra_links[u - n].clone()
                };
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
        let roadmap_path: Vec<Joints> = nodes.iter().map(|&u| *position(u)).collect();
        let kept = super::shortcut::shortcut(&roadmap_path, &self.certifier, visibility);
        stats.shortcut_removed = roadmap_path.len() - kept.len();
        let nodes: Vec<usize> = kept.iter().map(|&k| nodes[k]).collect();
        let waypoints_rad: Vec<Joints> = nodes.iter().map(|&u| *position(u)).collect();
        let length = waypoints_rad
            .windows(2)
            .map(|w| self.metric.distance(&w[0], &w[1]))
            .sum();
        let vertex_indices = nodes.into_iter().filter(|&u| u < all.len()).collect();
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

    /// Links of each extra vertex `all[n..]` (as [`Self::connect`]), and
    /// the same links seen from the roadmap vertices they reach.
    #[allow(
        clippy::type_complexity,
        reason = "two adjacency lists, named at the call"
    )]
    fn link_extra(
        &self,
        all: &[Joints],
        n: usize,
        stats: &mut QueryStats,
    ) -> (Vec<Vec<(usize, f64)>>, HashMap<usize, Vec<(usize, f64)>>) {
        let mut extra_links: Vec<Vec<(usize, f64)>> = vec![Vec::new(); all.len() - n];
        let mut roadmap_to_extra: HashMap<usize, Vec<(usize, f64)>> = HashMap::new();
        for e in n..all.len() {
            let sample = self.certifier.sample(&all[e]);
            if sample.usable_m <= 0.0 {
                continue;
            }
            let depth = self.options.bisection_depth;
            for (v, length) in self.connect(all, &sample, depth, stats) {
                if v == e {
                    continue;
                }
                extra_links[e - n].push((v, length));
                if v < n {
                    roadmap_to_extra.entry(v).or_default().push((e, length));
                } else {
                    extra_links[v - n].push((e, length));
                }
            }
        }
        stats.extra_vertices = all.len() - n;
        (extra_links, roadmap_to_extra)
    }

    /// Up to `connect_neighbours` certified links from `end` to the nearest
    /// of `all` within the maximum edge length, bisected at most `depth`
    /// times: (vertex, length).
    fn connect(
        &self,
        all: &[Joints],
        end: &Sample,
        depth: u32,
        stats: &mut QueryStats,
    ) -> Vec<(usize, f64)> {
        let wanted = self.options.connect_neighbours;
        let candidates = self
            .metric
            .nearest(all, &end.q, self.options.max_edge())
            .into_iter()
            .filter(|&(_, length)| length > 0.0);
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
            let vertex = self.certifier.sample(&all[v]);
            let certificate = self.certifier.certify_samples_to_depth(end, &vertex, depth);
            if certificate.certified {
                links.push((v, length));
            }
        }
        links
    }
}

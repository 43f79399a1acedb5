//! Per-query extra vertices and shortcutting: a roadmap without a way
//! around the bar finds one through extra vertices, and a shortcut is
//! taken only where the certificate (and the oracle) allow it.

use super::super::shortcut::shortcut;
use super::*;

#[test]
fn extra_vertices_open_a_way_the_roadmap_lacks() {
    let model = model_with_bar();
    let oracle = Oracle::new(&model);
    let full = bar_roadmap(SweepBound::PerPartSegment);
    let around = full
        .query(&START, &GOAL, &VisibilityRequirement::Ignore)
        .expect("the full roadmap goes around");
    // Points along the certified path, each within an edge of the next.
    let w = &around.waypoints_rad;
    assert!(w.len() >= 3);
    let mut inner = Vec::new();
    for pair in w.windows(2) {
        for k in 1..=8 {
            let s = f64::from(k) / 8.0;
            inner.push(std::array::from_fn(|j| {
                pair[0][j] + s * (pair[1][j] - pair[0][j])
            }));
        }
    }
    inner.pop();
    let inner = &inner[..];
    // A roadmap of a handful of vertices in a corner of the task region.
    let mut sparse = options(SweepBound::PerPartSegment);
    sparse.vertex_samples = 4;
    let roadmap = Roadmap::build(&model, &sparse, 3).expect("builds");
    let none = roadmap.query(&START, &GOAL, &VisibilityRequirement::Ignore);
    assert!(matches!(none, Err(QueryError::NoPath { .. })), "{none:?}");
    let path = roadmap
        .query_with(&START, &GOAL, &VisibilityRequirement::Ignore, inner)
        .expect("through the extra vertices");
    assert_eq!(path.stats.extra_vertices, inner.len());
    let n = roadmap.vertices().len();
    assert!(path.vertex_indices.iter().any(|&v| v >= n), "{path:?}");
    for pair in path.waypoints_rad.windows(2) {
        assert!(roadmap.segment_certified_deep(&pair[0], &pair[1]));
        oracle.assert_segment_free(&pair[0], &pair[1], 200);
    }
}

#[test]
fn shortcuts_are_taken_only_where_certified() {
    let free = CollisionModel::new(&CollisionConfig::default()).expect("model");
    let certifier = SegmentCertifier::new(free, SweepBound::PerPartSegment, 5);
    let mut detour = START;
    detour[1] = 1.0;
    let mut back = GOAL;
    back[1] = 1.1;
    let zigzag = [START, detour, back, GOAL];
    assert_eq!(
        shortcut(&zigzag, &certifier, &VisibilityRequirement::Ignore),
        vec![0, 3],
        "nothing blocks the straight segment"
    );
    let blocked = SegmentCertifier::new(model_with_bar(), SweepBound::PerPartSegment, 5);
    let roadmap = bar_roadmap(SweepBound::PerPartSegment);
    let path = roadmap
        .query(&START, &GOAL, &VisibilityRequirement::Ignore)
        .expect("around the bar");
    let w = &path.waypoints_rad;
    let kept = shortcut(w, &blocked, &VisibilityRequirement::Ignore);
    assert_eq!(kept.len(), w.len(), "the query's path is already shortcut");
    assert!(!blocked.certify(&START, &GOAL).certified);
    let oracle = Oracle::new(&model_with_bar());
    for pair in kept.windows(2) {
        oracle.assert_segment_free(&w[pair[0]], &w[pair[1]], 200);
    }
}

//! Roadmap tests: reproducibility, soundness of every kept vertex and edge
//! against the independent clearance oracle, queries around a bar that
//! blocks the straight segment, and input errors. `sweep` tests the
//! per-part bound against the oracle on its own.
//!
//! Larger runs: PRM_TEST_SAMPLES (vertices tried) and PRM_TEST_DENSE
//! (oracle samples per edge).

mod extra;
mod oracle;
mod sweep;

use common::collision::CollisionModel;
use common::config::CollisionConfig;
use common::msg::Joints;
use dcc::{DynamicCollisionCheck, JointBox};

use super::*;
use oracle::Oracle;

/// The conrod start posture turned to the empty side of the table.
pub const START: Joints = [-2.2, 1.337, -2.604, 0.016, -1.765, 0.499];
pub const GOAL: Joints = [-0.9, 1.337, -2.604, 0.016, -1.765, 0.499];

pub fn env_count(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The default workspace plus a vertical bar standing where the wrist
/// passes when only joint 1 turns from START to GOAL (radius ~0.39 m,
/// height 0.73 m): the straight segment hits it, the arm can pass over or
/// inside it.
pub fn model_with_bar() -> CollisionModel {
    let mut cfg = CollisionConfig::default();
    let mut bar = cfg.obstacles[0].clone();
    bar.name = "bar".to_string();
    bar.size_m = [0.08, 0.08, 0.62];
    bar.pose.xyz_m = [0.0, -0.40, 0.41];
    bar.pose.rot_deg = String::new();
    bar.excluded_parts.clear();
    cfg.obstacles.push(bar);
    CollisionModel::new(&cfg).expect("valid geometry")
}

/// A box around the task so a small roadmap is dense enough in 6-D.
pub fn task_region() -> JointBox {
    JointBox {
        lower_rad: [-2.6, 0.5, -3.2, -0.5, -1.81, 0.0],
        upper_rad: [-0.5, 2.2, -1.2, 0.5, -0.9, 1.0],
    }
}

pub fn options(bound: SweepBound) -> PrmOptions {
    PrmOptions {
        vertex_samples: env_count("PRM_TEST_SAMPLES", 250),
        neighbours: 8,
        connect_neighbours: 8,
        metric: JointMetric::SweepWeightedM { max_edge_m: 0.8 },
        bisection_depth: 5,
        bound,
        region: Some(task_region()),
    }
}

pub fn bar_roadmap(bound: SweepBound) -> Roadmap {
    Roadmap::build(&model_with_bar(), &options(bound), 7).expect("valid options")
}

#[test]
fn same_seed_same_roadmap_other_seed_other_roadmap() {
    let model = model_with_bar();
    let mut opts = options(SweepBound::RadiusBounds);
    opts.vertex_samples = 60;
    let a = Roadmap::build(&model, &opts, 3).expect("builds");
    let b = Roadmap::build(&model, &opts, 3).expect("builds");
    let c = Roadmap::build(&model, &opts, 4).expect("builds");
    assert_eq!(a.vertices(), b.vertices());
    assert_eq!(a.edges(), b.edges());
    assert_eq!(a.stats(), b.stats());
    assert_ne!(a.vertices(), c.vertices());
    assert_eq!(a.stats().vertices_tried, 60);
}

#[test]
fn kept_vertices_and_edges_are_free_by_the_oracle() {
    for bound in [SweepBound::RadiusBounds, SweepBound::PerPartSegment] {
        let roadmap = bar_roadmap(bound);
        let stats = *roadmap.stats();
        let oracle = Oracle::new(roadmap.collision_model());
        let region = task_region();
        for q in roadmap.vertices() {
            assert!(region.contains(q), "{q:?}");
            assert!(roadmap.collision_model().arm().limits().contains(q));
            oracle.assert_free(q);
        }
        let dense = env_count("PRM_TEST_DENSE", 64);
        for e in roadmap.edges() {
            let (qa, qb) = (&roadmap.vertices()[e.a], &roadmap.vertices()[e.b]);
            assert!(roadmap.segment_certified(qa, qb));
            oracle.assert_segment_free(qa, qb, dense);
        }
        assert_eq!(stats.vertices_kept, roadmap.vertices().len());
        assert_eq!(stats.edges_certified, roadmap.edges().len());
        // The region is mostly free and the edge budget is generous: a
        // roadmap that kept nothing would make the checks above vacuous.
        assert!(stats.vertices_kept > stats.vertices_tried / 3, "{stats:?}");
        assert!(stats.edges_certified > stats.vertices_kept, "{stats:?}");
        println!("{bound:?}: {stats:?}");
    }
}

#[test]
fn query_goes_around_the_bar() {
    let model = model_with_bar();
    assert!(model.usable_distance_m(&START) > 0.0);
    assert!(model.usable_distance_m(&GOAL) > 0.0);
    // The straight segment really hits the bar (not just fails the test).
    let oracle = Oracle::new(&model);
    assert!(oracle.segment_violation(&START, &GOAL, 200).is_some());
    for bound in [SweepBound::RadiusBounds, SweepBound::PerPartSegment] {
        let roadmap = bar_roadmap(bound);
        let path = roadmap
            .query(&START, &GOAL, &VisibilityRequirement::Ignore)
            .expect("a path around the bar");
        let w = &path.waypoints_rad;
        assert!(w.len() >= 3, "{path:?}");
        assert_eq!(w.first(), Some(&START));
        assert_eq!(w.last(), Some(&GOAL));
        for pair in w.windows(2) {
            assert!(roadmap.segment_certified(&pair[0], &pair[1]));
            oracle.assert_segment_free(&pair[0], &pair[1], 200);
        }
        let straight = roadmap.metric().distance(&START, &GOAL);
        assert!(path.length >= straight, "{} < {straight}", path.length);
        println!("{bound:?}: {} waypoints, {:?}", w.len(), path.stats);
    }
}

#[test]
fn unreachable_goal_reports_no_path_with_counts() {
    // Edges shorter than any gap: every vertex is isolated, and the
    // straight segment is blocked by the bar.
    let model = model_with_bar();
    let mut opts = options(SweepBound::RadiusBounds);
    opts.vertex_samples = 40;
    opts.metric = JointMetric::SweepWeightedM { max_edge_m: 1e-3 };
    let roadmap = Roadmap::build(&model, &opts, 1).expect("builds");
    match roadmap.query(&START, &GOAL, &VisibilityRequirement::Ignore) {
        Err(QueryError::NoPath {
            vertices,
            edges,
            start_links,
            goal_links,
        }) => {
            assert_eq!(vertices, roadmap.vertices().len());
            assert!(vertices > 0);
            assert_eq!(edges, 0);
            assert_eq!((start_links, goal_links), (0, 0));
        }
        other => panic!("expected NoPath, got {other:?}"),
    }
}

#[test]
fn free_straight_segment_is_taken_directly() {
    let model = CollisionModel::new(&CollisionConfig::default()).expect("model");
    let mut opts = options(SweepBound::RadiusBounds);
    opts.vertex_samples = 20;
    let roadmap = Roadmap::build(&model, &opts, 2).expect("builds");
    let path = roadmap
        .query(&START, &GOAL, &VisibilityRequirement::Ignore)
        .expect("no bar: straight");
    assert_eq!(path.waypoints_rad, vec![START, GOAL]);
}

#[test]
fn bad_inputs_are_errors() {
    let model = model_with_bar();
    let mut opts = options(SweepBound::RadiusBounds);
    opts.vertex_samples = 10;
    let roadmap = Roadmap::build(&model, &opts, 2).expect("builds");
    let none = VisibilityRequirement::Ignore;
    let mut nan = START;
    nan[2] = f64::NAN;
    assert!(matches!(
        roadmap.query(&nan, &GOAL, &none),
        Err(QueryError::NonFinite {
            which: QueryEnd::Start,
            joint: 2,
            ..
        })
    ));
    let mut far = GOAL;
    far[1] = -1.0;
    assert!(matches!(
        roadmap.query(&START, &far, &none),
        Err(QueryError::OutOfLimits {
            which: QueryEnd::Goal,
            joint: 1,
            ..
        })
    ));
    // Arm stretched straight down into the table.
    let down = [-1.57, 3.1, 0.0, 0.0, 0.0, 0.0];
    assert!(matches!(
        roadmap.query(&START, &down, &none),
        Err(QueryError::InCollision {
            which: QueryEnd::Goal,
            ..
        })
    ));
    for metric in [
        JointMetric::SweepWeightedM {
            max_edge_m: f64::NAN,
        },
        JointMetric::EuclideanRad { max_edge_rad: 0.0 },
    ] {
        let bad = PrmOptions { metric, ..opts };
        assert!(matches!(
            Roadmap::build(&model, &bad, 0),
            Err(PrmError::InvalidEdgeLength { .. })
        ));
    }
    let deep = PrmOptions {
        bisection_depth: MAX_EDGE_BISECTION_DEPTH + 1,
        ..opts
    };
    assert!(matches!(
        Roadmap::build(&model, &deep, 0),
        Err(PrmError::DepthTooLarge { .. })
    ));
    let mut region = task_region();
    region.lower_rad[3] = f64::NAN;
    let nan_region = PrmOptions {
        region: Some(region),
        ..opts
    };
    assert!(matches!(
        Roadmap::build(&model, &nan_region, 0),
        Err(PrmError::InvalidRegion { .. })
    ));
    let mut region = task_region();
    region.lower_rad[1] = -2.0;
    region.upper_rad[1] = -1.0;
    let outside = PrmOptions {
        region: Some(region),
        ..opts
    };
    assert!(matches!(
        Roadmap::build(&model, &outside, 0),
        Err(PrmError::EmptyRegion { joint: 1 })
    ));
}

#[test]
fn visibility_is_checked_at_query_time() {
    use crate::dvc::{DvcCheck, DvcConfig, Frustum, Roi};
    use common::camera::CameraIntrinsics;
    use nalgebra::{Isometry3, Point3, Translation3};
    let model = CollisionModel::new(&CollisionConfig::default()).expect("model");
    let mut opts = options(SweepBound::RadiusBounds);
    opts.vertex_samples = 40;
    let roadmap = Roadmap::build(&model, &opts, 5).expect("builds");
    let camera = CameraIntrinsics::thesis_xc_hr70();
    let e_t_c = Isometry3::from_parts(Translation3::new(0.0, -0.085, 0.07), Default::default());
    // A point 0.4 m ahead of the camera at START: in view there only.
    let point = model.arm().camera_pose(&START, &e_t_c) * Point3::new(0.0, 0.0, 0.4);
    let roi = Roi::from_image(&camera, 20.0).expect("valid ROI");
    let frustum = Frustum::new(&camera, &roi, 0.05).expect("frustum");
    let dvc = DvcCheck::new(
        model.arm().clone(),
        e_t_c,
        frustum,
        vec![point],
        DvcConfig::default(),
    )
    .expect("dvc");
    let keep = VisibilityRequirement::KeepInView(&dvc);
    assert!(matches!(
        roadmap.query(&START, &GOAL, &keep),
        Err(QueryError::NotVisible {
            which: QueryEnd::Goal,
            ..
        })
    ));
    let mut near = START;
    near[0] += 0.05;
    let path = roadmap
        .query(&START, &near, &keep)
        .expect("a short visible move");
    assert_eq!(path.waypoints_rad, vec![START, near]);
    assert!(path.stats.dvc_checks >= 1 && path.stats.dvc_certified >= 1);
    for pair in path.waypoints_rad.windows(2) {
        let r = dvc.certify_segment(&pair[0], &pair[1]).expect("finite");
        assert!(r.is_certified());
    }
}

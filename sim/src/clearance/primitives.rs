//! Closed-form distance primitives of the truth-side oracle, in f64, written
//! independently of the controller side's `common::collision::distance`:
//! point/box by clamping, segment/segment by the classic closest-parameter
//! solution, segment/box overlap by slab clipping, and the feature
//! enumerations built on them.
//!
//! Boxes are given in their own frame: centred at the origin, half extents `h`.

use nalgebra::{Point3, Vector3};

/// Squared distance of `p` to the axis-aligned box [-h, h] (0 inside).
pub fn point_box_sq(p: &Point3<f64>, h: &Vector3<f64>) -> f64 {
    (0..3)
        .map(|i| {
            let c = p[i].clamp(-h[i], h[i]);
            (p[i] - c).powi(2)
        })
        .sum()
}

/// Squared distance between segments [p1, q1] and [p2, q2]. Handles
/// degenerate (point) and parallel segments: the parameters are clamped in
/// the order that keeps the pair closest (Ericson, Real-Time Collision
/// Detection 5.1.9).
pub fn segment_segment_sq(
    p1: &Point3<f64>,
    q1: &Point3<f64>,
    p2: &Point3<f64>,
    q2: &Point3<f64>,
) -> f64 {
    const EPS: f64 = 1e-18;
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel segments: any s works; 0 is then fixed up through t.
            let mut s = if denom > EPS * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let c1 = p1 + d1 * s;
    let c2 = p2 + d2 * t;
    (c1 - c2).norm_squared()
}

/// Whether segment [a, b] meets the box [-h, h] (closed), by clipping the
/// parameter interval against the three slabs.
pub fn segment_hits_box(a: &Point3<f64>, b: &Point3<f64>, h: &Vector3<f64>) -> bool {
    let d = b - a;
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for i in 0..3 {
        if d[i] == 0.0 {
            if a[i] < -h[i] || a[i] > h[i] {
                return false;
            }
            continue;
        }
        let t1 = (-h[i] - a[i]) / d[i];
        let t2 = (h[i] - a[i]) / d[i];
        lo = lo.max(t1.min(t2));
        hi = hi.min(t1.max(t2));
        if lo > hi {
            return false;
        }
    }
    true
}

/// The 8 corners of the box [-h, h].
pub fn box_corners(h: &Vector3<f64>) -> [Point3<f64>; 8] {
    std::array::from_fn(|i| {
        let s = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
        Point3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
    })
}

/// The 12 edges of the box [-h, h], as corner pairs: each corner with the
/// corners one bit (one axis) above it.
pub fn box_edges(h: &Vector3<f64>) -> [(Point3<f64>, Point3<f64>); 12] {
    let c = box_corners(h);
    let mut edges = [(c[0], c[0]); 12];
    let mut n = 0;
    for (i, corner) in c.iter().enumerate() {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                edges[n] = (*corner, c[i | bit]);
                n += 1;
            }
        }
    }
    edges
}

/// Distance of segment [a, b] to the box [-h, h]; 0 when they meet.
/// Disjoint: the closest pair is an end point against the box, or the
/// segment against one of the box's edges (a segment parallel to a face is
/// closest at an end or where its projection crosses the face's border).
pub fn segment_box(a: &Point3<f64>, b: &Point3<f64>, h: &Vector3<f64>) -> f64 {
    if segment_hits_box(a, b, h) {
        return 0.0;
    }
    let mut best = point_box_sq(a, h).min(point_box_sq(b, h));
    for (e0, e1) in box_edges(h) {
        best = best.min(segment_segment_sq(a, b, &e0, &e1));
    }
    best.sqrt()
}

/// Distance between box A (half extents `ha`, corners given in B's frame by
/// `a_in_b`) and box B [-hb, hb]; 0 when they overlap. Overlap: an edge of
/// one meets the other (every vertex of the intersection is a vertex of one
/// box inside the other or an edge of one crossing a face of the other).
/// Disjoint: the closest pair is vertex/face (a vertex against the other box)
/// or edge/edge.
pub fn box_box(ha: &Vector3<f64>, a_in_b: &nalgebra::Isometry3<f64>, hb: &Vector3<f64>) -> f64 {
    let b_in_a = a_in_b.inverse();
    let edges_a: Vec<_> = box_edges(ha)
        .iter()
        .map(|(p, q)| (a_in_b * p, a_in_b * q))
        .collect();
    let edges_b = box_edges(hb);
    let a_meets_b = edges_a.iter().any(|(p, q)| segment_hits_box(p, q, hb));
    let b_meets_a = edges_b
        .iter()
        .any(|(p, q)| segment_hits_box(&(b_in_a * p), &(b_in_a * q), ha));
    if a_meets_b || b_meets_a {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for c in box_corners(ha) {
        best = best.min(point_box_sq(&(a_in_b * c), hb));
    }
    for c in box_corners(hb) {
        best = best.min(point_box_sq(&(b_in_a * c), ha));
    }
    for (p, q) in &edges_a {
        for (r, s) in &edges_b {
            best = best.min(segment_segment_sq(p, q, r, s));
        }
    }
    best.sqrt()
}

//! Exact f64 distances for the shape pairs cavs checks: segment/box (a
//! capsule is its core segment minus its radius) and box/box.
//!
//! These replace parry3d's `query::distance`, whose cuboid/cuboid and
//! segment/cuboid paths can return an upper bound instead of the minimum
//! when faces are parallel (upstream parry issue #431): a flange pointing
//! straight down over a book was reported 32 mm clear at 1.45 mm.
//!
//! Segment/box is solved as a 1-D convex problem: the squared distance of
//! p(t) = a + t (b - a) to the box is a convex, piecewise-quadratic function
//! of t whose pieces change only where a coordinate of p(t) crosses a slab
//! plane, so its minimum is the best clamped parabola vertex over at most
//! seven pieces. Box/box is the smallest segment/box distance over the 24
//! edges of both boxes, each against the other box: the closest pair of two
//! disjoint boxes is a vertex/face or an edge/edge pair, which lies on an edge
//! of one of them, and two overlapping boxes always have an edge of one
//! meeting the other.

use nalgebra::{Isometry3, Point3, Vector3};

/// Squared distance of `p` to the axis-aligned box [-h, h] (0 inside).
fn point_sq(p: &Point3<f64>, h: &Vector3<f64>) -> f64 {
    let excess = p.coords.abs() - h;
    excess.map(|v| v.max(0.0)).norm_squared()
}

/// Squared distance of segment [a, b] to the box [-h, h], both in the box's
/// frame: 0 when the segment meets the box.
pub fn segment_box_sq(a: &Point3<f64>, b: &Point3<f64>, h: &Vector3<f64>) -> f64 {
    let d = b - a;
    // Parameters where p(t) crosses a slab plane: the pieces' borders.
    let mut breaks = [0.0_f64; 8];
    let mut n = 0;
    breaks[n] = 0.0;
    n += 1;
    for i in 0..3 {
        if d[i] != 0.0 {
            for plane in [-h[i], h[i]] {
                let t = (plane - a[i]) / d[i];
                if t > 0.0 && t < 1.0 {
                    breaks[n] = t;
                    n += 1;
                }
            }
        }
    }
    breaks[n] = 1.0;
    n += 1;
    let breaks = &mut breaks[..n];
    breaks.sort_unstable_by(f64::total_cmp);
    let mut best = point_sq(a, h).min(point_sq(b, h));
    for w in breaks.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if t1 <= t0 {
            continue;
        }
        // Inside a piece each coordinate stays below, inside or above its
        // slab; the squared distance is sum over the outside ones of
        // (a_i + t d_i - plane_i)^2 = A t^2 + B t + C.
        let mid = a + d * (0.5 * (t0 + t1));
        let (mut qa, mut qb) = (0.0, 0.0);
        for i in 0..3 {
            let plane = if mid[i] > h[i] {
                h[i]
            } else if mid[i] < -h[i] {
                -h[i]
            } else {
                continue;
            };
            qa += d[i] * d[i];
            qb += 2.0 * d[i] * (a[i] - plane);
        }
        if qa > 0.0 {
            let t = (-qb / (2.0 * qa)).clamp(t0, t1);
            best = best.min(point_sq(&(a + d * t), h));
        } else {
            // Constant on the piece (zero when every coordinate is inside).
            best = best.min(point_sq(&mid, h));
        }
    }
    best
}

/// Distance of segment [a, b] to the box [-h, h] (box frame), m.
pub fn segment_box(a: &Point3<f64>, b: &Point3<f64>, h: &Vector3<f64>) -> f64 {
    segment_box_sq(a, b, h).sqrt()
}

/// Corner `i` of the box [-h, h] (bit 1 = +x, 2 = +y, 4 = +z).
fn corner(h: &Vector3<f64>, i: usize) -> Point3<f64> {
    let s = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
    Point3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
}

/// Edges of a box as corner index pairs: corners that differ in one bit.
const EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// Smallest squared distance of box A's edges to box B; A's corners mapped
/// into B's frame by `a_to_b`. Stops early at contact.
fn edges_to_box_sq(ha: &Vector3<f64>, a_to_b: &Isometry3<f64>, hb: &Vector3<f64>) -> f64 {
    let corners: [Point3<f64>; 8] = std::array::from_fn(|i| a_to_b * corner(ha, i));
    let mut best = f64::INFINITY;
    for (i, j) in EDGES {
        best = best.min(segment_box_sq(&corners[i], &corners[j], hb));
        if best == 0.0 {
            break;
        }
    }
    best
}

/// Distance between box A [-ha, ha] and box B [-hb, hb], m; `a_to_b` maps
/// A's frame into B's. 0 when they touch or overlap.
pub fn box_box(ha: &Vector3<f64>, a_to_b: &Isometry3<f64>, hb: &Vector3<f64>) -> f64 {
    let ab = edges_to_box_sq(ha, a_to_b, hb);
    if ab == 0.0 {
        return 0.0;
    }
    ab.min(edges_to_box_sq(hb, &a_to_b.inverse(), ha)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn h(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn segment_above_a_face_and_parallel_to_it() {
        let hb = h(0.1, 0.2, 0.05);
        let a = Point3::new(-0.5, 0.0, 0.08);
        let b = Point3::new(0.5, 0.0, 0.08);
        assert!((segment_box(&a, &b, &hb) - 0.03).abs() < 1e-15);
    }

    #[test]
    fn segment_passing_an_edge_diagonally() {
        let hb = h(1.0, 1.0, 1.0);
        // Line x + y = 3 in z = 0: closest to the edge x = y = 1 at (1.5, 1.5).
        let a = Point3::new(3.0, 0.0, 0.0);
        let b = Point3::new(0.0, 3.0, 0.0);
        let want = (0.5_f64 * 0.5 * 2.0).sqrt();
        assert!((segment_box(&a, &b, &hb) - want).abs() < 1e-14);
    }

    #[test]
    fn segment_through_the_box_and_end_inside_are_contact() {
        let hb = h(1.0, 1.0, 1.0);
        let out = Point3::new(3.0, 3.0, 3.0);
        assert_eq!(segment_box(&Point3::origin(), &out, &hb), 0.0);
        assert_eq!(
            segment_box(
                &Point3::new(-3.0, 0.2, 0.0),
                &Point3::new(3.0, 0.2, 0.0),
                &hb
            ),
            0.0
        );
    }

    #[test]
    fn aligned_boxes_face_to_face_edge_to_edge_and_corner_to_corner() {
        let ha = h(0.03, 0.01, 0.05);
        let hb = h(0.1, 0.1, 0.0125);
        let at = |x: f64, y: f64, z: f64| {
            Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
        };
        // Face over face, 1.45 mm apart.
        let gap = 0.00145;
        let d = box_box(&ha, &at(0.02, -0.03, 0.05 + 0.0125 + gap), &hb);
        assert!((d - gap).abs() < 1e-12, "{d}");
        // Offset diagonally beyond a vertical edge: corner to corner.
        let d = box_box(&ha, &at(0.13 + 0.003, 0.11 + 0.004, 0.0), &hb);
        assert!((d - 0.005).abs() < 1e-12, "{d}");
        // Penetrating by 1 mm.
        assert_eq!(box_box(&ha, &at(0.0, 0.0, 0.0625 - 0.001), &hb), 0.0);
        // A turned about z above the face: still the vertical gap.
        let turned = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0625 + 0.002),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7),
        );
        assert!((box_box(&ha, &turned, &hb) - 0.002).abs() < 1e-12);
    }
}

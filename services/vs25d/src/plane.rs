//! The virtual plane pi through three chosen points (thesis 3.2.2, A.1) and
//! the checks every estimator shares on its correspondences.
//!
//! Points are NORMALIZED image coordinates `[x, y]` (m = C^-1 p, eq. 3.2),
//! dimensionless; areas are in normalized units squared.

use nalgebra::Vector3;

use crate::error::Vs25dError;

/// Below this shape quality (see [`triangle_quality`]) three points count as
/// collinear: the change of basis M of eq. A.6 would be singular to rounding.
pub const COLLINEAR_QUALITY: f64 = 1e-9;

/// Homogeneous m = [x, y, 1].
pub fn homogeneous(p: [f64; 2]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], 1.0)
}

/// Unsigned area of the triangle (a, b, c), normalized units squared.
pub fn triangle_area(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
    let (vx, vy) = (c[0] - a[0], c[1] - a[1]);
    0.5 * (ux * vy - uy * vx).abs()
}

/// 12 sqrt(3) area / perimeter^2: 1 for an equilateral triangle, 0 for
/// collinear or coincident points; scale-free.
pub fn triangle_quality(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let side = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
    let perimeter = side(a, b) + side(b, c) + side(c, a);
    if !(perimeter.is_finite() && perimeter > 0.0) {
        return 0.0;
    }
    12.0 * 3f64.sqrt() * triangle_area(a, b, c) / (perimeter * perimeter)
}

/// Same length, every coordinate finite.
pub fn check_correspondences(current: &[[f64; 2]], desired: &[[f64; 2]]) -> Result<(), Vs25dError> {
    if current.len() != desired.len() {
        return Err(Vs25dError::MismatchedLengths {
            current: current.len(),
            desired: desired.len(),
        });
    }
    for (which, points) in [("current", current), ("desired", desired)] {
        if let Some(index) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Vs25dError::NonFinitePoint { which, index });
        }
    }
    Ok(())
}

/// Indices in range, distinct, and the triangle not collinear in either image.
pub fn check_plane(
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
    plane: [usize; 3],
) -> Result<(), Vs25dError> {
    let len = current.len().min(desired.len());
    if let Some(&index) = plane.iter().find(|&&i| i >= len) {
        return Err(Vs25dError::IndexOutOfRange { index, len });
    }
    let [i, j, k] = plane;
    if i == j || j == k || i == k {
        return Err(Vs25dError::RepeatedPlanePoint { plane });
    }
    for (image, points) in [("current", current), ("desired", desired)] {
        if triangle_quality(points[i], points[j], points[k]) < COLLINEAR_QUALITY {
            return Err(Vs25dError::CollinearPlanePoints { plane, image });
        }
    }
    Ok(())
}

/// min(area in the current image, area in the desired image) of a triple.
fn score(current: &[[f64; 2]], desired: &[[f64; 2]], [i, j, k]: [usize; 3]) -> f64 {
    let area_c = triangle_area(current[i], current[j], current[k]);
    let area_d = triangle_area(desired[i], desired[j], desired[k]);
    let usable = triangle_quality(current[i], current[j], current[k]) >= COLLINEAR_QUALITY
        && triangle_quality(desired[i], desired[j], desired[k]) >= COLLINEAR_QUALITY;
    if usable { area_c.min(area_d) } else { 0.0 }
}

/// The best triple (by [`score`]) among those `accept` lets through.
fn best_triple(
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
    accept: impl Fn([usize; 3]) -> bool,
) -> Option<[usize; 3]> {
    let n = current.len().min(desired.len());
    let mut best: Option<([usize; 3], f64)> = None;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let triple = [i, j, k];
                if !accept(triple) {
                    continue;
                }
                let s = score(current, desired, triple);
                if s > 0.0 && best.is_none_or(|(_, b)| s > b) {
                    best = Some((triple, s));
                }
            }
        }
    }
    best.map(|(t, _)| t)
}

/// The three plane points of thesis 3.4.2 / A.1: the triple maximising the
/// SMALLER of the areas of its triangles in the current and the desired
/// image ("maximizes the surface area of corresponding triangles in both
/// images"), among non-collinear triples. Indices ascending. O(n^3).
pub fn select_plane_triple(
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
) -> Result<[usize; 3], Vs25dError> {
    check_correspondences(current, desired)?;
    if current.len() < 3 {
        return Err(Vs25dError::Degenerate(
            "fewer than three points: no plane triple",
        ));
    }
    best_triple(current, desired, |_| true).ok_or(Vs25dError::Degenerate(
        "every triple of points is collinear",
    ))
}

/// The second virtual plane of thesis B.4 (first iteration): the best triple,
/// by the same score, sharing at most one point with `first` (so that it is a
/// genuinely different plane for a non-planar object); `None` if there is none.
pub fn second_plane_triple(
    current: &[[f64; 2]],
    desired: &[[f64; 2]],
    first: [usize; 3],
) -> Option<[usize; 3]> {
    best_triple(current, desired, |t| {
        t.iter().filter(|i| first.contains(i)).count() <= 1
    })
}

/// The reference point P_j of eq. 3.4 (3.2.2: "a target point selected on
/// the object"): the point nearest the centroid of the desired image
/// points. The image translation is servoed on it and the camera turns
/// about it, so a central reference keeps the object in view and makes a
/// turn about the optical axis nearly a pure rotation (thesis Figure 3.5),
/// where a peripheral one swings the camera sideways (and the RMS image
/// error stays flat for the first ~50 deg of a half turn). Off the virtual
/// plane its depth ratios come from the parallax (`law`). `None` if there
/// are no points.
pub fn select_reference(desired: &[[f64; 2]]) -> Option<usize> {
    let n = desired.len() as f64;
    let cx = desired.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = desired.iter().map(|p| p[1]).sum::<f64>() / n;
    let dist = |p: &[f64; 2]| (p[0] - cx).hypot(p[1] - cy);
    desired
        .iter()
        .enumerate()
        .min_by(|a, b| dist(a.1).total_cmp(&dist(b.1)))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn areas_quality_and_selection() {
        let a = [0.0, 0.0];
        assert!((triangle_area(a, [1.0, 0.0], [0.0, 1.0]) - 0.5).abs() < 1e-15);
        let h = 3f64.sqrt() / 2.0;
        assert!((triangle_quality(a, [1.0, 0.0], [0.5, h]) - 1.0).abs() < 1e-12);
        assert_eq!(triangle_quality(a, [1.0, 1.0], [2.0, 2.0]), 0.0);
        assert_eq!(triangle_quality(a, a, a), 0.0);
        // The big triangle wins only if it is big in both images.
        let current = [[0.0, 0.0], [0.4, 0.0], [0.0, 0.4], [0.1, 0.1], [0.3, 0.3]];
        let mut desired = current;
        assert_eq!(select_plane_triple(&current, &desired), Ok([0, 1, 2]));
        desired[2] = [0.2, 0.0001];
        let best = select_plane_triple(&current, &desired).expect("a triple");
        assert_ne!(best, [0, 1, 2]);
        let second = second_plane_triple(&current, &desired, best).expect("another");
        assert!(second.iter().filter(|i| best.contains(i)).count() <= 1);
        let line = [[0.0, 0.0], [0.1, 0.1], [0.2, 0.2], [0.3, 0.3]];
        assert!(select_plane_triple(&line, &line).is_err());
        assert!(check_plane(&line, &line, [0, 1, 3]).is_err());
        assert!(check_plane(&current, &current, [0, 0, 1]).is_err());
        assert!(check_plane(&current, &current, [0, 1, 9]).is_err());
        // The reference is the point nearest the centroid (0.16, 0.16).
        assert_eq!(select_reference(&current), Some(3));
        assert_eq!(select_reference(&current[..3]), Some(0));
        assert_eq!(select_reference(&[]), None);
    }
}

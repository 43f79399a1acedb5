//! Closed-form PnP starts for (near-)planar models: a DLT homography from
//! the model's best-fit plane to normalised image coordinates, decomposed
//! into a pose, and the mirror pose of the planar two-fold ambiguity. The
//! conrod's 10 points lie within 8 mm of a plane (Table 6.4), so these starts
//! do not depend on the prior at all; LM then absorbs the off-plane part.

use crate::camera::CameraIntrinsics;
use nalgebra::{
    Isometry3, Matrix3, Point3, Rotation3, SMatrix, Translation3, Unit, UnitQuaternion, Vector3,
};

/// The model's best-fit plane: origin at the centroid, z along the normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelPlane {
    /// Pose of the plane frame in the object frame.
    pub o_t_plane: Isometry3<f64>,
}

impl ModelPlane {
    /// Least-squares plane through the points; `None` for fewer than 4
    /// points or a degenerate (collinear) set.
    pub fn fit(points: &[Point3<f64>]) -> Option<ModelPlane> {
        if points.len() < 4 {
            return None;
        }
        let n = points.len() as f64;
        let centroid = points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
        let scatter = points.iter().fold(Matrix3::zeros(), |s, p| {
            let d = p.coords - centroid;
            s + d * d.transpose()
        });
        let eigen = scatter.symmetric_eigen();
        let mut order = [0, 1, 2];
        order.sort_by(|a, b| eigen.eigenvalues[*b].total_cmp(&eigen.eigenvalues[*a]));
        if eigen.eigenvalues[order[1]] <= 1e-12 * eigen.eigenvalues[order[0]].max(1e-300) {
            return None;
        }
        let e1: Vector3<f64> = eigen.eigenvectors.column(order[0]).into_owned();
        let e2: Vector3<f64> = eigen.eigenvectors.column(order[1]).into_owned();
        let normal = e1.cross(&e2);
        let axes = Matrix3::from_columns(&[e1, e2, normal]);
        let rotation = Rotation3::from_matrix_unchecked(axes);
        Some(ModelPlane {
            o_t_plane: Isometry3::from_parts(
                Translation3::from(centroid),
                UnitQuaternion::from_rotation_matrix(&rotation),
            ),
        })
    }
}

/// Hartley normalisation: centroid to the origin, mean distance sqrt(2).
fn normaliser(xy: &[[f64; 2]]) -> Matrix3<f64> {
    let n = xy.len() as f64;
    let (mx, my) = xy
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
    let mean_distance = xy.iter().map(|p| (p[0] - mx).hypot(p[1] - my)).sum::<f64>() / n;
    let s = if mean_distance > 0.0 {
        std::f64::consts::SQRT_2 / mean_distance
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
}

/// DLT homography H with (x, y, 1) ~ H (X, Y, 1) from plane to image points.
fn homography(plane_xy: &[[f64; 2]], image_xy: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    let (ta, tb) = (normaliser(plane_xy), normaliser(image_xy));
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (a, b) in plane_xy.iter().zip(image_xy) {
        let pa = ta * Vector3::new(a[0], a[1], 1.0);
        let pb = tb * Vector3::new(b[0], b[1], 1.0);
        let (x, y) = (pb.x / pb.z, pb.y / pb.z);
        let (ax, ay) = (pa.x / pa.z, pa.y / pa.z);
        let rows = [
            [-ax, -ay, -1.0, 0.0, 0.0, 0.0, x * ax, x * ay, x],
            [0.0, 0.0, 0.0, -ax, -ay, -1.0, y * ax, y * ay, y],
        ];
        for row in rows {
            let v = SMatrix::<f64, 9, 1>::from_row_slice(&row);
            ata += v * v.transpose();
        }
    }
    let eigen = ata.symmetric_eigen();
    let smallest = eigen.eigenvalues.imin();
    let h = eigen.eigenvectors.column(smallest);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let tb_inv = tb.try_inverse()?;
    Some(tb_inv * hn * ta)
}

/// Pose from the plane homography: H ~ [r1 r2 t], with t_z > 0 and R the
/// nearest rotation to [r1 r2 r1 x r2].
fn pose_from_homography(h: &Matrix3<f64>) -> Option<Isometry3<f64>> {
    let (h1, h2, h3) = (h.column(0), h.column(1), h.column(2));
    let scale = 2.0 / (h1.norm() + h2.norm());
    let sign = if h3[2] < 0.0 { -1.0 } else { 1.0 };
    let r1 = h1 * scale * sign;
    let r2 = h2 * scale * sign;
    let t = h3 * scale * sign;
    let approx = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let svd = approx.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut rotation = u * v_t;
    if rotation.determinant() < 0.0 {
        let mut u_fixed = u;
        u_fixed.column_mut(2).neg_mut();
        rotation = u_fixed * v_t;
    }
    let rotation = Rotation3::from_matrix_unchecked(rotation);
    (t.iter().all(|v| v.is_finite()) && t.z > 0.0).then(|| {
        Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_rotation_matrix(&rotation),
        )
    })
}

/// cTo from the tracked features through the plane homography; `None` with
/// fewer than 4 tracked points or a degenerate configuration.
pub fn homography_start(
    plane: &ModelPlane,
    points: &[Point3<f64>],
    features: &[Option<[f64; 2]>],
    intrinsics: &CameraIntrinsics,
) -> Option<Isometry3<f64>> {
    let plane_t_o = plane.o_t_plane.inverse();
    let (mut plane_xy, mut image_xy) = (Vec::new(), Vec::new());
    for (o_p, feature) in points.iter().zip(features) {
        if let Some(uv) = feature {
            let q = plane_t_o * o_p;
            plane_xy.push([q.x, q.y]);
            image_xy.push(intrinsics.normalized_from_pixel(*uv));
        }
    }
    if plane_xy.len() < 4 {
        return None;
    }
    let h = homography(&plane_xy, &image_xy)?;
    let c_t_plane = pose_from_homography(&h)?;
    Some(c_t_plane * plane_t_o)
}

/// The other pose of the planar ambiguity: the plane normal mirrored about
/// the line of sight to the plane's centroid, the centroid kept in place.
/// `None` when the plane faces the camera squarely (then both coincide).
pub fn mirror_pose(plane: &ModelPlane, c_t_o: &Isometry3<f64>) -> Option<Isometry3<f64>> {
    let c_t_plane = c_t_o * plane.o_t_plane;
    let centre = c_t_plane.translation.vector;
    let sight = centre.try_normalize(1e-12)?;
    let normal = c_t_plane.rotation * Vector3::z();
    let mirrored = sight * (2.0 * normal.dot(&sight)) - normal;
    let axis = Unit::try_new(normal.cross(&mirrored), 1e-9)?;
    let angle = normal.dot(&mirrored).clamp(-1.0, 1.0).acos();
    let turn = UnitQuaternion::from_axis_angle(&axis, angle);
    let turned_plane = Isometry3::from_parts(Translation3::from(centre), turn * c_t_plane.rotation);
    Some(turned_plane * plane.o_t_plane.inverse())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{rotation_from_zyx, theta_r_from_rotation};

    #[test]
    fn homography_recovers_the_pose_of_an_exactly_planar_model() {
        let cam = CameraIntrinsics::thesis_xc_hr70();
        let points: Vec<Point3<f64>> = [
            [0.0, 0.0],
            [0.07, 0.01],
            [0.05, -0.03],
            [0.01, 0.04],
            [0.03, 0.0],
        ]
        .iter()
        .map(|p| Point3::new(p[0], p[1], 0.0))
        .collect();
        let plane = ModelPlane::fit(&points).expect("plane");
        let truth = Isometry3::from_parts(
            Translation3::new(0.02, -0.01, 0.3),
            rotation_from_zyx([2.0, 0.3, -0.4]),
        );
        let features: Vec<_> = points.iter().map(|p| cam.project(&(truth * p))).collect();
        let pose = homography_start(&plane, &points, &features, &cam).expect("start");
        assert!((pose.translation.vector - truth.translation.vector).norm() < 1e-9);
        assert!(theta_r_from_rotation(pose.rotation.inverse() * truth.rotation).norm() < 1e-9);

        let mirror = mirror_pose(&plane, &truth).expect("tilted plane");
        let back = mirror_pose(&plane, &mirror).expect("tilted plane");
        assert!((back.to_homogeneous() - truth.to_homogeneous()).amax() < 1e-9);
        assert!(theta_r_from_rotation(mirror.rotation.inverse() * truth.rotation).norm() > 0.1);
    }
}

//! The ROI frustum of the DVC (thesis 5.5.3): four side planes through the
//! optical centre, one per ROI edge, and a near plane, all fixed in the
//! camera frame.
//!
//! With C the camera matrix (eq. 3.3) and c1, c2, c3 its rows, a point P in
//! front of the camera (Z > 0) projects to u = c1.P / c3.P, so u >= u_min
//! is c1.P - u_min c3.P >= 0: a plane through the centre whose normal
//! c1 - u_min c3 does not depend on P. The same holds for the other three
//! edges. The near plane Z >= z_min > 0 makes Z > 0 hold wherever the side
//! planes are used, so "every signed distance > 0" is exactly "Z > z_min and
//! (u, v) strictly inside the ROI" (skewed pixels included).

use common::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Point3, Vector3};

use super::DvcError;
/// The image region of interest (closed rectangle, eqs. 5.10-5.11), shared
/// with the IK selection.
pub use crate::ik_selection::Roi;

/// One plane of the frustum; its signed distance is positive inside.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrustumPlane {
    /// u >= u_min.
    UMin,
    /// u <= u_max.
    UMax,
    /// v >= v_min.
    VMin,
    /// v <= v_max.
    VMax,
    /// Z >= z_min (in front of the camera).
    Near,
}

impl FrustumPlane {
    pub const ALL: [FrustumPlane; PLANES] = [
        FrustumPlane::UMin,
        FrustumPlane::UMax,
        FrustumPlane::VMin,
        FrustumPlane::VMax,
        FrustumPlane::Near,
    ];
}

/// Number of frustum planes.
pub const PLANES: usize = 5;

/// The frustum as half-spaces n.P >= offset in camera coordinates, n unit
/// and pointing inward, so n.P - offset is the signed Euclidean distance.
#[derive(Debug, Clone, PartialEq)]
pub struct Frustum {
    normals: [Vector3<f64>; PLANES],
    offsets_m: [f64; PLANES],
    roi: Roi,
    z_min_m: f64,
}

impl Frustum {
    /// The frustum of `roi` seen through `camera`, cut at depth `z_min_m` > 0.
    pub fn new(camera: &CameraIntrinsics, roi: &Roi, z_min_m: f64) -> Result<Self, DvcError> {
        camera.validate()?;
        let edges = [roi.u_min_px, roi.u_max_px, roi.v_min_px, roi.v_max_px];
        let ordered = roi.u_min_px < roi.u_max_px && roi.v_min_px < roi.v_max_px;
        if !(edges.iter().all(|e| e.is_finite()) && ordered) {
            return Err(DvcError::InvalidRoi { roi: *roi });
        }
        if !(z_min_m.is_finite() && z_min_m > 0.0) {
            return Err(DvcError::InvalidNearPlane { z_min_m });
        }
        let c = camera.matrix();
        let (c1, c2, c3) = (
            c.row(0).transpose(),
            c.row(1).transpose(),
            c.row(2).transpose(),
        );
        let raw = [
            c1 - c3 * roi.u_min_px,
            c3 * roi.u_max_px - c1,
            c2 - c3 * roi.v_min_px,
            c3 * roi.v_max_px - c2,
        ];
        let mut normals = [Vector3::z(); PLANES];
        for (n, r) in normals.iter_mut().zip(raw) {
            // Nonzero: the first two entries are those of c1 or c2, and
            // validated intrinsics give f ku > 0 and f kv / sin(beta) > 0.
            *n = r / r.norm();
        }
        let mut offsets_m = [0.0; PLANES];
        offsets_m[PLANES - 1] = z_min_m;
        Ok(Frustum {
            normals,
            offsets_m,
            roi: *roi,
            z_min_m,
        })
    }

    /// Signed distances to the planes in [`FrustumPlane::ALL`] order, m,
    /// positive inside.
    pub fn signed_distances_m(&self, p_c: &Point3<f64>) -> [f64; PLANES] {
        std::array::from_fn(|k| self.normals[k].dot(&p_c.coords) - self.offsets_m[k])
    }

    /// Inward unit normal and offset of one plane: inside is n.P >= offset.
    pub fn plane(&self, plane: FrustumPlane) -> (Vector3<f64>, f64) {
        let k = plane_index(plane);
        (self.normals[k], self.offsets_m[k])
    }

    pub fn roi(&self) -> &Roi {
        &self.roi
    }

    pub fn z_min_m(&self) -> f64 {
        self.z_min_m
    }
}

fn plane_index(plane: FrustumPlane) -> usize {
    match plane {
        FrustumPlane::UMin => 0,
        FrustumPlane::UMax => 1,
        FrustumPlane::VMin => 2,
        FrustumPlane::VMax => 3,
        FrustumPlane::Near => 4,
    }
}

/// The OBB corners (thesis 5.4.1) of a box with centre pose `b_t_box` and
/// half edge lengths `half_m`, base frame.
pub fn obb_corners_m(b_t_box: &Isometry3<f64>, half_m: &Vector3<f64>) -> [Point3<f64>; 8] {
    std::array::from_fn(|i| {
        let sign = |bit: usize| if i & (1 << bit) == 0 { -1.0 } else { 1.0 };
        b_t_box * Point3::new(sign(0) * half_m.x, sign(1) * half_m.y, sign(2) * half_m.z)
    })
}

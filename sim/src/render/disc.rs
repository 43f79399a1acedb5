//! One object feature as the camera sees it: a flat disc of radius R in the
//! object's x-y plane, centred on the feature point.
//!
//! Discs are one-sided: a feature is a mark on the object's top face (+z of
//! the object frame), so a camera on the other side of that plane would look
//! at it through the object and does not see it. Solids in front of a disc
//! (the object's body, obstacles) hide it through the depth buffer
//! (`coverage`); the table never hides a disc (the object lies on top of
//! it). Distractors are discs of the same kind fixed on obstacle faces.

use common::camera::CameraIntrinsics;
use nalgebra::{Isometry3, Point3, Vector3};

/// Corners of the disc's bounding square must lie at least this far in front
/// of the optical centre; a camera closer than that to a disc (touching the
/// object) does not draw it.
const MIN_CORNER_DEPTH_M: f64 = 1e-3;
/// Below this |cos| between the disc normal and the line of sight the disc
/// is seen edge-on (or from behind) and has no area in the image.
const MIN_FACING_COS: f64 = 1e-9;

/// A disc in camera coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DiscView {
    centre_c_m: Vector3<f64>,
    /// Unit normal, the object's +z axis.
    normal_c: Vector3<f64>,
    /// In-plane unit axes (the object's x and y).
    axes_c: [Vector3<f64>; 2],
    /// n . centre: the disc's plane is n . p = plane_offset_m.
    plane_offset_m: f64,
    radius_m: f64,
}

/// Inclusive pixel ranges, inside the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PixelBox {
    pub(crate) col_min: usize,
    pub(crate) col_max: usize,
    pub(crate) row_min: usize,
    pub(crate) row_max: usize,
}

impl DiscView {
    /// The disc of feature `point_o` (object coordinates) with the object at
    /// `c_t_o` in the camera frame; `None` if the camera cannot see its face:
    /// centre not in front of the camera, or the camera behind or in its plane.
    pub(crate) fn new(
        c_t_o: &Isometry3<f64>,
        point_o: &Point3<f64>,
        radius_m: f64,
    ) -> Option<Self> {
        let centre_c_m = (c_t_o * point_o).coords;
        let normal_c = c_t_o.rotation * Vector3::z();
        let axes_c = [c_t_o.rotation * Vector3::x(), c_t_o.rotation * Vector3::y()];
        let plane_offset_m = normal_c.dot(&centre_c_m);
        // The optical centre (origin) is on the front side when n . (0 - c) > 0.
        let facing = -plane_offset_m > MIN_FACING_COS * centre_c_m.norm();
        let finite = centre_c_m
            .iter()
            .chain(normal_c.iter())
            .all(|v| v.is_finite());
        (finite && facing && centre_c_m.z > 0.0).then_some(DiscView {
            centre_c_m,
            normal_c,
            axes_c,
            plane_offset_m,
            radius_m,
        })
    }

    pub(crate) fn depth_m(&self) -> f64 {
        self.centre_c_m.z
    }

    pub(crate) fn centre_c_m(&self) -> Point3<f64> {
        self.centre_c_m.into()
    }

    pub(crate) fn radius_m(&self) -> f64 {
        self.radius_m
    }

    /// Pixels whose area may meet the disc's image, clipped to the image;
    /// `None` if that is empty. Conservative: the disc lies inside its
    /// bounding square, the square is convex and entirely in front of the
    /// camera, so the disc's image lies inside the projected square.
    pub(crate) fn pixel_box(&self, camera: &CameraIntrinsics) -> Option<PixelBox> {
        let (mut u_lo, mut u_hi, mut v_lo, mut v_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (s1, s2) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            let corner =
                self.centre_c_m + self.radius_m * (s1 * self.axes_c[0] + s2 * self.axes_c[1]);
            if corner.z < MIN_CORNER_DEPTH_M {
                return None;
            }
            let [u, v] = camera.project(&corner.into())?;
            (u_lo, u_hi, v_lo, v_hi) = (u_lo.min(u), u_hi.max(u), v_lo.min(v), v_hi.max(v));
        }
        // Pixel (col, row) covers (col, row) +- 0.5.
        let cols = index_range(u_lo, u_hi, camera.width_px as usize)?;
        let rows = index_range(v_lo, v_hi, camera.height_px as usize)?;
        Some(PixelBox {
            col_min: cols.0,
            col_max: cols.1,
            row_min: rows.0,
            row_max: rows.1,
        })
    }

    /// Where the ray t (x, y, 1), t > 0, meets the disc's plane, relative to
    /// the centre, m; `None` if it runs parallel to or away from the plane.
    #[inline]
    pub(crate) fn offset_on_plane(&self, ray: &Vector3<f64>) -> Option<Vector3<f64>> {
        let along = self.normal_c.dot(ray);
        // The camera is on the front side (plane_offset_m < 0): a ray meets
        // the plane ahead of the camera only if it heads toward the back.
        (along < 0.0).then(|| ray * (self.plane_offset_m / along) - self.centre_c_m)
    }

    /// Depth at which the camera-frame ray `ray` (z = 1) meets the disc's
    /// plane, m (infinite if it does not).
    #[inline]
    pub(crate) fn depth_along(&self, ray: &Vector3<f64>) -> f64 {
        let along = self.normal_c.dot(ray);
        if along < 0.0 {
            self.plane_offset_m / along
        } else {
            f64::INFINITY
        }
    }

    /// Whether the ray through one sub-sample hits the disc.
    #[inline]
    pub(crate) fn contains_ray(&self, ray: &Vector3<f64>) -> bool {
        self.offset_on_plane(ray)
            .is_some_and(|offset| offset.norm_squared() <= self.radius_m * self.radius_m)
    }
}

/// Indices of the pixels whose span [i - 0.5, i + 0.5) meets [lo, hi],
/// clipped to 0..len.
pub(crate) fn index_range(lo: f64, hi: f64, len: usize) -> Option<(usize, usize)> {
    let first = (lo + 0.5).floor().max(0.0);
    let last = (hi + 0.5).floor().min(len as f64 - 1.0);
    (first <= last).then_some((first as usize, last as usize))
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::geometry::{rx, txyz};

    #[test]
    fn disc_facing_the_camera_has_a_box_around_its_image() {
        let camera = CameraIntrinsics::thesis_xc_hr70();
        // Object 0.3 m ahead, its +z toward the camera (rotated 180 deg about x).
        let c_t_o = txyz(0.01, -0.02, 0.3) * rx(std::f64::consts::PI);
        let disc = DiscView::new(&c_t_o, &Point3::origin(), 0.004).expect("visible");
        let b = disc.pixel_box(&camera).expect("in frame");
        let [u, v] = camera
            .project(&Point3::new(0.01, -0.02, 0.3))
            .expect("front");
        let r_px = 0.004 / 0.3 * camera.focal_m * camera.ku_px_per_m;
        // Pixel (col, row) covers (col, row) +- 0.5.
        assert!(b.col_min as f64 - 0.5 <= u - r_px && b.col_max as f64 + 0.5 >= u + r_px);
        assert!(b.row_min as f64 - 0.5 <= v - r_px && b.row_max as f64 + 0.5 >= v + r_px);
        // Tight: a fronto-parallel square projects to a square.
        assert!((b.col_max - b.col_min) as f64 <= 2.0 * r_px + 2.0);
        let centre_ray = Vector3::new(0.01 / 0.3, -0.02 / 0.3, 1.0);
        assert!(disc.contains_ray(&centre_ray));
        let edge_ray = Vector3::new((0.01 + 0.0041) / 0.3, -0.02 / 0.3, 1.0);
        assert!(!disc.contains_ray(&edge_ray));
    }

    #[test]
    fn discs_seen_from_behind_or_behind_the_camera_are_not_drawn() {
        let camera = CameraIntrinsics::thesis_xc_hr70();
        // +z of the object points away from the camera: its back side.
        assert!(DiscView::new(&txyz(0.0, 0.0, 0.3), &Point3::origin(), 0.004).is_none());
        // Facing the optical centre, but behind the camera.
        assert!(DiscView::new(&txyz(0.0, 0.0, -0.3), &Point3::origin(), 0.004).is_none());
        let flipped = rx(std::f64::consts::PI);
        // Edge-on.
        assert!(
            DiscView::new(
                &(txyz(0.0, 0.0, 0.3) * rx(std::f64::consts::FRAC_PI_2)),
                &Point3::origin(),
                0.004
            )
            .is_none()
        );
        // In front but far outside the image: no box.
        let aside = DiscView::new(&(txyz(1.0, 0.0, 0.3) * flipped), &Point3::origin(), 0.004)
            .expect("faces");
        assert!(aside.pixel_box(&camera).is_none());
    }
}

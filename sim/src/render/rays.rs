//! Viewing rays of the pixels: normalised image coordinates (x, y) of any
//! point of the image plane, in pixel units.
//!
//! Pixel (col, row) is centred on (u, v) = (col, row) and covers
//! [col - 0.5, col + 0.5) x [row - 0.5, row + 0.5), so an intensity centroid
//! sum(col w) / sum(w) is directly comparable with `CameraIntrinsics::project`.

use common::camera::CameraIntrinsics;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// (x, y, 1) = C^-1 (u, v, 1) of the pinhole model (eq. 3.2). C is affine and
/// upper triangular, so the rays of all pixels reduce to these five
/// coefficients: evaluating them per pixel costs two multiply-adds, cheaper
/// than streaming a 6 MB table of precomputed directions through the cache
/// every frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PixelRays {
    x0: f64,
    x_per_u: f64,
    x_per_v: f64,
    y0: f64,
    y_per_v: f64,
}

impl PixelRays {
    pub(crate) fn new(camera: &CameraIntrinsics) -> Self {
        let origin = camera.normalized_from_pixel([0.0, 0.0]);
        let along_u = camera.normalized_from_pixel([1.0, 0.0]);
        let along_v = camera.normalized_from_pixel([0.0, 1.0]);
        PixelRays {
            x0: origin[0],
            x_per_u: along_u[0] - origin[0],
            x_per_v: along_v[0] - origin[0],
            y0: origin[1],
            y_per_v: along_v[1] - origin[1],
        }
    }

    /// Direction (x, y, 1) in camera coordinates of the ray through the image
    /// point (u, v) px; its z component is 1, so a hit at parameter t lies at
    /// depth Z = t.
    #[inline]
    pub(crate) fn camera_ray(&self, u_px: f64, v_px: f64) -> Vector3<f64> {
        Vector3::new(
            self.x0 + self.x_per_u * u_px + self.x_per_v * v_px,
            self.y0 + self.y_per_v * v_px,
            1.0,
        )
    }

    /// w . d(u, v) for the camera-frame rays d: affine in (u, v).
    pub(crate) fn dot(&self, w: &Vector3<f64>) -> AffineScalar {
        AffineScalar {
            at_origin: w.dot(&self.camera_ray(0.0, 0.0)),
            per_u: w.x * self.x_per_u,
            per_v: w.x * self.x_per_v + w.y * self.y_per_v,
        }
    }

    /// The same rays rotated into another frame (the base frame, for the
    /// table): d(u, v) = origin + u per_u + v per_v, still affine.
    pub(crate) fn rotated(&self, rotation: &UnitQuaternion<f64>) -> AffineRays {
        let r: Rotation3<f64> = rotation.to_rotation_matrix();
        AffineRays {
            origin: r * self.camera_ray(0.0, 0.0),
            per_u: r * Vector3::new(self.x_per_u, 0.0, 0.0),
            per_v: r * Vector3::new(self.x_per_v, self.y_per_v, 0.0),
        }
    }
}

/// s(u, v) = at_origin + u per_u + v per_v.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AffineScalar {
    pub(crate) at_origin: f64,
    pub(crate) per_u: f64,
    pub(crate) per_v: f64,
}

impl AffineScalar {
    #[cfg(test)]
    pub(crate) fn at(&self, u_px: f64, v_px: f64) -> f64 {
        self.at_origin + u_px * self.per_u + v_px * self.per_v
    }
}

/// Ray directions d(u, v) = origin + u per_u + v per_v in some frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AffineRays {
    pub(crate) origin: Vector3<f64>,
    pub(crate) per_u: Vector3<f64>,
    pub(crate) per_v: Vector3<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_match_the_camera_model_at_any_point() {
        let camera = CameraIntrinsics {
            skew_rad: 80f64.to_radians(),
            kv_px_per_m: 2.0e5,
            u0_px: 509.3,
            ..CameraIntrinsics::thesis_xc_hr70()
        };
        let rays = PixelRays::new(&camera);
        let rotation = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
        let rotated = rays.rotated(&rotation);
        for uv in [
            [0.0, 0.0],
            [1023.5, 767.25],
            [-3.0, 400.0],
            [512.125, 0.875],
        ] {
            let [x, y] = camera.normalized_from_pixel(uv);
            let ray = rays.camera_ray(uv[0], uv[1]);
            assert!((ray - Vector3::new(x, y, 1.0)).amax() < 1e-12, "{uv:?}");
            let w = Vector3::new(0.3, -1.2, 0.7);
            assert!((rays.dot(&w).at(uv[0], uv[1]) - w.dot(&ray)).abs() < 1e-12);
            let expected = rotation * ray;
            let affine = rotated.origin + uv[0] * rotated.per_u + uv[1] * rotated.per_v;
            assert!((affine - expected).amax() < 1e-12, "{uv:?}");
            // The ray through a projected point passes through that point.
            let p = ray * 0.37;
            let back = camera.project(&p.into()).expect("in front");
            assert!((back[0] - uv[0]).abs() < 1e-9 && (back[1] - uv[1]).abs() < 1e-9);
        }
    }
}

//! Pinhole camera model: camera matrix C (eqs. 3.3 / 6.13), projection
//! (eq. 6.14), normalized coordinates (eq. 3.2) and the point-feature
//! interaction matrix (eq. 3.23).

use crate::robot::{ArmModel, JointVector};
use nalgebra::{Isometry3, Matrix2, Matrix2x6, Matrix3, Matrix6, Point3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use thiserror::Error;

/// Points nearer than this in front of the optical centre do not project:
/// the model blows up at Z = 0 and points behind the camera are not seen.
pub const MIN_DEPTH_M: f64 = 1e-6;

/// Intrinsic parameters of C (eq. 3.3) plus the sensor size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraIntrinsics {
    pub focal_m: f64,
    pub ku_px_per_m: f64,
    pub kv_px_per_m: f64,
    pub u0_px: f64,
    pub v0_px: f64,
    /// beta of eq. 3.3, the angle between the pixel axes; pi/2 = no skew.
    pub skew_rad: f64,
    pub width_px: u32,
    pub height_px: u32,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum CameraError {
    #[error("camera intrinsic {field} is {value}: expected {expected}")]
    InvalidIntrinsic {
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
}

impl CameraIntrinsics {
    /// Sony XC-HR70 with the 4.8 mm lens, uncalibrated (thesis Table 6.1).
    pub fn thesis_xc_hr70() -> Self {
        Self {
            focal_m: 0.0048,
            ku_px_per_m: 1.0 / 4.65e-6,
            kv_px_per_m: 1.0 / 4.65e-6,
            u0_px: 512.0,
            v0_px: 384.0,
            skew_rad: FRAC_PI_2,
            width_px: 1024,
            height_px: 768,
        }
    }

    pub fn validate(&self) -> Result<(), CameraError> {
        let positive = [
            ("focal_m", self.focal_m),
            ("ku_px_per_m", self.ku_px_per_m),
            ("kv_px_per_m", self.kv_px_per_m),
            ("width_px", f64::from(self.width_px)),
            ("height_px", f64::from(self.height_px)),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                let expected = "a finite positive number";
                return Err(CameraError::InvalidIntrinsic {
                    field,
                    value,
                    expected,
                });
            }
        }
        for (field, value) in [("u0_px", self.u0_px), ("v0_px", self.v0_px)] {
            if !value.is_finite() {
                let expected = "a finite number";
                return Err(CameraError::InvalidIntrinsic {
                    field,
                    value,
                    expected,
                });
            }
        }
        let beta = self.skew_rad;
        if !(beta > 0.0 && beta < PI) {
            return Err(CameraError::InvalidIntrinsic {
                field: "skew_rad",
                value: beta,
                expected: "an angle in (0, pi) rad, pi/2 for no skew",
            });
        }
        Ok(())
    }

    /// C = [[f ku, f ku cot(beta), u0], [0, f kv / sin(beta), v0], [0, 0, 1]] (eq. 3.3).
    #[rustfmt::skip]
    pub fn matrix(&self) -> Matrix3<f64> {
        let s = self.pixel_scale();
        Matrix3::new(
            s[(0, 0)], s[(0, 1)], self.u0_px,
            0.0, s[(1, 1)], self.v0_px,
            0.0, 0.0, 1.0,
        )
    }

    /// Upper-left 2x2 of C: d(u, v) / d(x, y).
    fn pixel_scale(&self) -> Matrix2<f64> {
        let (sin_beta, cos_beta) = self.skew_rad.sin_cos();
        let fu = self.focal_m * self.ku_px_per_m;
        let fv = self.focal_m * self.kv_px_per_m;
        Matrix2::new(fu, fu * cos_beta / sin_beta, 0.0, fv / sin_beta)
    }

    /// Pixel coordinates (u, v) of a point in camera coordinates (eq. 6.14);
    /// `None` unless it lies at least [`MIN_DEPTH_M`] in front of the camera.
    pub fn project(&self, p_c: &Point3<f64>) -> Option<[f64; 2]> {
        normalized_from_point(p_c).map(|xy| self.pixel_from_normalized(xy))
    }

    /// (u, v) = C (x, y, 1).
    pub fn pixel_from_normalized(&self, xy: [f64; 2]) -> [f64; 2] {
        let s = self.pixel_scale();
        [
            s[(0, 0)] * xy[0] + s[(0, 1)] * xy[1] + self.u0_px,
            s[(1, 1)] * xy[1] + self.v0_px,
        ]
    }

    /// (x, y, 1) = C^-1 (u, v, 1) (eq. 3.2), by back substitution on the
    /// triangular C. Assumes valid intrinsics (see [`Self::validate`]).
    pub fn normalized_from_pixel(&self, uv: [f64; 2]) -> [f64; 2] {
        let s = self.pixel_scale();
        let y = (uv[1] - self.v0_px) / s[(1, 1)];
        let x = (uv[0] - self.u0_px - s[(0, 1)] * y) / s[(0, 0)];
        [x, y]
    }

    /// Inside [margin, width - margin) x [margin, height - margin); NaN is not.
    pub fn visible(&self, uv: [f64; 2], margin_px: f64) -> bool {
        let inside =
            |value: f64, size: u32| margin_px <= value && value < f64::from(size) - margin_px;
        inside(uv[0], self.width_px) && inside(uv[1], self.height_px)
    }

    /// d(u, v) / d[v_c; omega_c] for a static point at `p_c` (camera
    /// coordinates): the pixel-scaled eq. 3.23.
    pub fn pixel_interaction_matrix(&self, p_c: &Point3<f64>) -> Option<Matrix2x6<f64>> {
        let [x, y] = normalized_from_point(p_c)?;
        Some(self.pixel_scale() * interaction_matrix(x, y, p_c.z))
    }

    /// Pixel position of object point `o_p` (object coordinates, object at
    /// `b_t_o`) seen from configuration q, and d(u, v)/dq: the image Jacobian
    /// times the camera Jacobian. `None` if the point is not in front of the camera.
    pub fn pixel_jacobian(
        &self,
        arm: &ArmModel,
        q: &JointVector,
        e_t_c: &Isometry3<f64>,
        b_t_o: &Isometry3<f64>,
        o_p: &Point3<f64>,
    ) -> Option<([f64; 2], Matrix2x6<f64>)> {
        self.pixel_jacobians(arm, q, e_t_c, b_t_o, std::slice::from_ref(o_p))
            .pop()
            .flatten()
    }

    /// [`Self::pixel_jacobian`] for many points of one object, sharing the
    /// kinematics; one entry per point, in order.
    pub fn pixel_jacobians(
        &self,
        arm: &ArmModel,
        q: &JointVector,
        e_t_c: &Isometry3<f64>,
        b_t_o: &Isometry3<f64>,
        o_points: &[Point3<f64>],
    ) -> Vec<Option<([f64; 2], Matrix2x6<f64>)>> {
        let c_t_o = arm.camera_pose(q, e_t_c).inverse() * b_t_o;
        let j_camera: Matrix6<f64> = arm.jacobian_camera(q, e_t_c);
        o_points
            .iter()
            .map(|o_p| {
                let p_c = c_t_o * o_p;
                let uv = self.project(&p_c)?;
                Some((uv, self.pixel_interaction_matrix(&p_c)? * j_camera))
            })
            .collect()
    }
}

/// (x, y) = (X / Z, Y / Z), or `None` closer than [`MIN_DEPTH_M`] or not finite.
fn normalized_from_point(p_c: &Point3<f64>) -> Option<[f64; 2]> {
    let finite = p_c.iter().all(|c| c.is_finite());
    (finite && p_c.z >= MIN_DEPTH_M).then(|| [p_c.x / p_c.z, p_c.y / p_c.z])
}

/// Interaction matrix of a static point (eq. 3.23): d(x, y)/dt = L [v_c; omega_c]
/// for normalized coordinates and the camera velocity screw in camera
/// coordinates. ERRATUM: eq. 3.23 as printed swaps (1 + x^2) and (1 + y^2);
/// this is the standard form, confirmed by the finite-difference test.
#[rustfmt::skip]
pub fn interaction_matrix(x: f64, y: f64, z_m: f64) -> Matrix2x6<f64> {
    let inv_z = 1.0 / z_m;
    Matrix2x6::new(
        -inv_z, 0.0, x * inv_z, x * y, -(1.0 + x * x), y,
        0.0, -inv_z, y * inv_z, 1.0 + y * y, -x * y, -x,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rotation_from_zyx;
    use crate::robot::tests::{model_e_t_c, random_in_limits};
    use nalgebra::{Translation3, Vector3, Vector6};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn skewed() -> CameraIntrinsics {
        CameraIntrinsics {
            skew_rad: 80f64.to_radians(),
            kv_px_per_m: 2.0e5,
            ..CameraIntrinsics::thesis_xc_hr70()
        }
    }

    /// A point in front of the camera, inside the image, in camera coordinates.
    fn random_visible_point(rng: &mut StdRng) -> Point3<f64> {
        let z = rng.random_range(0.1..1.0);
        Point3::new(
            rng.random_range(-0.4..0.4) * z,
            rng.random_range(-0.3..0.3) * z,
            z,
        )
    }

    /// Where the camera sees a static point after moving by `twist` for 1 s.
    fn after_motion(p_c: &Point3<f64>, twist: &Vector6<f64>) -> Point3<f64> {
        let c0_t_c1 = Isometry3::new(
            twist.fixed_rows::<3>(0).into(),
            twist.fixed_rows::<3>(3).into(),
        );
        c0_t_c1.inverse() * p_c
    }

    #[test]
    fn camera_matrix_and_normalized_coordinates() {
        let cam = skewed();
        let (fu, fv) = (0.0048 / 4.65e-6, 0.0048 * 2.0e5);
        let beta = 80f64.to_radians();
        let expected = Matrix3::new(
            fu,
            fu / beta.tan(),
            512.0,
            0.0,
            fv / beta.sin(),
            384.0,
            0.0,
            0.0,
            1.0,
        );
        assert!((cam.matrix() - expected).amax() < 1e-9);
        let uv = [700.0, 100.0];
        let [x, y] = cam.normalized_from_pixel(uv);
        let m = cam.matrix().try_inverse().expect("invertible") * Vector3::new(uv[0], uv[1], 1.0);
        assert!((x - m.x).abs() < 1e-15 && (y - m.y).abs() < 1e-15);
        let back = cam.pixel_from_normalized([x, y]);
        assert!((back[0] - uv[0]).abs() < 1e-10 && (back[1] - uv[1]).abs() < 1e-10);
    }

    #[test]
    fn projection_of_known_points() {
        let cam = CameraIntrinsics::thesis_xc_hr70();
        let centre = cam.project(&Point3::new(0.0, 0.0, 0.7)).expect("in front");
        assert!((centre[0] - 512.0).abs() < 1e-12 && (centre[1] - 384.0).abs() < 1e-12);
        // x = 0.01 / 0.5 = 0.02, f ku = 1032.258 px: u = 512 + 20.645.
        let uv = cam
            .project(&Point3::new(0.01, -0.005, 0.5))
            .expect("in front");
        assert!((uv[0] - (512.0 + 0.02 * 0.0048 / 4.65e-6)).abs() < 1e-9);
        assert!((uv[1] - (384.0 - 0.01 * 0.0048 / 4.65e-6)).abs() < 1e-9);
        assert!(cam.project(&Point3::new(0.0, 0.0, 0.0)).is_none());
        assert!(cam.project(&Point3::new(0.1, 0.0, -0.5)).is_none());
        assert!(cam.project(&Point3::new(f64::NAN, 0.0, 0.5)).is_none());
        assert!(cam.visible([0.0, 767.9], 0.0) && !cam.visible([1024.0, 10.0], 0.0));
        assert!(!cam.visible([5.0, 300.0], 10.0) && !cam.visible([f64::NAN, 1.0], 0.0));
    }

    #[test]
    fn interaction_matrix_matches_finite_differences() {
        let mut rng = StdRng::seed_from_u64(21);
        let h = 1e-6;
        for _ in 0..100 {
            let p = random_visible_point(&mut rng);
            let l = interaction_matrix(p.x / p.z, p.y / p.z, p.z);
            for k in 0..6 {
                let twist = Vector6::ith(k, h);
                let (plus, minus) = (after_motion(&p, &twist), after_motion(&p, &-twist));
                let dx = (plus.x / plus.z - minus.x / minus.z) / (2.0 * h);
                let dy = (plus.y / plus.z - minus.y / minus.z) / (2.0 * h);
                let error = (l[(0, k)] - dx).abs().max((l[(1, k)] - dy).abs());
                assert!(error < 1e-6, "{p} column {k}: {error}");
            }
        }
    }

    #[test]
    fn pixel_interaction_matrix_matches_finite_differences() {
        let cam = skewed();
        let mut rng = StdRng::seed_from_u64(22);
        let h = 1e-6;
        for _ in 0..100 {
            let p = random_visible_point(&mut rng);
            let l = cam.pixel_interaction_matrix(&p).expect("in front");
            for k in 0..6 {
                let twist = Vector6::ith(k, h);
                let plus = cam.project(&after_motion(&p, &twist)).expect("in front");
                let minus = cam.project(&after_motion(&p, &-twist)).expect("in front");
                for row in 0..2 {
                    let fd = (plus[row] - minus[row]) / (2.0 * h);
                    // Entries reach ~1e4 px per unit twist; rounding in
                    // (u+ - u-) / 2h is ~1e-13 px / 1e-6 relative to that.
                    let tolerance = 1e-6 * l.amax().max(1.0);
                    assert!((l[(row, k)] - fd).abs() < tolerance, "{p} ({row}, {k})");
                }
            }
        }
    }

    #[test]
    fn pixel_jacobian_matches_finite_differences_through_kinematics() {
        let (cam, arm, e_t_c) = (
            CameraIntrinsics::thesis_xc_hr70(),
            ArmModel::crs_a465(),
            model_e_t_c(),
        );
        let mut rng = StdRng::seed_from_u64(23);
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for _ in 0..100 {
            let q = random_in_limits(&mut rng, arm.limits());
            let b_t_o = Isometry3::from_parts(
                Translation3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5),
                    0.2,
                ),
                rotation_from_zyx([rng.random_range(-3.0..3.0), 0.3, -0.2]),
            );
            let p_c = random_visible_point(&mut rng);
            let o_p = b_t_o.inverse() * arm.camera_pose(&q, &e_t_c) * p_c;
            let (uv, j) = cam
                .pixel_jacobian(&arm, &q, &e_t_c, &b_t_o, &o_p)
                .expect("in front");
            let through_fk = |q: &JointVector| {
                cam.project(&(arm.camera_pose(q, &e_t_c).inverse() * b_t_o * o_p))
                    .expect("in front")
            };
            let direct = through_fk(&q);
            assert!((uv[0] - direct[0]).abs() < 1e-9 && (uv[1] - direct[1]).abs() < 1e-9);
            let tolerance = 1e-6 * j.amax().max(1.0);
            for i in 0..6 {
                let (mut plus, mut minus) = (q, q);
                plus[i] += h;
                minus[i] -= h;
                let (up, um) = (through_fk(&plus), through_fk(&minus));
                for row in 0..2 {
                    let error = (j[(row, i)] - (up[row] - um[row]) / (2.0 * h)).abs();
                    worst = worst.max(error / j.amax().max(1.0));
                    assert!(error < tolerance, "{q:?} ({row}, {i}): {error} px/rad");
                }
            }
        }
        assert!(worst < 1e-6, "{worst}");
    }

    #[test]
    fn validation_and_config_parsing() {
        assert!(CameraIntrinsics::thesis_xc_hr70().validate().is_ok());
        let bad = CameraIntrinsics {
            skew_rad: 0.0,
            ..CameraIntrinsics::thesis_xc_hr70()
        };
        assert!(matches!(
            bad.validate(),
            Err(CameraError::InvalidIntrinsic {
                field: "skew_rad",
                ..
            })
        ));
        let bad = CameraIntrinsics {
            focal_m: -0.004,
            ..CameraIntrinsics::thesis_xc_hr70()
        };
        assert!(bad.validate().is_err());
        let text = "focal_m = 0.0048\nku_px_per_m = 215053.76\nkv_px_per_m = 215053.76\n\
                    u0_px = 512.0\nv0_px = 384.0\nskew_rad = 1.5707963\nwidth_px = 1024\nheight_px = 768\n";
        assert!(toml::from_str::<CameraIntrinsics>(text).is_ok());
        let extra = format!("{text}gamma = 1.0\n");
        assert!(toml::from_str::<CameraIntrinsics>(&extra).is_err());
    }
}

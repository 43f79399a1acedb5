//! Output equations z = G(x) (thesis eqs. 4.35-4.38) and their Jacobian C
//! (eq. D.4): pixel projections of the MODEL's object points through the
//! MODEL's intrinsics.
//!
//! c p_j = cRo(a) o p_j + c p_o (eq. 4.35), (u, v) = C (X/Z, Y/Z, 1)
//! (eq. 4.36 with the skew of eq. 3.3). With dR = [E(a) da]x R,
//! d(c p_j)/da = -[cRo o p_j]x E(a), and d(c p_j)/d(c p_o) = I.

use common::camera::CameraIntrinsics;
use common::geometry::zyx_rate_matrix;
use nalgebra::{Point3, SMatrix};

/// The per-point projection and its pose-perturbation derivative, shared
/// with PnP.
pub use common::pnp::{pose_measurement, projection_derivative};

use crate::state::{ANG, POS, STATE_DIM, StateVector, angles, c_t_o};

/// One model point's predicted pixel (u, v) and its 2 x 12 row block of C;
/// `None` if the point is not in front of the camera.
pub fn point_measurement(
    x: &StateVector,
    o_p: &Point3<f64>,
    intrinsics: &CameraIntrinsics,
) -> Option<([f64; 2], SMatrix<f64, 2, STATE_DIM>)> {
    let pose = c_t_o(x);
    let e = zyx_rate_matrix(angles(x));
    let (uv, d_pose) = pose_measurement(&pose, o_p, intrinsics)?;
    let mut c = SMatrix::<f64, 2, STATE_DIM>::zeros();
    c.fixed_view_mut::<2, 3>(0, POS)
        .copy_from(&d_pose.fixed_view::<2, 3>(0, 0));
    c.fixed_view_mut::<2, 3>(0, ANG)
        .copy_from(&(d_pose.fixed_view::<2, 3>(0, 3) * e));
    Some((uv, c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::from_pose;
    use common::geometry::rotation_from_zyx;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn skewed_camera() -> CameraIntrinsics {
        CameraIntrinsics {
            skew_rad: 85f64.to_radians(),
            kv_px_per_m: 2.0e5,
            ..CameraIntrinsics::thesis_xc_hr70()
        }
    }

    fn random_pose(rng: &mut StdRng) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                rng.random_range(0.2..0.6),
            ),
            rotation_from_zyx([
                rng.random_range(-3.0..3.0),
                rng.random_range(-1.5..1.5),
                rng.random_range(-3.0..3.0),
            ]),
        )
    }

    #[test]
    fn measurement_jacobian_matches_finite_differences() {
        let mut rng = StdRng::seed_from_u64(61);
        let cam = skewed_camera();
        let h = 1e-7;
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let x = from_pose(&random_pose(&mut rng));
            let o_p = Point3::from(Vector3::from_fn(|_, _| rng.random_range(-0.08..0.08)));
            let (uv, c) = point_measurement(&x, &o_p, &cam).expect("in front");
            let direct = cam.project(&(c_t_o(&x) * o_p)).expect("in front");
            assert!((uv[0] - direct[0]).abs() < 1e-12 && (uv[1] - direct[1]).abs() < 1e-12);
            for k in 0..STATE_DIM {
                let (mut xp, mut xm) = (x, x);
                xp[k] += h;
                xm[k] -= h;
                let up = point_measurement(&xp, &o_p, &cam).expect("in front").0;
                let um = point_measurement(&xm, &o_p, &cam).expect("in front").0;
                for row in 0..2 {
                    let fd = (up[row] - um[row]) / (2.0 * h);
                    worst = worst.max((c[(row, k)] - fd).abs() / c.amax().max(1.0));
                }
            }
        }
        println!("C vs finite differences: worst relative error {worst:.1e}");
        assert!(worst < 1e-6, "worst relative error {worst}");
    }

    #[test]
    fn pose_perturbation_jacobian_matches_finite_differences() {
        let mut rng = StdRng::seed_from_u64(62);
        let cam = skewed_camera();
        let h = 1e-7;
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let pose = random_pose(&mut rng);
            let o_p = Point3::from(Vector3::from_fn(|_, _| rng.random_range(-0.08..0.08)));
            let (_, d) = pose_measurement(&pose, &o_p, &cam).expect("in front");
            for k in 0..6 {
                let moved = |t: f64| {
                    let mut delta = nalgebra::Vector6::zeros();
                    delta[k] = t;
                    let dp = Translation3::new(delta[0], delta[1], delta[2]);
                    let dr = UnitQuaternion::from_scaled_axis(Vector3::new(
                        delta[3], delta[4], delta[5],
                    ));
                    let shifted = Isometry3::from_parts(
                        Translation3::from(pose.translation.vector + dp.vector),
                        dr * pose.rotation,
                    );
                    pose_measurement(&shifted, &o_p, &cam).expect("in front").0
                };
                let (up, um) = (moved(h), moved(-h));
                for row in 0..2 {
                    let fd = (up[row] - um[row]) / (2.0 * h);
                    worst = worst.max((d[(row, k)] - fd).abs() / d.amax().max(1.0));
                }
            }
        }
        println!("PnP pose Jacobian vs finite differences: worst relative error {worst:.1e}");
        assert!(worst < 1e-6, "worst relative error {worst}");
    }

    #[test]
    fn points_behind_the_camera_do_not_project() {
        let x = from_pose(&Isometry3::translation(0.0, 0.0, -0.3));
        let cam = CameraIntrinsics::thesis_xc_hr70();
        assert!(point_measurement(&x, &Point3::origin(), &cam).is_none());
        let nan = Point3::new(f64::NAN, 0.0, 1.0);
        assert!(projection_derivative(&cam, &nan).is_none());
    }
}

//! The camera-twist input u_obsv (thesis eq. 4.26) from two camera poses.
//!
//! The prediction holds the camera twist constant over a step. The twist
//! that reproduces the camera's displacement between two frames exactly is
//! the mean body twist xi = log(bTc_prev^-1 bTc_now) / dt (the SE(3) log), so
//! a caller that knows the model camera pose at both exposures should pass
//! this rather than the instantaneous J(q) qd at one end of the step, whose
//! error grows with the camera's acceleration.

use common::geometry::{skew, theta_r_from_rotation};
use nalgebra::{Isometry3, Matrix3, Vector6};

/// Below this rotation angle the SE(3) log uses its Taylor series, rad.
const SMALL_ANGLE_RAD: f64 = 1e-6;

/// Mean camera twist [v; omega] over `dt_s` in the camera frame (m/s,
/// rad/s); `None` unless `dt_s` is finite and positive.
pub fn mean_camera_twist(
    b_t_c_prev: &Isometry3<f64>,
    b_t_c_now: &Isometry3<f64>,
    dt_s: f64,
) -> Option<Vector6<f64>> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return None;
    }
    let motion = b_t_c_prev.inverse() * b_t_c_now;
    let w = theta_r_from_rotation(motion.rotation);
    let theta = w.norm();
    let k = skew(&w);
    // V^-1 of t = V v for exp([v; w]).
    let coefficient = if theta < SMALL_ANGLE_RAD {
        1.0 / 12.0
    } else {
        (1.0 - theta * theta.sin() / (2.0 * (1.0 - theta.cos()))) / (theta * theta)
    };
    let v_inv = Matrix3::identity() - k * 0.5 + k * k * coefficient;
    let v = v_inv * motion.translation.vector;
    let twist = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z) / dt_s;
    twist.iter().all(|x| x.is_finite()).then_some(twist)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::CameraTwist;
    use crate::state::{c_t_o, from_pose};
    use crate::transition::{StepInput, predict};
    use common::config::DlsConfig;
    use common::geometry::rotation_from_zyx;
    use nalgebra::{Translation3, Vector3};

    #[test]
    fn mean_twist_reproduces_the_displacement_in_the_prediction() {
        let dls = DlsConfig {
            kappa_max: 0.02,
            eps: 0.04,
        };
        let dt = 1.0 / 30.0;
        for (w, v) in [
            (Vector3::new(0.3, -0.2, 0.5), Vector3::new(0.05, 0.1, -0.02)),
            (Vector3::zeros(), Vector3::new(0.1, 0.0, 0.0)),
            (Vector3::new(1e-8, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.1)),
        ] {
            let b_t_c0 = Isometry3::from_parts(
                Translation3::new(0.1, 0.4, 0.5),
                rotation_from_zyx([0.3, 2.8, -0.4]),
            );
            let b_t_c1 = b_t_c0 * Isometry3::new(v * dt, w * dt);
            let twist = mean_camera_twist(&b_t_c0, &b_t_c1, dt).expect("finite");
            let b_t_o = Isometry3::from_parts(
                Translation3::new(0.12, 0.45, 0.17),
                rotation_from_zyx([2.3, 0.1, 0.05]),
            );
            let x = from_pose(&(b_t_c0.inverse() * b_t_o));
            let input = StepInput {
                twist: CameraTwist {
                    v_m_s: twist.fixed_rows::<3>(0).into_owned(),
                    w_rad_s: twist.fixed_rows::<3>(3).into_owned(),
                },
                b_r_c_end: b_t_c1.rotation.to_rotation_matrix(),
                dt_s: dt,
            };
            let predicted = c_t_o(&predict(&x, &input, &dls).0);
            let truth = b_t_c1.inverse() * b_t_o;
            let error = (predicted.to_homogeneous() - truth.to_homogeneous()).amax();
            assert!(error < 1e-9, "{error}");
        }
        let pose = Isometry3::identity();
        assert!(mean_camera_twist(&pose, &pose, 0.0).is_none());
    }
}

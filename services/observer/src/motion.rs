//! Continuous relative-motion model dx/dt = f(x, u) behind the state
//! difference equations (thesis eqs. 4.29-4.34), derived in full instead of
//! the shorthand of eq. 4.27 (docs/DESIGN.md §12 (errata)).
//!
//! With cRb the camera orientation's transpose, (v_c, w_c) the camera twist
//! in the camera frame (eq. 4.26) and (v_o, w_o) the object-origin velocity
//! and angular velocity in the base frame (eq. 4.25):
//!
//!   c p_o = cRb (b p_o - b p_c), d(cRb)/dt = -[w_c]x cRb, so
//!   d(c p_o)/dt = -v_c - w_c x c p_o + cRb v_o,
//!   d(cRo)/dt  = [cRb w_o - w_c]x cRo,
//!   d(phi, alpha, psi)/dt = D(a) (cRb w_o - w_c)   (eq. 4.30, D of `rate_inverse`),
//!   d(v_o)/dt = d(w_o)/dt = 0                      (constant velocity, eq. 4.34).
//!
//! v_o is the velocity of the object-frame origin, so the object's own
//! rotation adds nothing to d(c p_o)/dt.

use common::config::DlsConfig;
use common::geometry::skew;
use nalgebra::{Matrix3, Vector3};

use crate::rate_inverse::rate_inverse;
use crate::state::{ANG, OMEGA, POS, StateMatrix, StateVector, VEL};
use crate::state::{angles, omega_base, translation, velocity_base};

/// The camera twist input u_obsv (eq. 4.26), in the camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraTwist {
    /// Velocity of the camera origin, m/s.
    pub v_m_s: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub w_rad_s: Vector3<f64>,
}

/// f(x, u) at one instant, with `c_r_b` the camera orientation then.
pub fn derivative(
    x: &StateVector,
    u: &CameraTwist,
    c_r_b: &Matrix3<f64>,
    dls: &DlsConfig,
) -> StateVector {
    let p = translation(x);
    let w_rel = c_r_b * omega_base(x) - u.w_rad_s;
    let mut xd = StateVector::zeros();
    let p_dot = -u.v_m_s - u.w_rad_s.cross(&p) + c_r_b * velocity_base(x);
    xd.fixed_rows_mut::<3>(POS).copy_from(&p_dot);
    let a_dot = rate_inverse(angles(x), dls).d * w_rel;
    xd.fixed_rows_mut::<3>(ANG).copy_from(&a_dot);
    xd
}

/// df/dx at one instant (the continuous-time A of eq. D.2 before discretisation).
pub fn derivative_jacobian(
    x: &StateVector,
    u: &CameraTwist,
    c_r_b: &Matrix3<f64>,
    dls: &DlsConfig,
) -> StateMatrix {
    let rate = rate_inverse(angles(x), dls);
    let w_rel = c_r_b * omega_base(x) - u.w_rad_s;
    let mut a = StateMatrix::zeros();
    a.fixed_view_mut::<3, 3>(POS, POS)
        .copy_from(&-skew(&u.w_rad_s));
    a.fixed_view_mut::<3, 3>(POS, VEL).copy_from(c_r_b);
    a.fixed_view_mut::<3, 3>(ANG, ANG)
        .copy_from(&rate.jacobian_times(&w_rel));
    a.fixed_view_mut::<3, 3>(ANG, OMEGA)
        .copy_from(&(rate.d * c_r_b));
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{c_t_o, from_pose};
    use common::geometry::{rotation_from_zyx, theta_r_from_rotation, zyx_from_rotation};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    pub(crate) fn thesis_dls() -> DlsConfig {
        DlsConfig {
            kappa_max: 0.02,
            eps: 0.04,
        }
    }

    fn random_vector(rng: &mut StdRng, scale: f64) -> Vector3<f64> {
        Vector3::from_fn(|_, _| rng.random_range(-scale..scale))
    }

    fn random_state(rng: &mut StdRng) -> StateVector {
        let pose = Isometry3::from_parts(
            Translation3::from(random_vector(rng, 0.2) + Vector3::new(0.0, 0.0, 0.4)),
            rotation_from_zyx([
                rng.random_range(-3.0..3.0),
                rng.random_range(-1.4..1.4),
                rng.random_range(-3.0..3.0),
            ]),
        );
        let mut x = from_pose(&pose);
        x.fixed_rows_mut::<3>(VEL)
            .copy_from(&random_vector(rng, 0.2));
        x.fixed_rows_mut::<3>(OMEGA)
            .copy_from(&random_vector(rng, 0.5));
        x
    }

    /// The model against rigid-body kinematics: move the camera by its body
    /// twist and the object by its base-frame origin velocity and angular
    /// velocity, and differentiate the resulting cTo numerically.
    #[test]
    fn derivative_matches_rigid_body_motion() {
        let mut rng = StdRng::seed_from_u64(41);
        let dls = thesis_dls();
        let h = 1e-6;
        for _ in 0..100 {
            let x = random_state(&mut rng);
            let u = CameraTwist {
                v_m_s: random_vector(&mut rng, 0.3),
                w_rad_s: random_vector(&mut rng, 0.8),
            };
            let b_t_c = Isometry3::new(random_vector(&mut rng, 0.5), random_vector(&mut rng, 2.0));
            let b_t_o0 = b_t_c * c_t_o(&x);
            let c_t_o_at = |t: f64| {
                let b_t_ct = b_t_c * Isometry3::new(u.v_m_s * t, u.w_rad_s * t);
                let rotation =
                    UnitQuaternion::from_scaled_axis(omega_base(&x) * t) * b_t_o0.rotation;
                let origin = b_t_o0.translation.vector + velocity_base(&x) * t;
                b_t_ct.inverse() * Isometry3::from_parts(Translation3::from(origin), rotation)
            };
            let (plus, minus) = (c_t_o_at(h), c_t_o_at(-h));
            let p_dot_fd = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
            let a_plus = Vector3::from(zyx_from_rotation(plus.rotation));
            let a_minus = Vector3::from(zyx_from_rotation(minus.rotation));
            let a_dot_fd = (a_plus - a_minus) / (2.0 * h);
            let c_r_b = b_t_c.rotation.inverse().to_rotation_matrix().into_inner();
            let xd = derivative(&x, &u, &c_r_b, &dls);
            assert!((xd.fixed_rows::<3>(POS) - p_dot_fd).amax() < 1e-8);
            // Angle rates are exact away from the damped region only.
            if x[ANG + 1].cos() > 0.2 {
                let tol = 1e-6 * a_dot_fd.amax().max(1.0);
                assert!((xd.fixed_rows::<3>(ANG) - a_dot_fd).amax() < tol);
            }
            assert!(xd.rows(VEL, 6).iter().all(|v| *v == 0.0));
            // Orientation check independent of the angle parameterisation.
            let w_rel_fd =
                theta_r_from_rotation(plus.rotation * minus.rotation.inverse()) / (2.0 * h);
            let w_rel = c_r_b * omega_base(&x) - u.w_rad_s;
            assert!((w_rel - w_rel_fd).amax() < 1e-8);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut rng = StdRng::seed_from_u64(42);
        let dls = thesis_dls();
        let h = 1e-7;
        let mut worst: f64 = 0.0;
        for trial in 0..100 {
            let mut x = random_state(&mut rng);
            if trial % 10 == 0 {
                x[ANG + 1] = 1.56; // inside the damped region
            }
            let u = CameraTwist {
                v_m_s: random_vector(&mut rng, 0.3),
                w_rad_s: random_vector(&mut rng, 0.8),
            };
            let c_r_b = rotation_from_zyx([0.3, -1.0, 2.0])
                .to_rotation_matrix()
                .into_inner();
            let a = derivative_jacobian(&x, &u, &c_r_b, &dls);
            for k in 0..12 {
                let mut xp = x;
                let mut xm = x;
                xp[k] += h;
                xm[k] -= h;
                let fd = (derivative(&xp, &u, &c_r_b, &dls) - derivative(&xm, &u, &c_r_b, &dls))
                    / (2.0 * h);
                let error = (a.column(k) - fd).amax() / a.amax().max(1.0);
                worst = worst.max(error);
            }
        }
        println!("continuous A vs finite differences: worst relative error {worst:.1e}");
        assert!(worst < 1e-6, "worst relative error {worst}");
    }
}

//! State difference equations x_k = F(x_{k-1}, u_{k-1}) (thesis eq. 4.40)
//! and their Jacobian A (eq. D.2).
//!
//! Discretisation: one classical Runge-Kutta (RK4) step of the continuous
//! model of `motion` over dt, instead of the thesis's Euler step (eq. 4.29).
//! The camera twist is held constant over the step, so the camera
//! orientation inside the step follows cRb(t) = exp([w_c] (t_k - t)) cRb(t_k)
//! exactly; the object velocities are constant (eq. 4.34). A is the exact
//! derivative of this discrete map, obtained by differentiating each stage.

use common::config::DlsConfig;
use nalgebra::{Matrix3, Rotation3};

use crate::motion::{CameraTwist, derivative, derivative_jacobian};
use crate::state::{StateMatrix, StateVector};

/// Everything the prediction needs besides the state.
#[derive(Debug, Clone, Copy)]
pub struct StepInput {
    pub twist: CameraTwist,
    /// Camera orientation in the base frame at the END of the step (the
    /// time of the measurement), bRc.
    pub b_r_c_end: Rotation3<f64>,
    /// Step length, s.
    pub dt_s: f64,
}

impl StepInput {
    /// cRb at `before_end_s` seconds before the end of the step.
    fn c_r_b(&self, before_end_s: f64) -> Matrix3<f64> {
        let back = Rotation3::new(self.twist.w_rad_s * before_end_s);
        (back * self.b_r_c_end.inverse()).into_inner()
    }
}

/// F(x, u) (eq. D.1) and A = dF/dx (eq. D.2) by one RK4 step.
pub fn predict(x: &StateVector, input: &StepInput, dls: &DlsConfig) -> (StateVector, StateMatrix) {
    let h = input.dt_s;
    let u = &input.twist;
    let identity = StateMatrix::identity();
    let r_start = input.c_r_b(h);
    let r_mid = input.c_r_b(h / 2.0);
    let r_end = input.c_r_b(0.0);

    let k1 = derivative(x, u, &r_start, dls);
    let j1 = derivative_jacobian(x, u, &r_start, dls);
    let x2 = x + k1 * (h / 2.0);
    let k2 = derivative(&x2, u, &r_mid, dls);
    let j2 = derivative_jacobian(&x2, u, &r_mid, dls) * (identity + j1 * (h / 2.0));
    let x3 = x + k2 * (h / 2.0);
    let k3 = derivative(&x3, u, &r_mid, dls);
    let j3 = derivative_jacobian(&x3, u, &r_mid, dls) * (identity + j2 * (h / 2.0));
    let x4 = x + k3 * h;
    let k4 = derivative(&x4, u, &r_end, dls);
    let j4 = derivative_jacobian(&x4, u, &r_end, dls) * (identity + j3 * h);

    let next = x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    let a = identity + (j1 + j2 * 2.0 + j3 * 2.0 + j4) * (h / 6.0);
    (next, a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{ANG, OMEGA, VEL, c_t_o, from_pose, omega_base, velocity_base};
    use common::geometry::{rotation_from_zyx, theta_r_from_rotation};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::FRAC_PI_2;

    fn dls() -> DlsConfig {
        DlsConfig {
            kappa_max: 0.02,
            eps: 0.04,
        }
    }

    fn random_vector(rng: &mut StdRng, scale: f64) -> Vector3<f64> {
        Vector3::from_fn(|_, _| rng.random_range(-scale..scale))
    }

    fn random_case(rng: &mut StdRng) -> (StateVector, StepInput) {
        let pose = Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                0.4,
            ),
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
        let input = StepInput {
            twist: CameraTwist {
                v_m_s: random_vector(rng, 0.3),
                w_rad_s: random_vector(rng, 0.8),
            },
            b_r_c_end: Rotation3::new(random_vector(rng, 2.0)),
            dt_s: 1.0 / 30.0,
        };
        (x, input)
    }

    #[test]
    fn transition_jacobian_matches_finite_differences() {
        let mut rng = StdRng::seed_from_u64(51);
        let h = 1e-7;
        let mut worst: f64 = 0.0;
        for trial in 0..200 {
            let (mut x, input) = random_case(&mut rng);
            if trial % 8 == 0 {
                x[ANG + 1] = if trial % 16 == 0 { 1.565 } else { -FRAC_PI_2 };
            }
            let (_, a) = predict(&x, &input, &dls());
            for k in 0..12 {
                let (mut xp, mut xm) = (x, x);
                xp[k] += h;
                xm[k] -= h;
                let fd =
                    (predict(&xp, &input, &dls()).0 - predict(&xm, &input, &dls()).0) / (2.0 * h);
                worst = worst.max((a.column(k) - fd).amax() / a.amax().max(1.0));
            }
        }
        println!("transition A (RK4) vs finite differences: worst relative error {worst:.1e}");
        assert!(worst < 1e-6, "worst relative error {worst}");
    }

    /// One step against the exact rigid motion with constant twists: the RK4
    /// step is accurate to O(dt^5) per step.
    #[test]
    fn prediction_matches_exact_rigid_motion_over_a_frame() {
        let mut rng = StdRng::seed_from_u64(52);
        let mut worst_m: f64 = 0.0;
        let mut worst_rad: f64 = 0.0;
        for _ in 0..100 {
            let (x, input) = random_case(&mut rng);
            if x[ANG + 1].cos() < 0.3 {
                continue; // the damped region trades exactness for boundedness
            }
            let dt = input.dt_s;
            let b_t_c_end = Isometry3::from_parts(
                Translation3::new(0.3, -0.2, 0.5),
                UnitQuaternion::from_rotation_matrix(&input.b_r_c_end),
            );
            let twist = Vector6::new(
                input.twist.v_m_s.x,
                input.twist.v_m_s.y,
                input.twist.v_m_s.z,
                input.twist.w_rad_s.x,
                input.twist.w_rad_s.y,
                input.twist.w_rad_s.z,
            );
            let b_t_c_start = b_t_c_end * se3_exp(&(twist * dt)).inverse();
            let b_t_o_start = b_t_c_start * c_t_o(&x);
            let b_t_o_end = Isometry3::from_parts(
                Translation3::from(b_t_o_start.translation.vector + velocity_base(&x) * dt),
                UnitQuaternion::from_scaled_axis(omega_base(&x) * dt) * b_t_o_start.rotation,
            );
            let truth = b_t_c_end.inverse() * b_t_o_end;
            let predicted = c_t_o(&predict(&x, &input, &dls()).0);
            worst_m = worst_m.max((predicted.translation.vector - truth.translation.vector).amax());
            worst_rad = worst_rad
                .max(theta_r_from_rotation(predicted.rotation.inverse() * truth.rotation).norm());
        }
        // RK4's local error is O(dt^5) = 4e-8 times the angle dynamics' scale.
        assert!(
            worst_m < 1e-9 && worst_rad < 1e-7,
            "{worst_m} m, {worst_rad} rad"
        );
    }

    /// exp of a body twist [v; w] on SE(3): the pose after moving with the
    /// constant body twist for unit time.
    fn se3_exp(xi: &Vector6<f64>) -> Isometry3<f64> {
        let v = xi.fixed_rows::<3>(0).into_owned();
        let w = xi.fixed_rows::<3>(3).into_owned();
        let theta = w.norm();
        let k = common::geometry::skew(&w);
        let vmat = if theta < 1e-9 {
            Matrix3::identity() + k * 0.5
        } else {
            Matrix3::identity()
                + k * ((1.0 - theta.cos()) / (theta * theta))
                + k * k * ((theta - theta.sin()) / (theta * theta * theta))
        };
        Isometry3::from_parts(
            Translation3::from(vmat * v),
            UnitQuaternion::from_scaled_axis(w),
        )
    }
}

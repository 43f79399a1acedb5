//! The observer state x_obsv (thesis eqs. 4.23-4.25) and its layout.
//!
//! x = [c p_o (m); phi, alpha, psi (rad); v_o (m/s); w_o (rad/s)]: the pose
//! cTo as the object origin in the camera frame plus z-y-x angles with
//! cRo = Rz(phi) Ry(alpha) Rx(psi), then the velocity of the object-frame
//! ORIGIN and the object's angular velocity, both expressed in the base frame.

use std::f64::consts::PI;

use common::geometry::{rotation_from_zyx, zyx_from_rotation};
use nalgebra::{Isometry3, SMatrix, SVector, Translation3, Vector3};

/// Number of states (eq. 4.23).
pub const STATE_DIM: usize = 12;
/// First index of the translation c p_o.
pub const POS: usize = 0;
/// First index of the angles (phi, alpha, psi).
pub const ANG: usize = 3;
/// First index of the object-origin velocity v_o (base frame).
pub const VEL: usize = 6;
/// First index of the object angular velocity w_o (base frame).
pub const OMEGA: usize = 9;
/// Index of alpha, the pitch angle that reaches gimbal lock at ±pi/2.
const ALPHA: usize = ANG + 1;

/// x_obsv.
pub type StateVector = SVector<f64, STATE_DIM>;
/// Covariances and Jacobians over x_obsv.
pub type StateMatrix = SMatrix<f64, STATE_DIM, STATE_DIM>;

/// c p_o, m.
pub fn translation(x: &StateVector) -> Vector3<f64> {
    x.fixed_rows::<3>(POS).into_owned()
}

/// (phi, alpha, psi), rad.
pub fn angles(x: &StateVector) -> [f64; 3] {
    [x[ANG], x[ANG + 1], x[ANG + 2]]
}

/// v_o in the base frame, m/s.
pub fn velocity_base(x: &StateVector) -> Vector3<f64> {
    x.fixed_rows::<3>(VEL).into_owned()
}

/// w_o in the base frame, rad/s.
pub fn omega_base(x: &StateVector) -> Vector3<f64> {
    x.fixed_rows::<3>(OMEGA).into_owned()
}

/// cTo of a state.
pub fn c_t_o(x: &StateVector) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(translation(x)),
        rotation_from_zyx(angles(x)),
    )
}

/// A state at pose `c_t_o` with the velocity states zero (initialisation).
pub fn from_pose(c_t_o: &Isometry3<f64>) -> StateVector {
    let mut x = StateVector::zeros();
    x.fixed_rows_mut::<3>(POS)
        .copy_from(&c_t_o.translation.vector);
    let a = zyx_from_rotation(c_t_o.rotation);
    x.fixed_rows_mut::<3>(ANG).copy_from(&Vector3::from(a));
    x
}

/// Wraps phi and psi into (-pi, pi] and brings alpha back into
/// [-pi/2, pi/2] when integration carried it past gimbal lock, through the
/// identity Rz(phi) Ry(alpha) Rx(psi) = Rz(phi + pi) Ry(pi - alpha) Rx(psi + pi).
/// Both maps are affine with a constant Jacobian, so the covariance is
/// transformed exactly (alpha's row and column change sign).
pub fn canonicalise(x: &mut StateVector, p: &mut StateMatrix) {
    let alpha = wrap_angle(x[ALPHA]);
    x[ALPHA] = alpha;
    if alpha.abs() > PI / 2.0 {
        x[ALPHA] = if alpha > 0.0 { PI - alpha } else { -PI - alpha };
        x[ANG] += PI;
        x[ANG + 2] += PI;
        for k in 0..STATE_DIM {
            p[(ALPHA, k)] = -p[(ALPHA, k)];
            p[(k, ALPHA)] = -p[(k, ALPHA)];
        }
    }
    x[ANG] = wrap_angle(x[ANG]);
    x[ANG + 2] = wrap_angle(x[ANG + 2]);
}

/// The equivalent angle in (-pi, pi].
pub fn wrap_angle(angle_rad: f64) -> f64 {
    let wrapped = (angle_rad + PI).rem_euclid(2.0 * PI) - PI;
    if wrapped == -PI { PI } else { wrapped }
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::geometry::theta_r_from_rotation;

    #[test]
    fn pose_round_trip_and_canonical_angles_keep_the_rotation() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.01, -0.02, 0.35),
            rotation_from_zyx([0.3, -0.4, 2.0]),
        );
        let x = from_pose(&pose);
        assert!((c_t_o(&x).to_homogeneous() - pose.to_homogeneous()).amax() < 1e-12);
        assert!(x.rows(VEL, 6).iter().all(|v| *v == 0.0));

        for raw in [[0.3, 2.0, -0.5], [7.0, -1.9, -4.0], [-3.1, 3.0, 3.1]] {
            let mut y = x;
            y.fixed_rows_mut::<3>(ANG).copy_from(&Vector3::from(raw));
            let before = rotation_from_zyx(raw);
            let mut p = StateMatrix::identity();
            p[(ALPHA, 0)] = 0.1;
            p[(0, ALPHA)] = 0.1;
            canonicalise(&mut y, &mut p);
            let a = angles(&y);
            assert!(a[1].abs() <= PI / 2.0 && a[0].abs() <= PI && a[2].abs() <= PI);
            let after = rotation_from_zyx(a);
            assert!(theta_r_from_rotation(before.inverse() * after).norm() < 1e-12);
            assert!((p - p.transpose()).amax() == 0.0);
        }
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
    }
}

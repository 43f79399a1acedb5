//! The IBVS law (thesis eq. 3.21 with the damped least-squares inverses of
//! Appendix C, eqs. C.1-C.3), once for everything that servos on image
//! features: the `ibvs` controller and the planner's virtual IBVS (5.6.2).

use nalgebra::{DMatrix, DVector, Isometry3, Vector6};

use crate::robot::{ArmModel, JointVector, dls_inverse, dls_inverse_dyn};

/// Why the law gives no velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum LawError {
    #[error("no damped least-squares inverse of {0} (non-finite entries or no SVD)")]
    Dls(&'static str),
    #[error("the law's output is not finite")]
    NotFinite,
}

/// v_c = -lambda L^+ e (eq. 3.21) with the DLS inverse of the stacked
/// interaction matrix L (2n x 6).
pub fn camera_twist(
    l: &DMatrix<f64>,
    e: &DVector<f64>,
    lambda_per_s: f64,
    kappa_max: f64,
    eps: f64,
) -> Result<Vector6<f64>, LawError> {
    let l_inv =
        dls_inverse_dyn(l, kappa_max, eps).ok_or(LawError::Dls("the interaction matrix L"))?;
    let v = -lambda_per_s * (l_inv * e);
    let twist = Vector6::from_column_slice(v.as_slice());
    twist
        .iter()
        .all(|c| c.is_finite())
        .then_some(twist)
        .ok_or(LawError::NotFinite)
}

/// qd = J_c(q)^+ v_c with the DLS inverse of the camera Jacobian at q.
pub fn joint_velocity(
    arm: &ArmModel,
    q: &JointVector,
    e_t_c: &Isometry3<f64>,
    camera_twist: &Vector6<f64>,
    kappa_max: f64,
    eps: f64,
) -> Result<JointVector, LawError> {
    let j_inv = dls_inverse(&arm.jacobian_camera(q, e_t_c), kappa_max, eps)
        .ok_or(LawError::Dls("the camera Jacobian J_c"))?;
    let qd = j_inv * camera_twist;
    let qd: JointVector = std::array::from_fn(|i| qd[i]);
    qd.iter()
        .all(|v| v.is_finite())
        .then_some(qd)
        .ok_or(LawError::NotFinite)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::interaction_matrix;
    use crate::robot::{DLS_EPS_DEFAULT, DLS_KAPPA_MAX_DEFAULT};

    /// Away from singularities the law inverts exactly: an error that a
    /// twist v would produce gives back -lambda v, and the joint velocity
    /// reproduces the twist through the camera Jacobian.
    #[test]
    fn the_law_inverts_a_known_twist_and_refuses_non_finite_input() {
        let points = [
            (0.1, 0.05, 0.5),
            (-0.1, 0.06, 0.6),
            (0.08, -0.1, 0.55),
            (-0.07, -0.08, 0.45),
        ];
        let mut l = DMatrix::zeros(8, 6);
        for (i, (x, y, z)) in points.iter().enumerate() {
            l.fixed_view_mut::<2, 6>(2 * i, 0)
                .copy_from(&interaction_matrix(*x, *y, *z));
        }
        let v = Vector6::new(0.01, -0.02, 0.005, 0.01, 0.02, -0.03);
        let e = &l * DVector::from_column_slice(v.as_slice());
        let (k, eps) = (DLS_KAPPA_MAX_DEFAULT, DLS_EPS_DEFAULT);
        let twist = camera_twist(&l, &e, 0.5, k, eps).expect("twist");
        assert!((twist + 0.5 * v).norm() < 1e-9, "{twist}");
        let arm = ArmModel::crs_a465();
        let q = [1.6, 1.3, -2.6, 0.02, -1.7, 0.5];
        let e_t_c = Isometry3::translation(0.0, -0.085, 0.07);
        let qd = joint_velocity(&arm, &q, &e_t_c, &twist, k, eps).expect("qd");
        let back = arm.jacobian_camera(&q, &e_t_c) * nalgebra::Vector6::from_column_slice(&qd);
        assert!((back - twist).norm() < 1e-9, "{back}");
        let mut bad = e.clone();
        bad[3] = f64::NAN;
        assert!(camera_twist(&l, &bad, 0.5, k, eps).is_err());
        let mut nan_l = l.clone();
        nan_l[(0, 0)] = f64::NAN;
        assert_eq!(
            camera_twist(&nan_l, &e, 0.5, k, eps),
            Err(LawError::Dls("the interaction matrix L"))
        );
    }
}

//! Damped least-squares inverse, thesis Appendix C (eqs. C.1-C.3).

use nalgebra::{DMatrix, Matrix6};

/// kappa_max of eq. C.3 used in the thesis simulations (4.5.4).
pub const DLS_KAPPA_MAX_DEFAULT: f64 = 0.02;
/// Size epsilon of the singular region of eq. C.3 (4.5.4).
pub const DLS_EPS_DEFAULT: f64 = 0.04;
/// Bounds the SVD sweeps so a pathological matrix cannot hang a control loop.
const SVD_MAX_ITERATIONS: usize = 10_000;

/// kappa^2 of eq. C.3: zero outside the singular region (sigma_min >= eps),
/// rising smoothly to kappa_max^2 at sigma_min = 0.
pub fn dls_damping_squared(sigma_min: f64, kappa_max: f64, eps: f64) -> f64 {
    if sigma_min >= eps {
        0.0
    } else {
        (1.0 - (sigma_min / eps).powi(2)) * kappa_max * kappa_max
    }
}

/// (J^T J + kappa^2 I)^-1 J^T (eq. C.1) for the robot Jacobian, with kappa
/// from eq. C.3. `None` if J or the parameters are not finite or the SVD
/// does not converge.
pub fn dls_inverse(j: &Matrix6<f64>, kappa_max: f64, eps: f64) -> Option<Matrix6<f64>> {
    let inverse = dls_inverse_dyn(
        &DMatrix::from_column_slice(6, 6, j.as_slice()),
        kappa_max,
        eps,
    )?;
    Some(Matrix6::from_column_slice(inverse.as_slice()))
}

/// Eq. C.1 for any m x n J (e.g. the 2n x 6 stacked IBVS Jacobian), returning
/// n x m. Evaluated through the SVD J = U S V^T as V diag(s / (s^2 + kappa^2))
/// U^T, which is algebraically C.1 but avoids squaring the condition number.
/// sigma_min is the smallest of the min(m, n) singular values; for a wide J
/// (m < n) C.1 at kappa = 0 is read as its limit, the pseudo-inverse.
pub fn dls_inverse_dyn(j: &DMatrix<f64>, kappa_max: f64, eps: f64) -> Option<DMatrix<f64>> {
    let finite = j.iter().all(|x| x.is_finite()) && kappa_max.is_finite() && eps.is_finite();
    if j.is_empty() || !finite {
        return None;
    }
    let svd = j
        .clone()
        .try_svd(true, true, f64::EPSILON, SVD_MAX_ITERATIONS)?;
    let u = svd.u.as_ref()?;
    let v_t = svd.v_t.as_ref()?;
    let sigma_min = svd.singular_values.min();
    let kappa_sq = dls_damping_squared(sigma_min, kappa_max, eps);
    let gains = svd.singular_values.map(|s| {
        let denominator = s * s + kappa_sq;
        // A zero singular value with no damping contributes nothing, as in
        // the pseudo-inverse.
        if denominator > 0.0 {
            s / denominator
        } else {
            0.0
        }
    });
    Some(v_t.transpose() * DMatrix::from_diagonal(&gains) * u.transpose())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::ArmModel;
    use crate::robot::tests::random_in_limits;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    fn smallest_singular_value(j: &Matrix6<f64>) -> f64 {
        j.singular_values().min()
    }

    #[test]
    fn equals_exact_inverse_outside_singular_region() {
        let arm = ArmModel::crs_a465();
        let mut rng = StdRng::seed_from_u64(5);
        let mut checked = 0;
        while checked < 50 {
            let j = arm.jacobian_base(&random_in_limits(&mut rng, arm.limits()));
            if smallest_singular_value(&j) < DLS_EPS_DEFAULT {
                continue;
            }
            checked += 1;
            let dls = dls_inverse(&j, DLS_KAPPA_MAX_DEFAULT, DLS_EPS_DEFAULT).expect("finite J");
            let exact = j.try_inverse().expect("sigma_6 >= eps");
            assert!((dls - exact).amax() < 1e-9 * exact.amax().max(1.0));
        }
    }

    #[test]
    fn finite_and_bounded_at_exact_singularity() {
        // q5 = 0 aligns joint axes 4 and 6: J has rank 5.
        let arm = ArmModel::crs_a465();
        let j = arm.jacobian_base(&[0.3, 1.0, -1.2, 0.4, 0.0, 0.5]);
        assert!(smallest_singular_value(&j) < 1e-12);
        let (kappa_max, eps) = (DLS_KAPPA_MAX_DEFAULT, DLS_EPS_DEFAULT);
        let dls = dls_inverse(&j, kappa_max, eps).expect("finite J");
        assert!(dls.iter().all(|x| x.is_finite()));
        // Largest possible gain s / (s^2 + kappa(s)^2) over s of eq. C.3.
        let bound =
            (1.0 / eps).max(1.0 / (2.0 * kappa_max * (1.0 - (kappa_max / eps).powi(2)).sqrt()));
        let norm = dls.singular_values().max();
        assert!(norm <= bound * (1.0 + 1e-9), "{norm} > {bound}");
        // The price is a tracking error: J J+ J - J = U diag(s k^2 / (s^2 + k^2)) V^T,
        // at most kappa_max / 2.
        let residual = (j * dls * j - j).amax();
        assert!(residual <= kappa_max / 2.0 + 1e-12, "{residual}");
    }

    #[test]
    fn damping_is_continuous_at_the_region_border() {
        let eps = DLS_EPS_DEFAULT;
        let at = |sigma_6: f64| {
            let j =
                Matrix6::from_diagonal(&nalgebra::Vector6::new(2.0, 1.5, 1.0, 0.5, 0.2, sigma_6));
            dls_inverse(&j, DLS_KAPPA_MAX_DEFAULT, eps).expect("finite J")
        };
        assert!((at(eps * (1.0 - 1e-9)) - at(eps * (1.0 + 1e-9))).amax() < 1e-6);
        assert_eq!(dls_damping_squared(0.0, 0.02, eps), 0.02 * 0.02);
        assert_eq!(dls_damping_squared(eps, 0.02, eps), 0.0);
    }

    #[test]
    fn dynamic_variant_handles_stacked_and_wide_jacobians() {
        let mut rng = StdRng::seed_from_u64(9);
        use rand::Rng;
        for rows in [4, 6, 8, 20] {
            let j = DMatrix::from_fn(rows, 6, |_, _| rng.random_range(-1.0..1.0));
            let inv = dls_inverse_dyn(&j, 0.0, 0.0).expect("finite J");
            assert_eq!(inv.shape(), (6, rows));
            // Undamped it is the pseudo-inverse: J J+ J = J.
            assert!((&j * &inv * &j - &j).amax() < 1e-9);
        }
        assert!(dls_inverse_dyn(&DMatrix::zeros(0, 6), 0.02, 0.04).is_none());
        let mut bad = DMatrix::<f64>::identity(6, 6);
        bad[(2, 3)] = f64::NAN;
        assert!(dls_inverse_dyn(&bad, 0.02, 0.04).is_none());
    }
}

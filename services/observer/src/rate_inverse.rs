//! Damped inverse of the z-y-x rate matrix: the J_phi_alpha_psi^-1 of
//! eq. 4.30, kept finite at gimbal lock by the damped least-squares inverse
//! of Appendix C (eqs. C.1, C.3), as 4.3.5 prescribes.
//!
//! E(a) = Rz(phi) E0(alpha) maps angle rates to the angular velocity in the
//! parent frame (`common::geometry::zyx_rate_matrix`), with
//! E0 = [[0, 0, c], [0, 1, 0], [1, 0, -s]] (s, c = sin, cos alpha).
//! E^T E has eigenvalues 1 and 1 ± s, so sigma_min = sqrt(1 - |s|) in closed
//! form, and D = (E^T E + k^2 I)^-1 E^T = D0(alpha) Rz(phi)^T with
//! D0 = 1/(a^2 - s^2) [[s c, 0, a - s^2], [0, (a^2 - s^2)/a, 0], [a c, 0, -s k^2]],
//! a = 1 + k^2. Undamped (k = 0) this is the exact inverse of E.

use common::config::DlsConfig;
use common::robot::dls_damping_squared;
use nalgebra::{Matrix3, Vector3};

/// D(a) and its partial derivatives with respect to phi and alpha (D does
/// not depend on psi).
#[derive(Debug, Clone, Copy)]
pub struct RateInverse {
    /// d(phi, alpha, psi)/dt = D omega_parent.
    pub d: Matrix3<f64>,
    pub d_dphi: Matrix3<f64>,
    pub d_dalpha: Matrix3<f64>,
}

/// kappa^2 of eq. C.3 for E at pitch alpha, and d(kappa^2)/d(alpha).
fn damping(alpha_rad: f64, dls: &DlsConfig) -> (f64, f64) {
    let s = alpha_rad.sin();
    let sigma_min = (1.0 - s.abs()).max(0.0).sqrt();
    let k2 = dls_damping_squared(sigma_min, dls.kappa_max, dls.eps);
    // Inside the region k^2 = kappa_max^2 (|s| - 1 + eps^2) / eps^2.
    let dk2 = if k2 > 0.0 {
        dls.kappa_max * dls.kappa_max / (dls.eps * dls.eps) * s.signum() * alpha_rad.cos()
    } else {
        0.0
    };
    (k2, dk2)
}

/// D(a) = DLS inverse of E(a) (eq. 4.30 with 4.3.5), with derivatives.
pub fn rate_inverse(angles_rad: [f64; 3], dls: &DlsConfig) -> RateInverse {
    let [phi, alpha, _] = angles_rad;
    let (s, c) = alpha.sin_cos();
    let (k2, dk2) = damping(alpha, dls);
    let a = 1.0 + k2;
    let den = a * a - s * s;
    let dden = 2.0 * a * dk2 - 2.0 * s * c;
    // Quotient rule for n / den given dn / dalpha.
    let q = |n: f64, dn: f64| (n / den, (dn * den - n * dden) / (den * den));
    let (d00, e00) = q(s * c, c * c - s * s);
    let (d02, e02) = q(a - s * s, dk2 - 2.0 * s * c);
    let (d20, e20) = q(a * c, dk2 * c - a * s);
    let (d22, e22) = q(-s * k2, -c * k2 - s * dk2);
    let (d11, e11) = (1.0 / a, -dk2 / (a * a));
    #[rustfmt::skip]
    let d0 = Matrix3::new(
        d00, 0.0, d02,
        0.0, d11, 0.0,
        d20, 0.0, d22,
    );
    #[rustfmt::skip]
    let d0_dalpha = Matrix3::new(
        e00, 0.0, e02,
        0.0, e11, 0.0,
        e20, 0.0, e22,
    );
    let (sp, cp) = phi.sin_cos();
    #[rustfmt::skip]
    let rz_t = Matrix3::new(
        cp, sp, 0.0,
        -sp, cp, 0.0,
        0.0, 0.0, 1.0,
    );
    #[rustfmt::skip]
    let drz_t = Matrix3::new(
        -sp, cp, 0.0,
        -cp, -sp, 0.0,
        0.0, 0.0, 0.0,
    );
    RateInverse {
        d: d0 * rz_t,
        d_dphi: d0 * drz_t,
        d_dalpha: d0_dalpha * rz_t,
    }
}

impl RateInverse {
    /// d(D omega)/d(phi, alpha, psi) for a fixed omega: 3x3, last column zero.
    pub fn jacobian_times(&self, omega: &Vector3<f64>) -> Matrix3<f64> {
        let mut j = Matrix3::zeros();
        j.set_column(0, &(self.d_dphi * omega));
        j.set_column(1, &(self.d_dalpha * omega));
        j
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::geometry::zyx_rate_matrix;
    use common::robot::dls_inverse_dyn;
    use nalgebra::DMatrix;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::FRAC_PI_2;

    fn thesis_dls() -> DlsConfig {
        DlsConfig {
            kappa_max: 0.02,
            eps: 0.04,
        }
    }

    /// Pitches away from lock, inside the damped region (|alpha| > 86.8 deg)
    /// and at lock; none sits on the region border where D is only C0.
    fn pitches(rng: &mut StdRng) -> Vec<f64> {
        let mut v: Vec<f64> = (0..40).map(|_| rng.random_range(-1.45..1.45)).collect();
        v.extend([1.53, 1.56, FRAC_PI_2, -1.55, -FRAC_PI_2, 1.6, 3.0]);
        v
    }

    #[test]
    fn equals_the_generic_dls_inverse_and_the_exact_inverse_away_from_lock() {
        let mut rng = StdRng::seed_from_u64(31);
        let dls = thesis_dls();
        for alpha in pitches(&mut rng) {
            let a = [
                rng.random_range(-3.0..3.0),
                alpha,
                rng.random_range(-3.0..3.0),
            ];
            let e = zyx_rate_matrix(a);
            let generic = dls_inverse_dyn(
                &DMatrix::from_column_slice(3, 3, e.as_slice()),
                dls.kappa_max,
                dls.eps,
            )
            .expect("finite E");
            let d = rate_inverse(a, &dls).d;
            assert!((d - Matrix3::from_column_slice(generic.as_slice())).amax() < 1e-9);
            if alpha.cos().abs() > 0.1 {
                let exact = e.try_inverse().expect("away from lock");
                assert!((d - exact).amax() < 1e-12, "alpha {alpha}");
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let mut rng = StdRng::seed_from_u64(32);
        let dls = thesis_dls();
        let h = 1e-7;
        for alpha in pitches(&mut rng) {
            let a = [rng.random_range(-3.0..3.0), alpha, 0.4];
            let r = rate_inverse(a, &dls);
            let shifted = |i: usize, t: f64| {
                let mut b = a;
                b[i] += t;
                rate_inverse(b, &dls).d
            };
            let fd_phi = (shifted(0, h) - shifted(0, -h)) / (2.0 * h);
            let fd_alpha = (shifted(1, h) - shifted(1, -h)) / (2.0 * h);
            // Relative to the largest derivative: inside the damped region
            // they reach ~400 per rad.
            let scale = r.d_dalpha.amax().max(r.d_dphi.amax()).max(1.0);
            assert!((r.d_dphi - fd_phi).amax() < 1e-6 * scale, "alpha {alpha}");
            assert!(
                (r.d_dalpha - fd_alpha).amax() < 1e-6 * scale,
                "alpha {alpha}"
            );
            assert_eq!(shifted(2, 0.3), r.d);
        }
    }

    #[test]
    fn stays_bounded_at_gimbal_lock() {
        let r = rate_inverse([0.2, FRAC_PI_2, 0.0], &thesis_dls());
        assert!(r.d.iter().all(|v| v.is_finite()));
        // Undamped, 1 / cos(alpha) would be infinite; C.1 bounds every gain
        // s / (s^2 + k^2) by 1 / (2 kappa) = 25.
        assert!(r.d.amax() <= 25.0, "{}", r.d);
    }
}

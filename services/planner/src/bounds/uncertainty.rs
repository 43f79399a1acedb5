//! Where the uncertainty box Delta of 6.7.2 comes from.
//!
//! 6.7.2 takes Delta as "a number of standard deviations from the pose
//! estimate, derived from the state covariance matrix from EKF pose
//! estimation". That covers the random part only: an audit of the conrod
//! runs found the EKF covariance too small by about 33x in variance, nearly
//! all of it a constant bias from the hand-measured calibration (a 1.4 %
//! focal-length error alone gives a 2.5 mm depth bias at the teach pose).
//! Hence three explicit sources; the planner should use
//! [`UncertaintySource::EkfWithCalibration`].

use common::geometry::{zyx_from_rotation, zyx_rate_matrix};
use common::msg::PoseEstimate;
use nalgebra::{Isometry3, Matrix3, Matrix6};

use super::calibration::{CalibrationModel, calibration_delta};
use super::{BoundsError, PoseDelta, check_finite, check_isometry, check_non_negative};

/// Relative asymmetry or negative eigenvalue tolerated in a covariance.
const COVARIANCE_TOL: f64 = 1e-9;

/// The EKF's pose estimate with the covariance of its pose states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfPose {
    /// The estimated cTo (the observer state's pose).
    pub c_t_o: Isometry3<f64>,
    /// Covariance of (c p_o x, y, z in m; phi, alpha, psi of cRo = Rz Ry Rx
    /// in rad): the first 6 x 6 block of the observer state covariance.
    pub covariance: Matrix6<f64>,
    /// Half width of the box in standard deviations (6.7.4: 3).
    pub k_sigma: f64,
}

impl EkfPose {
    /// From the observer's message: its cTo and the pose block of its 12 x 12
    /// row-major covariance.
    pub fn from_estimate(estimate: &PoseEstimate, k_sigma: f64) -> EkfPose {
        EkfPose {
            c_t_o: estimate.c_t_o.to_isometry(),
            covariance: Matrix6::from_fn(|i, j| estimate.covariance[i * 12 + j]),
            k_sigma,
        }
    }

    fn validate(&self) -> Result<(), BoundsError> {
        check_isometry("EKF cTo", &self.c_t_o)?;
        check_non_negative("k_sigma", self.k_sigma)?;
        let p = &self.covariance;
        for (i, v) in p.iter().enumerate() {
            check_finite(&format!("EKF covariance entry {i} (column-major)"), *v)?;
        }
        let scale = p.amax().max(f64::MIN_POSITIVE);
        let asymmetry = (p - p.transpose()).amax();
        if asymmetry > COVARIANCE_TOL * scale {
            return Err(BoundsError::InvalidInput {
                what: "EKF covariance asymmetry (max |P - P^T|)".into(),
                value: asymmetry,
                expected: "a symmetric matrix",
            });
        }
        let smallest = p.symmetric_eigenvalues().min();
        if smallest < -COVARIANCE_TOL * scale {
            return Err(BoundsError::InvalidInput {
                what: "EKF covariance smallest eigenvalue".into(),
                value: smallest,
                expected: "a positive semi-definite matrix",
            });
        }
        Ok(())
    }

    /// d(deviation parameters) / d(EKF pose states) at the estimate. With
    /// cTo' = (p + dp, R(a + da)) the deviation is cTo^-1 cTo' = (R^T R(a +
    /// da), R^T dp): translation R^T dp, rotation vector R^T E(a) da (E the
    /// z-y-x rate matrix), whose small z-y-x angles are its (z, y, x)
    /// components.
    pub fn deviation_jacobian(&self) -> Matrix6<f64> {
        let r_t = self
            .c_t_o
            .rotation
            .to_rotation_matrix()
            .into_inner()
            .transpose();
        let e = zyx_rate_matrix(zyx_from_rotation(self.c_t_o.rotation));
        let zyx_from_xyz = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
        let mut g = Matrix6::zeros();
        g.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_t);
        g.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(zyx_from_xyz * r_t * e));
        g
    }

    /// Covariance of the deviation parameters (dx .. dpsi): G P G^T.
    pub fn deviation_covariance(&self) -> Result<Matrix6<f64>, BoundsError> {
        self.validate()?;
        let g = self.deviation_jacobian();
        Ok(g * self.covariance * g.transpose())
    }

    /// k sigma of each deviation parameter's marginal: the box holds each
    /// parameter with the Gaussian probability of k sigma (99.7 % for 3).
    pub fn pose_delta(&self) -> Result<PoseDelta, BoundsError> {
        let c = self.deviation_covariance()?;
        let half = |i: usize| self.k_sigma * c[(i, i)].max(0.0).sqrt();
        PoseDelta::new([half(0), half(1), half(2)], [half(3), half(4), half(5)])
    }
}

/// The source of Delta, explicit so a plan records what it trusted.
#[derive(Debug, Clone, PartialEq)]
pub enum UncertaintySource {
    /// A box given by configuration (e.g. [`PoseDelta::thesis_6_7_4`]).
    Configured(PoseDelta),
    /// k sigma of the EKF pose covariance alone (6.7.2). Overconfident when
    /// the calibration is hand-measured: the bias is not in the covariance.
    Ekf(EkfPose),
    /// The EKF box plus the worst-case bias of the calibration tolerances,
    /// propagated to the object pose and to the closed-loop goal
    /// ([`calibration_delta`]); the observation pose is the EKF's cTo.
    EkfWithCalibration {
        ekf: EkfPose,
        calibration: CalibrationModel,
    },
}

impl UncertaintySource {
    /// Delta of this source. The combined box is the Minkowski sum of the
    /// EKF box and the calibration-bias box: it contains every bias plus
    /// every random error of the two, whatever their correlation.
    pub fn pose_delta(&self) -> Result<PoseDelta, BoundsError> {
        match self {
            UncertaintySource::Configured(delta) => Ok(*delta),
            UncertaintySource::Ekf(ekf) => ekf.pose_delta(),
            UncertaintySource::EkfWithCalibration { ekf, calibration } => {
                let random = ekf.pose_delta()?;
                let bias = calibration_delta(&ekf.c_t_o, calibration)?;
                Ok(random.plus(&bias.bound))
            }
        }
    }
}

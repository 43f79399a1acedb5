//! EKF measurement correction: the standard (covariance-form) Kalman update
//! in place of app. D's garbled information form (eqs. D.5-D.7, docs/DESIGN.md §12 (errata)),
//! with the Joseph-form covariance update for numerical robustness.
//!
//! S = C P C^T + R, K = P C^T S^-1, x += K (z - G(x)),
//! P = (I - K C) P (I - K C)^T + K R K^T.
//! A lost feature keeps its rows with the huge variance of 4.5.3 (docs/DESIGN.md §12 (errata):
//! "a huge measurement variance, not a zero"); its pseudo-measurement is its
//! own prediction, so its innovation is zero and it corrects nothing.

use common::camera::CameraIntrinsics;
use nalgebra::{DMatrix, DVector, Point3};
use thiserror::Error;

use crate::measurement::point_measurement;
use crate::state::{STATE_DIM, StateMatrix, StateVector};

/// Measurement noise R (eq. 4.37), diagonal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementNoise {
    /// Variance of a tracked pixel coordinate, px^2.
    pub pixel_variance_px2: f64,
    /// Variance of a lost feature's coordinates, px^2 (huge, never zero).
    pub lost_variance_px2: f64,
}

/// Statistics of the innovation z - G(x_prior) over the tracked features.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Innovation {
    /// Normalised innovation squared nu^T S^-1 nu.
    pub nis: f64,
    /// Its degrees of freedom: 2 x tracked features.
    pub dof: usize,
    /// RMS of the tracked features' innovations, px.
    pub rms_px: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum CorrectionError {
    #[error("model point {index} is tracked but its prediction is not in front of the camera")]
    NotProjectable { index: usize },
    #[error("the innovation covariance is not positive definite")]
    NotPositiveDefinite,
}

/// One EKF correction of (x, P) by `features` (one entry per model point,
/// `None` = lost).
pub fn correct(
    x: &mut StateVector,
    p: &mut StateMatrix,
    features: &[Option<[f64; 2]>],
    points: &[Point3<f64>],
    intrinsics: &CameraIntrinsics,
    noise: &MeasurementNoise,
) -> Result<Innovation, CorrectionError> {
    let m = 2 * points.len();
    let mut c = DMatrix::<f64>::zeros(m, STATE_DIM);
    let mut nu = DVector::<f64>::zeros(m);
    let mut r = DVector::<f64>::from_element(m, noise.lost_variance_px2);
    let mut tracked = 0;
    for (j, (feature, o_p)) in features.iter().zip(points).enumerate() {
        let predicted = point_measurement(x, o_p, intrinsics);
        if let Some((_, rows)) = &predicted {
            c.fixed_view_mut::<2, STATE_DIM>(2 * j, 0).copy_from(rows);
        }
        if let Some(uv) = feature {
            let (uv_hat, _) = predicted.ok_or(CorrectionError::NotProjectable { index: j })?;
            nu[2 * j] = uv[0] - uv_hat[0];
            nu[2 * j + 1] = uv[1] - uv_hat[1];
            r[2 * j] = noise.pixel_variance_px2;
            r[2 * j + 1] = noise.pixel_variance_px2;
            tracked += 1;
        }
    }
    let pm = DMatrix::from_column_slice(STATE_DIM, STATE_DIM, p.as_slice());
    let cp = &c * &pm;
    let mut s = &cp * c.transpose();
    for i in 0..m {
        s[(i, i)] += r[i];
    }
    let cholesky = s.cholesky().ok_or(CorrectionError::NotPositiveDefinite)?;
    let nis = nu.dot(&cholesky.solve(&nu));
    // K^T = S^-1 C P (S and P symmetric).
    let k = cholesky.solve(&cp).transpose();
    let dx = &k * &nu;
    for i in 0..STATE_DIM {
        x[i] += dx[i];
    }
    let i_kc = DMatrix::<f64>::identity(STATE_DIM, STATE_DIM) - &k * &c;
    let mut k_r = k.clone();
    for (j, mut column) in k_r.column_iter_mut().enumerate() {
        column *= r[j];
    }
    let joseph = &i_kc * &pm * i_kc.transpose() + k_r * k.transpose();
    *p = StateMatrix::from_fn(|i, j| 0.5 * (joseph[(i, j)] + joseph[(j, i)]));
    if !(nis.is_finite() && p.iter().all(|v| v.is_finite())) {
        return Err(CorrectionError::NotPositiveDefinite);
    }
    let dof = 2 * tracked;
    let rms_px = if tracked > 0 {
        (nu.norm_squared() / dof as f64).sqrt()
    } else {
        0.0
    };
    Ok(Innovation { nis, dof, rms_px })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{c_t_o, from_pose};
    use common::geometry::rotation_from_zyx;
    use nalgebra::{Isometry3, Translation3};
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{Distribution, StandardNormal};

    fn conrod() -> Vec<Point3<f64>> {
        crate::tests_support::conrod_points()
    }

    fn noise() -> MeasurementNoise {
        MeasurementNoise {
            pixel_variance_px2: 4.0,
            lost_variance_px2: 1e10,
        }
    }

    fn setup() -> (StateVector, StateMatrix, CameraIntrinsics) {
        let pose = Isometry3::from_parts(
            Translation3::new(-0.03, 0.01, 0.35),
            rotation_from_zyx([0.5, 0.2, -0.3]),
        );
        let p = StateMatrix::from_diagonal(&StateVector::from_fn(|i, _| {
            if i < 3 {
                1e-6
            } else if i < 6 {
                1e-4
            } else {
                1e-2
            }
        }));
        (from_pose(&pose), p, CameraIntrinsics::thesis_xc_hr70())
    }

    fn observe(x: &StateVector, cam: &CameraIntrinsics, rng: &mut StdRng) -> Vec<Option<[f64; 2]>> {
        let pose = c_t_o(x);
        conrod()
            .iter()
            .map(|o_p| {
                let uv = cam.project(&(pose * o_p)).expect("in front");
                let n: [f64; 2] = [StandardNormal.sample(rng), StandardNormal.sample(rng)];
                Some([uv[0] + 2.0 * n[0], uv[1] + 2.0 * n[1]])
            })
            .collect()
    }

    /// A lost feature (huge variance) updates like a model without that point.
    #[test]
    fn lost_feature_equals_removing_the_point() {
        let (x0, p0, cam) = setup();
        let mut rng = StdRng::seed_from_u64(71);
        let mut features = observe(&x0, &cam, &mut rng);
        for j in [1, 4, 8] {
            features[j] = None;
        }
        let (mut xa, mut pa) = (x0, p0);
        let with_lost =
            correct(&mut xa, &mut pa, &features, &conrod(), &cam, &noise()).expect("update");
        let kept: Vec<usize> = (0..10).filter(|j| features[*j].is_some()).collect();
        let points: Vec<_> = kept.iter().map(|j| conrod()[*j]).collect();
        let tracked: Vec<_> = kept.iter().map(|j| features[*j]).collect();
        let (mut xb, mut pb) = (x0, p0);
        let without = correct(&mut xb, &mut pb, &tracked, &points, &cam, &noise()).expect("update");
        assert_eq!(with_lost.dof, 14);
        assert!((with_lost.nis - without.nis).abs() < 1e-6 * without.nis.max(1.0));
        assert!((xa - xb).amax() < 1e-10, "{}", (xa - xb).amax());
        assert!((pa - pb).amax() < 1e-9 * pb.amax());
        assert!(
            xa != x0,
            "the tracked features must still correct the state"
        );
    }

    /// With the truth drawn from the prior, the NIS averages its degrees of
    /// freedom (S is right) and the posterior covariance is symmetric, positive
    /// definite and smaller than the prior.
    #[test]
    fn nis_is_chi_square_and_covariance_shrinks() {
        let (x0, p0, cam) = setup();
        let mut rng = StdRng::seed_from_u64(72);
        let l = p0.cholesky().expect("pd").l();
        let trials = 400;
        let mut nis_sum = 0.0;
        for _ in 0..trials {
            let w = StateVector::from_fn(|_, _| StandardNormal.sample(&mut rng));
            let truth = x0 + l * w;
            let features = observe(&truth, &cam, &mut rng);
            let (mut x, mut p) = (x0, p0);
            let innovation =
                correct(&mut x, &mut p, &features, &conrod(), &cam, &noise()).expect("update");
            nis_sum += innovation.nis;
            assert!(p.cholesky().is_some());
            assert!((0..12).all(|i| p[(i, i)] <= p0[(i, i)] + 1e-15));
        }
        let mean = nis_sum / trials as f64;
        // 20 dof: the mean of 400 samples has a standard deviation of 0.32.
        assert!((mean - 20.0).abs() < 1.6, "mean NIS {mean}");
    }

    #[test]
    fn tracked_point_behind_the_camera_is_an_error() {
        let (_, p0, cam) = setup();
        let mut x = from_pose(&Isometry3::translation(0.0, 0.0, -0.2));
        let mut p = p0;
        let features = vec![Some([500.0, 300.0]); 10];
        let result = correct(&mut x, &mut p, &features, &conrod(), &cam, &noise());
        assert!(matches!(
            result,
            Err(CorrectionError::NotProjectable { index: 0 })
        ));
    }
}

//! The EKF pose observer (thesis 4.3, app. D): PnP (re-)initialisation,
//! prediction with the camera self-motion as input, correction by the
//! tracked features, and the divergence test on the innovations.

use std::path::Path;

use common::camera::CameraIntrinsics;
use common::config::{DlsConfig, InitialEstimate, ObserverConfig};
use common::msg::{MAX_FEATURES, PoseEstimate};
use nalgebra::{Isometry3, Point3, Rotation3, SMatrix, Vector3, Vector6};

use crate::correction::{CorrectionError, Innovation, MeasurementNoise, correct};
use crate::error::ObserverError;
use crate::estimate;
use crate::motion::CameraTwist;
use crate::pnp::{PnpModel, PnpSettings, PnpSolution, solve};
use crate::state::{self, STATE_DIM, StateMatrix, StateVector, canonicalise};
use crate::transition::{StepInput, predict};

/// What one call of [`PoseObserver::update`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Not initialised: too few features, or PnP found no acceptable pose.
    Waiting,
    /// Initialised from PnP this call (velocities zero, P = P0).
    Initialised,
    /// Predicted and corrected.
    Updated,
    /// Predicted only: fewer than `min_features_update` features.
    Predicted,
    /// The divergence test fired (or the prediction broke) and PnP
    /// re-initialised the filter.
    Reinitialised,
    /// The prediction broke and PnP failed: back to not initialised.
    Lost,
}

/// Diagnostics of one update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    pub outcome: Outcome,
    /// Tracked features that entered the correction or the PnP solve.
    pub features_used: usize,
    /// Innovation of the prediction, when a correction ran.
    pub innovation: Option<Innovation>,
    /// Consecutive failed divergence tests after this update.
    pub failed_tests: u32,
    /// The PnP solve of this call, if one ran.
    pub pnp: Option<PnpSolution>,
}

/// 12-state EKF over cTo and the object's base-frame twist.
#[derive(Debug, Clone)]
pub struct PoseObserver {
    config: ObserverConfig,
    dls: DlsConfig,
    model: PnpModel,
    intrinsics: CameraIntrinsics,
    x: StateVector,
    p: StateMatrix,
    initialised: bool,
    failed_tests: u32,
    prior: Option<Isometry3<f64>>,
    features_used: usize,
}

impl PoseObserver {
    /// `model_points_m`: the MODEL's object points (object frame, m), in
    /// feature index order; `intrinsics`: the MODEL's camera.
    pub fn new(
        config: ObserverConfig,
        dls: DlsConfig,
        model_points_m: &[[f64; 3]],
        intrinsics: CameraIntrinsics,
    ) -> Result<PoseObserver, ObserverError> {
        config
            .validate(Path::new("observer"), "model.observer")
            .map_err(|e| ObserverError::Config(e.to_string()))?;
        let dls_ok = dls.kappa_max.is_finite() && dls.kappa_max >= 0.0 && dls.eps > 0.0;
        if !(dls_ok && dls.eps.is_finite()) {
            let message = format!("dls kappa_max {} / eps {}", dls.kappa_max, dls.eps);
            return Err(ObserverError::Config(message));
        }
        intrinsics
            .validate()
            .map_err(|e| ObserverError::Intrinsics(e.to_string()))?;
        let (count, min) = (model_points_m.len(), config.min_features_pnp as usize);
        if count < min || count > MAX_FEATURES {
            let max = MAX_FEATURES;
            return Err(ObserverError::ModelSize { count, min, max });
        }
        if let Some(index) = model_points_m
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(ObserverError::ModelPoint { index });
        }
        let points = model_points_m.iter().map(|p| Point3::from(*p)).collect();
        Ok(PoseObserver {
            p: p0(&config),
            config,
            dls,
            model: PnpModel::new(points),
            intrinsics,
            x: StateVector::zeros(),
            initialised: false,
            failed_tests: 0,
            prior: None,
            features_used: 0,
        })
    }

    /// The prior cTo (the model's rough bTo seen from the current camera),
    /// one of the PnP starts at the next (re-)initialisation and the tie
    /// breaker of the planar ambiguity at the first one. Keep it current
    /// (set it before every update) for it to help a re-initialisation too.
    pub fn set_prior(&mut self, c_t_o: Isometry3<f64>) {
        self.prior = Some(c_t_o);
    }

    /// Forgets the estimate; the next update initialises from PnP.
    pub fn reset(&mut self) {
        self.initialised = false;
        self.failed_tests = 0;
    }

    /// One frame: predict over `dt_s` (s, >= 0) with the camera twist
    /// `[v; omega]` (camera frame, m/s and rad/s, held constant over the
    /// step: best the mean twist of [`crate::mean_camera_twist`]) and `b_r_c`
    /// (camera orientation in the base frame at this frame's exposure), then
    /// correct by `features` (pixels, one entry per model point, `None` =
    /// lost). While not initialised, initialises from PnP instead.
    /// An `Err` (bad input) leaves the filter untouched.
    pub fn update(
        &mut self,
        dt_s: f64,
        camera_twist_c: Vector6<f64>,
        b_r_c: Rotation3<f64>,
        features: &[Option<[f64; 2]>],
    ) -> Result<UpdateReport, ObserverError> {
        self.check_inputs(dt_s, &camera_twist_c, &b_r_c, features)?;
        let tracked = features.iter().filter(|f| f.is_some()).count();
        if !self.initialised {
            return Ok(self.initialise(features, tracked, Outcome::Initialised));
        }
        let input = StepInput {
            twist: CameraTwist {
                v_m_s: Vector3::new(camera_twist_c[0], camera_twist_c[1], camera_twist_c[2]),
                w_rad_s: Vector3::new(camera_twist_c[3], camera_twist_c[4], camera_twist_c[5]),
            },
            b_r_c_end: b_r_c,
            dt_s,
        };
        let (x, a) = predict(&self.x, &input, &self.dls);
        let q = StateMatrix::from_diagonal(&StateVector::from(self.config.process_noise_per_s));
        self.x = x;
        self.p = a * self.p * a.transpose() + q * dt_s;
        canonicalise(&mut self.x, &mut self.p);
        if tracked < self.config.min_features_update as usize {
            self.features_used = 0;
            return Ok(self.report(Outcome::Predicted, 0, None, None));
        }
        let (mut x, mut p) = (self.x, self.p);
        let points = &self.model.points;
        match correct(
            &mut x,
            &mut p,
            features,
            points,
            &self.intrinsics,
            &self.noise(),
        ) {
            Ok(innovation) => {
                self.x = x;
                self.p = p;
                canonicalise(&mut self.x, &mut self.p);
                self.features_used = tracked;
                Ok(self.divergence_test(features, tracked, innovation))
            }
            Err(CorrectionError::NotProjectable { .. } | CorrectionError::NotPositiveDefinite) => {
                // The estimate no longer explains the image at all.
                self.initialised = false;
                Ok(self.initialise(features, tracked, Outcome::Reinitialised))
            }
        }
    }

    /// cTo of the estimate (meaningful once [`Self::initialised`]).
    pub fn c_t_o(&self) -> Isometry3<f64> {
        state::c_t_o(&self.x)
    }

    /// Object twist [v_o; w_o] in the base frame, m/s and rad/s.
    pub fn object_twist_base(&self) -> Vector6<f64> {
        self.x.fixed_rows::<6>(6).into_owned()
    }

    /// State covariance P, state order of `state`.
    pub fn covariance(&self) -> SMatrix<f64, STATE_DIM, STATE_DIM> {
        self.p
    }

    /// The state vector x_obsv (eq. 4.23).
    pub fn state(&self) -> StateVector {
        self.x
    }

    pub fn initialised(&self) -> bool {
        self.initialised
    }

    /// Fills `out` (all but its header) for the current camera pose `b_t_c`:
    /// bTo = bTc cTo.
    pub fn fill_pose_estimate(&self, b_t_c: &Isometry3<f64>, out: &mut PoseEstimate) {
        let used = self.features_used;
        estimate::fill(out, &self.x, &self.p, b_t_c, used, self.initialised);
    }

    fn noise(&self) -> MeasurementNoise {
        MeasurementNoise {
            pixel_variance_px2: self.config.pixel_sigma_px.powi(2),
            lost_variance_px2: self.config.lost_feature_variance_px2,
        }
    }

    fn pnp_settings(&self) -> PnpSettings {
        PnpSettings {
            max_iterations: self.config.pnp_max_iterations as usize,
            step_tolerance: self.config.pnp_step_tolerance,
        }
    }

    fn report(
        &self,
        outcome: Outcome,
        features_used: usize,
        innovation: Option<Innovation>,
        pnp: Option<PnpSolution>,
    ) -> UpdateReport {
        let failed_tests = self.failed_tests;
        UpdateReport {
            outcome,
            features_used,
            innovation,
            failed_tests,
            pnp,
        }
    }

    /// The NIS test (eq. D.7's innovation): `divergence_consecutive` failures
    /// in a row trigger a PnP solve, adopted when it explains the features
    /// better than the filter's prediction did.
    fn divergence_test(
        &mut self,
        features: &[Option<[f64; 2]>],
        tracked: usize,
        innovation: Innovation,
    ) -> UpdateReport {
        let dof = innovation.dof.max(1) as f64;
        if innovation.nis / dof > self.config.divergence_nis_per_dof {
            self.failed_tests += 1;
        } else {
            self.failed_tests = 0;
        }
        if self.failed_tests < self.config.divergence_consecutive {
            return self.report(Outcome::Updated, tracked, Some(innovation), None);
        }
        self.failed_tests = 0;
        let pnp = self.solve_pnp(features, tracked);
        match pnp {
            Some(s) if s.rms_px < innovation.rms_px => {
                self.start_from(&s.c_t_o, tracked);
                self.report(Outcome::Reinitialised, tracked, Some(innovation), pnp)
            }
            _ => self.report(Outcome::Updated, tracked, Some(innovation), pnp),
        }
    }

    /// PnP from the homography start, the current estimate and the prior;
    /// `None` below `min_features_pnp` or above `pnp_max_rms_px`.
    fn solve_pnp(&self, features: &[Option<[f64; 2]>], tracked: usize) -> Option<PnpSolution> {
        if tracked < self.config.min_features_pnp as usize {
            return None;
        }
        let mut guesses = Vec::with_capacity(2);
        if self.initialised {
            guesses.push(self.c_t_o());
        }
        guesses.extend(self.prior);
        let settings = self.pnp_settings();
        solve(&self.model, features, &self.intrinsics, &guesses, &settings)
            .filter(|s| s.rms_px <= self.config.pnp_max_rms_px)
    }

    fn initialise(
        &mut self,
        features: &[Option<[f64; 2]>],
        tracked: usize,
        success: Outcome,
    ) -> UpdateReport {
        let from_prior = success == Outcome::Initialised
            && self.config.initial_estimate == InitialEstimate::Prior
            && tracked >= self.config.min_features_update as usize;
        if let Some(prior) = self.prior.filter(|_| from_prior) {
            self.start_from(&prior, tracked);
            return self.report(success, tracked, None, None);
        }
        let pnp = self.solve_pnp(features, tracked);
        match pnp {
            Some(s) => {
                self.start_from(&s.c_t_o, tracked);
                self.report(success, tracked, None, pnp)
            }
            None => {
                let outcome = if success == Outcome::Initialised {
                    Outcome::Waiting
                } else {
                    Outcome::Lost
                };
                self.features_used = 0;
                self.report(outcome, 0, None, pnp)
            }
        }
    }

    /// (Re-)initialisation: pose from PnP, velocities zero, P = P0.
    fn start_from(&mut self, c_t_o: &Isometry3<f64>, tracked: usize) {
        self.x = state::from_pose(c_t_o);
        self.p = p0(&self.config);
        canonicalise(&mut self.x, &mut self.p);
        self.initialised = true;
        self.failed_tests = 0;
        self.features_used = tracked;
    }

    fn check_inputs(
        &self,
        dt_s: f64,
        twist: &Vector6<f64>,
        b_r_c: &Rotation3<f64>,
        features: &[Option<[f64; 2]>],
    ) -> Result<(), ObserverError> {
        if !(dt_s.is_finite() && dt_s >= 0.0) {
            return Err(ObserverError::BadStep { dt_s });
        }
        if !twist.iter().all(|v| v.is_finite()) {
            return Err(ObserverError::NotFinite {
                what: "camera twist",
            });
        }
        if !b_r_c.matrix().iter().all(|v| v.is_finite()) {
            return Err(ObserverError::NotFinite {
                what: "camera orientation bRc",
            });
        }
        let expected = self.model.points.len();
        if features.len() != expected {
            return Err(ObserverError::FeatureCount {
                expected,
                got: features.len(),
            });
        }
        let finite = features
            .iter()
            .flatten()
            .all(|uv| uv.iter().all(|v| v.is_finite()));
        if !finite {
            return Err(ObserverError::NotFinite {
                what: "feature pixel",
            });
        }
        Ok(())
    }
}

fn p0(config: &ObserverConfig) -> StateMatrix {
    StateMatrix::from_diagonal(&StateVector::from(config.p0_diag))
}

//! Contract tests of [`PoseObserver`]: what it refuses, what it reports,
//! and the payload it fills.

use common::camera::CameraIntrinsics;
use common::config::{DlsConfig, ObserverConfig};
use common::geometry::{rotation_from_zyx, rx, txyz};
use common::msg::PoseEstimate;
use nalgebra::{Isometry3, Rotation3, Translation3, Vector6};
use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::tests_support::{CONROD_M, observe, pose_error};
use crate::{ObserverError, Outcome, PoseObserver};

fn dls() -> DlsConfig {
    DlsConfig {
        kappa_max: 0.02,
        eps: 0.04,
    }
}

fn camera() -> CameraIntrinsics {
    CameraIntrinsics::thesis_xc_hr70()
}

fn observer() -> PoseObserver {
    PoseObserver::new(ObserverConfig::default(), dls(), &CONROD_M, camera()).expect("valid")
}

fn truth() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(-0.03, 0.01, 0.32),
        rotation_from_zyx([0.6, 0.5, 3.0]),
    )
}

#[test]
fn construction_rejects_bad_models_and_tuning() {
    let few = &CONROD_M[..3];
    assert!(matches!(
        PoseObserver::new(ObserverConfig::default(), dls(), few, camera()),
        Err(ObserverError::ModelSize { count: 3, .. })
    ));
    let mut nan = CONROD_M;
    nan[5][1] = f64::NAN;
    assert!(matches!(
        PoseObserver::new(ObserverConfig::default(), dls(), &nan, camera()),
        Err(ObserverError::ModelPoint { index: 5 })
    ));
    let blind = CameraIntrinsics {
        focal_m: 0.0,
        ..camera()
    };
    let result = PoseObserver::new(ObserverConfig::default(), dls(), &CONROD_M, blind);
    assert!(matches!(result, Err(ObserverError::Intrinsics(_))));
    let config = ObserverConfig {
        pixel_sigma_px: 0.0,
        ..ObserverConfig::default()
    };
    match PoseObserver::new(config, dls(), &CONROD_M, camera()) {
        Err(ObserverError::Config(text)) => assert!(text.contains("pixel_sigma_px"), "{text}"),
        other => panic!("{other:?}"),
    }
    let flat = DlsConfig {
        kappa_max: 0.02,
        eps: 0.0,
    };
    let result = PoseObserver::new(ObserverConfig::default(), flat, &CONROD_M, camera());
    assert!(matches!(result, Err(ObserverError::Config(_))));
}

#[test]
fn bad_inputs_are_errors_and_leave_the_filter_alone() {
    let mut rng = StdRng::seed_from_u64(91);
    let mut obs = observer();
    let features = observe(&truth(), &camera(), 1.0, &mut rng);
    let still = Rotation3::identity();
    let report = obs
        .update(0.0, Vector6::zeros(), still, &features)
        .expect("valid");
    assert_eq!(report.outcome, Outcome::Initialised);
    let (x, p) = (obs.state(), obs.covariance());
    let mut nan_pixel = features.clone();
    nan_pixel[2] = Some([f64::NAN, 3.0]);
    let cases = [
        obs.clone()
            .update(-0.01, Vector6::zeros(), still, &features),
        obs.clone()
            .update(f64::INFINITY, Vector6::zeros(), still, &features),
        obs.clone()
            .update(0.03, Vector6::repeat(f64::NAN), still, &features),
        obs.clone()
            .update(0.03, Vector6::zeros(), still, &features[..9]),
        obs.clone()
            .update(0.03, Vector6::zeros(), still, &nan_pixel),
    ];
    assert!(matches!(cases[0], Err(ObserverError::BadStep { .. })));
    assert!(matches!(cases[1], Err(ObserverError::BadStep { .. })));
    assert!(matches!(cases[2], Err(ObserverError::NotFinite { .. })));
    assert!(matches!(
        cases[3],
        Err(ObserverError::FeatureCount {
            expected: 10,
            got: 9
        })
    ));
    assert!(matches!(cases[4], Err(ObserverError::NotFinite { .. })));
    for _ in 0..3 {
        let rejected = obs.update(0.03, Vector6::zeros(), still, &features[..4]);
        assert!(rejected.is_err());
    }
    assert_eq!((obs.state(), obs.covariance()), (x, p));
}

#[test]
fn waits_for_features_then_predicts_through_a_gap() {
    let mut rng = StdRng::seed_from_u64(92);
    let mut obs = observer();
    let still = Rotation3::identity();
    let mut few = observe(&truth(), &camera(), 1.0, &mut rng);
    for f in few.iter_mut().skip(3) {
        *f = None;
    }
    let report = obs
        .update(0.0, Vector6::zeros(), still, &few)
        .expect("valid");
    assert_eq!(report.outcome, Outcome::Waiting);
    assert!(!obs.initialised());
    let all = observe(&truth(), &camera(), 1.0, &mut rng);
    let report = obs
        .update(0.03, Vector6::zeros(), still, &all)
        .expect("valid");
    assert_eq!(
        (report.outcome, report.features_used),
        (Outcome::Initialised, 10)
    );
    let (dp, da) = pose_error(&obs.c_t_o(), &truth());
    assert!(dp < 0.01 && da < 0.1, "{dp} m, {da} rad");
    let before = obs.covariance();
    let mut two = all.clone();
    for f in two.iter_mut().skip(2) {
        *f = None;
    }
    let report = obs
        .update(0.03, Vector6::zeros(), still, &two)
        .expect("valid");
    assert_eq!(
        (report.outcome, report.features_used),
        (Outcome::Predicted, 0)
    );
    assert!((0..12).all(|i| obs.covariance()[(i, i)] > before[(i, i)]));
}

/// A camera twist that throws the predicted object behind the camera (a
/// robot model gone wrong) breaks the prediction; PnP takes over at once.
#[test]
fn a_broken_prediction_reinitialises_from_pnp() {
    let mut rng = StdRng::seed_from_u64(93);
    let mut obs = observer();
    let still = Rotation3::identity();
    let features = observe(&truth(), &camera(), 1.0, &mut rng);
    obs.update(0.0, Vector6::zeros(), still, &features)
        .expect("valid");
    let forward = Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0);
    let report = obs
        .update(1.0 / 30.0, forward, still, &features)
        .expect("valid");
    assert_eq!(report.outcome, Outcome::Reinitialised);
    let (dp, _) = pose_error(&obs.c_t_o(), &truth());
    assert!(dp < 0.01, "{dp} m");
    assert_eq!(
        obs.object_twist_base(),
        Vector6::zeros(),
        "velocities reset"
    );
}

#[test]
fn pose_estimate_payload_matches_the_state() {
    let mut rng = StdRng::seed_from_u64(94);
    let mut obs = observer();
    let features = observe(&truth(), &camera(), 1.0, &mut rng);
    let b_t_c = txyz(0.1, 0.4, 0.5) * rx(3.0);
    let b_r_c = b_t_c.rotation.to_rotation_matrix();
    obs.update(0.0, Vector6::zeros(), b_r_c, &features)
        .expect("valid");
    obs.update(1.0 / 30.0, Vector6::zeros(), b_r_c, &features)
        .expect("valid");
    let mut out = PoseEstimate {
        header: Default::default(),
        c_t_o: Default::default(),
        object_twist_base: [9.0; 6],
        covariance: [9.0; 144],
        b_t_o: Default::default(),
        features_used: 0,
        valid: 0,
    };
    obs.fill_pose_estimate(&b_t_c, &mut out);
    assert_eq!((out.valid, out.features_used), (1, 10));
    let x = obs.state();
    assert_eq!(out.c_t_o.xyz_m, [x[0], x[1], x[2]]);
    assert_eq!(out.c_t_o.zyx_rad, [x[3], x[4], x[5]]);
    let p = obs.covariance();
    assert!((0..144).all(|k| out.covariance[k] == p[(k / 12, k % 12)]));
    assert!(
        out.object_twist_base
            .iter()
            .zip(obs.object_twist_base().iter())
            .all(|(a, b)| a == b)
    );
    let b_t_o = b_t_c * obs.c_t_o();
    let published = Isometry3::from_parts(
        Translation3::from(out.b_t_o.xyz_m),
        rotation_from_zyx(out.b_t_o.zyx_rad),
    );
    let (dp, da) = pose_error(&published, &b_t_o);
    assert!(dp < 1e-12 && da < 1e-9, "{dp} m, {da} rad");
}

#[test]
fn a_prior_start_begins_at_the_rough_pose_and_the_filter_corrects_it() {
    use common::config::InitialEstimate;
    let config = ObserverConfig {
        initial_estimate: InitialEstimate::Prior,
        ..ObserverConfig::default()
    };
    let mut obs = PoseObserver::new(config, dls(), &CONROD_M, camera()).expect("valid");
    let mut rng = StdRng::seed_from_u64(5);
    let still = Rotation3::identity();
    // The rough pose: 3 cm and 10 deg off the truth.
    let rough = truth() * txyz(0.03, 0.0, 0.0) * rx(10f64.to_radians());
    obs.set_prior(rough);
    let features = observe(&truth(), &camera(), 0.5, &mut rng);
    let first = obs
        .update(0.0, Vector6::zeros(), still, &features)
        .expect("valid");
    assert_eq!(first.outcome, Outcome::Initialised);
    assert!(first.pnp.is_none(), "a prior start solves no PnP");
    let (t0, r0) = pose_error(&obs.c_t_o(), &rough);
    assert!(
        t0 < 1e-9 && r0 < 1e-9,
        "starts at the prior: {t0} m {r0} rad"
    );
    for _ in 0..60 {
        let f = observe(&truth(), &camera(), 0.5, &mut rng);
        obs.update(1.0 / 30.0, Vector6::zeros(), still, &f)
            .expect("valid");
    }
    let (t, r) = pose_error(&obs.c_t_o(), &truth());
    assert!(t < 0.003 && r < 0.02, "corrected to {t} m, {r} rad");
}

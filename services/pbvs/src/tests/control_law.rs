//! `PbvsLaw` on hand-built runtime inputs: it waits without (or with a
//! stale) pose estimate, moves so that the pose error shrinks with one,
//! stops on a fault; the desired pose comes from the reference features.

use common::msg::{Header, JointState, Pose, PoseEstimate, control_state};
use common::trajectory::JointRef;
use controller::{ControlLaw, Frame, LawInput, LawOutcome};
use nalgebra::Isometry3;

use super::support::{Q_GOAL, Q_START, b_t_c, b_t_o, camera, gains, measure, model, points};
use crate::{ErrorFrame, PbvsLaw, PoseError, desired_c_t_o, rms_px};

const EXPOSURE_NS: u64 = 5_000_000_000;

fn law() -> PbvsLaw {
    let c_star_t_o = b_t_c(&Q_GOAL).inverse() * b_t_o();
    PbvsLaw::new(model(), gains(ErrorFrame::Camera, true), c_star_t_o, 4, 1.0)
}

/// The features seen from Q_START, exposed at EXPOSURE_NS.
fn frame() -> Frame {
    Frame {
        measured_px: measure(&b_t_c(&Q_START)),
        q_exposure_rad: Q_START,
        origin_ns: EXPOSURE_NS,
        received_ns: EXPOSURE_NS + 30_000_000,
        stamp_ns: EXPOSURE_NS,
        fresh: true,
    }
}

/// The observer's estimate of the true bTo from the exposure at `origin_ns`.
fn estimate(b_t_o: &Isometry3<f64>, origin_ns: u64) -> PoseEstimate {
    // No Default for PoseEstimate (its 144-entry covariance): every field.
    PoseEstimate {
        header: Header {
            stamp_ns: origin_ns + 20_000_000,
            seq: 1,
            origin_ns,
            input_ns: origin_ns + 10_000_000,
        },
        c_t_o: Pose::from_isometry(&(b_t_c(&Q_START).inverse() * b_t_o)),
        object_twist_base: [0.0; 6],
        covariance: [0.0; 144],
        b_t_o: Pose::from_isometry(b_t_o),
        features_used: 10,
        valid: 1,
    }
}

fn run(law: &mut PbvsLaw, pose: Option<&PoseEstimate>) -> Result<LawOutcome, controller::LawStop> {
    let joint_state = JointState {
        q_rad: Q_START,
        q_ref_rad: Q_START,
        ..Default::default()
    };
    let frame = frame();
    let desired = measure(&b_t_c(&Q_GOAL));
    let input = LawInput {
        now_ns: EXPOSURE_NS + 50_000_000,
        dt_s: 0.1,
        joint_state: &joint_state,
        reference: JointRef::at_rest(Q_START),
        frame: &frame,
        desired_px: &desired,
        pose,
    };
    law.step(&input)
}

/// |e| of the camera-frame error (the law's) at q.
fn error_norm_at(q: &common::robot::JointVector) -> f64 {
    let m = model();
    let c_t_o = m.centred(&(b_t_c(q).inverse() * b_t_o()));
    let c_star_t_o = m.centred(&(b_t_c(&Q_GOAL).inverse() * b_t_o()));
    PoseError::new(ErrorFrame::Camera, &c_t_o, &c_star_t_o)
        .expect("finite")
        .e
        .norm()
}

#[test]
fn without_a_pose_estimate_the_law_waits() {
    let mut pbvs = law();
    assert_eq!(pbvs.name(), "pbvs");
    assert_eq!(pbvs.min_features(), 4);
    match run(&mut pbvs, None) {
        Ok(LawOutcome::Wait { reason }) => assert!(reason.contains("pose"), "{reason}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn with_a_stale_estimate_the_law_waits() {
    let mut pbvs = law();
    let old = estimate(&b_t_o(), EXPOSURE_NS - 1_500_000_000);
    match run(&mut pbvs, Some(&old)) {
        Ok(LawOutcome::Wait { reason }) => assert!(reason.contains("older"), "{reason}"),
        other => panic!("{other:?}"),
    }
    // Within the timeout it is used.
    let recent = estimate(&b_t_o(), EXPOSURE_NS - 500_000_000);
    assert!(matches!(
        run(&mut pbvs, Some(&recent)),
        Ok(LawOutcome::Move { .. })
    ));
}

#[test]
fn with_an_estimate_the_law_moves_so_the_pose_error_shrinks() {
    let mut pbvs = law();
    let p = estimate(&b_t_o(), EXPOSURE_NS);
    let Ok(LawOutcome::Move { qd_rad_s, report }) = run(&mut pbvs, Some(&p)) else {
        panic!("no move");
    };
    // Unscaled: the law's own velocity, above the limits the runtime scales into.
    let over = qd_rad_s
        .iter()
        .zip(&pbvs.gains.qd_max_rad_s)
        .map(|(v, l)| v.abs() / l)
        .fold(0.0, f64::max);
    assert!(over > 1.0, "{qd_rad_s:?}");
    // A short move along it reduces the error at the rate lambda |e|.
    let (before, dt) = (error_norm_at(&Q_START), 1e-3);
    let q1: common::robot::JointVector = std::array::from_fn(|j| Q_START[j] + qd_rad_s[j] * dt);
    let rate = (error_norm_at(&q1) - before) / dt;
    assert!(
        (rate + pbvs.gains.lambda_per_s * before).abs() < 0.02 * before,
        "{rate} vs {before}"
    );
    // The report is the runtime's pixel measure over the measured features.
    let (rms, used) = rms_px(&frame().measured_px, &measure(&b_t_c(&Q_GOAL)));
    assert_eq!(
        (report.rms_px, report.features_used),
        (rms.expect("rms"), used)
    );
    assert_eq!(used, 10);
}

#[test]
fn a_non_finite_estimate_is_a_fault() {
    let mut pbvs = law();
    let mut p = estimate(&b_t_o(), EXPOSURE_NS);
    p.b_t_o.xyz_m[0] = f64::NAN;
    let stop = run(&mut pbvs, Some(&p)).expect_err("fault");
    assert_eq!(stop.state, control_state::STOPPED_FAULT);
    assert!(stop.reason.contains("bTo"), "{}", stop.reason);
}

#[test]
fn the_desired_pose_comes_from_the_reference_features() {
    let truth = b_t_c(&Q_GOAL).inverse() * b_t_o();
    let desired = measure(&b_t_c(&Q_GOAL));
    let found = desired_c_t_o(&points(), &camera(), &desired).expect("PnP");
    let gap = (found.to_homogeneous() - truth.to_homogeneous()).amax();
    assert!(gap < 1e-6, "{gap}");
    // Features no pose of the model explains are refused with a reason.
    let mut scrambled = desired.clone();
    scrambled.swap(0, 9);
    scrambled.swap(3, 6);
    assert!(desired_c_t_o(&points(), &camera(), &scrambled).is_err());
    assert!(desired_c_t_o(&points(), &camera(), &[None; 10]).is_err());
}

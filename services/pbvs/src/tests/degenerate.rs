//! Degenerate input gives an error naming it, never a panic: non-finite
//! poses, q, reference and period, invalid gains; what the law tolerates
//! (lost or non-finite features) it handles.

use common::trajectory::JointRef;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

use super::support::{Q_GOAL, Q_START, b_t_c, b_t_o, gains, measure, model};
use crate::{CurrentPose, ErrorFrame, PbvsError, PbvsGains, StepInputs, law, step};

fn c_star_t_o() -> Isometry3<f64> {
    b_t_c(&Q_GOAL).inverse() * b_t_o()
}

/// A pose with a NaN in its translation, and one with a NaN quaternion.
fn bad_poses() -> [Isometry3<f64>; 3] {
    let mut nan_t = b_t_o();
    nan_t.translation.vector.y = f64::NAN;
    let nan_r = Isometry3::from_parts(
        Translation3::new(0.1, 0.2, 0.3),
        UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0)),
    );
    let not_unit = Isometry3::from_parts(
        Translation3::new(0.1, 0.2, 0.3),
        UnitQuaternion::new_unchecked(Quaternion::new(2.0, 0.0, 0.0, 0.0)),
    );
    [nan_t, nan_r, not_unit]
}

/// A step's inputs, owned: the start view, a perfect estimate.
#[derive(Clone)]
struct Case {
    q_rad: common::robot::JointVector,
    reference: JointRef,
    current: CurrentPose,
    c_star_t_o: Isometry3<f64>,
    measured: Vec<Option<[f64; 2]>>,
    desired: Vec<Option<[f64; 2]>>,
    dt_s: f64,
}

impl Case {
    fn start() -> Self {
        Case {
            q_rad: Q_START,
            reference: JointRef::at_rest(Q_START),
            current: CurrentPose::InBase {
                b_t_o: b_t_o(),
                q_rad: Q_START,
            },
            c_star_t_o: c_star_t_o(),
            measured: measure(&b_t_c(&Q_START)),
            desired: measure(&b_t_c(&Q_GOAL)),
            dt_s: 0.1,
        }
    }

    fn inputs(&self) -> StepInputs<'_> {
        StepInputs {
            q_rad: self.q_rad,
            reference: self.reference,
            current: self.current,
            c_star_t_o: &self.c_star_t_o,
            measured_px: &self.measured,
            desired_px: &self.desired,
            dt_s: self.dt_s,
        }
    }
}

/// Runs `step` on the start view with `edit` applied to the inputs.
fn step_with(
    gains: &PbvsGains,
    edit: impl FnOnce(&mut Case),
) -> Result<crate::StepOutput, PbvsError> {
    let mut case = Case::start();
    edit(&mut case);
    step(&model(), gains, &case.inputs())
}

#[test]
fn the_undisturbed_step_works() {
    for frame in [ErrorFrame::Target, ErrorFrame::Camera] {
        let out = step_with(&gains(frame, true), |_| {}).expect("step");
        assert!(out.law.qd_law_rad_s.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn non_finite_poses_are_errors() {
    let g = gains(ErrorFrame::Camera, true);
    for bad in bad_poses() {
        let r = step_with(&g, |i| {
            i.current = CurrentPose::InBase {
                b_t_o: bad,
                q_rad: Q_START,
            }
        });
        assert_eq!(r, Err(PbvsError::NonFinitePose("the current bTo")));
        let r = step_with(&g, |i| i.current = CurrentPose::InCamera(bad));
        assert_eq!(r, Err(PbvsError::NonFinitePose("the current cTo")));
        let r = step_with(&g, |i| i.c_star_t_o = bad);
        assert_eq!(r, Err(PbvsError::NonFinitePose("the desired c*To")));
        let mut m = model();
        m.e_t_c = bad;
        assert_eq!(
            law(&m, &g, &Case::start().inputs()),
            Err(PbvsError::NonFinitePose("the model eTc"))
        );
    }
    let mut m = model();
    m.object_centre_m = Point3::new(0.0, f64::NAN, 0.0);
    assert!(matches!(
        law(&m, &g, &Case::start().inputs()),
        Err(PbvsError::NonFiniteInput(_))
    ));
}

#[test]
fn non_finite_joints_reference_and_period_are_errors() {
    let g = gains(ErrorFrame::Target, false);
    let mut q = Q_START;
    q[4] = f64::INFINITY;
    assert_eq!(
        step_with(&g, |i| i.q_rad = q),
        Err(PbvsError::NonFiniteInput("the measured q"))
    );
    assert_eq!(
        step_with(&g, |i| i.current = CurrentPose::InBase {
            b_t_o: b_t_o(),
            q_rad: q
        }),
        Err(PbvsError::NonFiniteInput("the q of the current pose"))
    );
    assert_eq!(
        step_with(&g, |i| i.reference = JointRef::at_rest(q)),
        Err(PbvsError::NonFiniteInput("the joint server's reference"))
    );
    for dt in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(
                step_with(&g, |i| i.dt_s = dt),
                Err(PbvsError::NonFiniteInput(_))
            ),
            "dt {dt}"
        );
    }
}

#[test]
fn invalid_gains_are_errors() {
    let good = gains(ErrorFrame::Target, true);
    let mut cases: Vec<(PbvsGains, &str)> = Vec::new();
    for lambda in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        cases.push((
            PbvsGains {
                lambda_per_s: lambda,
                ..good
            },
            "lambda_per_s",
        ));
    }
    for f in [0.0, 1.5, f64::NAN] {
        cases.push((
            PbvsGains {
                velocity_fraction: f,
                ..good
            },
            "velocity_fraction",
        ));
    }
    let mut qd = good.qd_max_rad_s;
    qd[2] = 0.0;
    cases.push((
        PbvsGains {
            qd_max_rad_s: qd,
            ..good
        },
        "qd_max_rad_s",
    ));
    cases.push((
        PbvsGains {
            dls_kappa_max: -0.1,
            ..good
        },
        "dls_kappa_max",
    ));
    cases.push((
        PbvsGains {
            dls_eps: f64::NAN,
            ..good
        },
        "dls_eps",
    ));
    let mut bell = good;
    bell.adaptive.curve.n = 0;
    cases.push((bell, "bell curve n"));
    let mut range = good;
    range.adaptive.u_range_px = [500.0, 100.0];
    cases.push((range, "adaptive u_range_px"));
    for (g, field) in cases {
        match step_with(&g, |_| {}) {
            Err(PbvsError::InvalidGain { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn lost_and_non_finite_features_are_left_out_not_fatal() {
    let g = gains(ErrorFrame::Camera, true);
    let mut case = Case::start();
    case.measured[0] = None;
    case.measured[1] = Some([f64::NAN, 3.0]);
    let out = law(&model(), &g, &case.inputs()).expect("law");
    assert_eq!(out.convergence.features_used, 8);
    assert!(out.convergence.rms_px.is_some_and(f64::is_finite));
    // No feature at all: no RMS, and D leaves only x translation.
    case.measured.clear();
    let out = law(&model(), &g, &case.inputs()).expect("law");
    assert_eq!(out.convergence.rms_px, None);
    assert_eq!(out.d_diagonal.rows(1, 5).amax(), 0.0);
}

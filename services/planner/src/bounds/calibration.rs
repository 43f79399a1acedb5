//! The object-pose deviation caused by calibration errors within given
//! tolerances: a bias the EKF covariance does not contain.
//!
//! Model. The object was observed from the camera pose where the estimate
//! reads cTo (the observation pose), through the model intrinsics K and the
//! model points P, by the camera at the model eTc. The truth differs by
//! c = (dfocal/f, du0, dv0, eTc translation t, eTc rotation r, point errors):
//! K_t = K with f (1 + c_f) and (u0 + du0, v0 + dv0), P_t = P + dP, and the
//! true camera sits at E = Txyz(t) exp(r) in the model camera frame
//! (eTc_t = eTc E). The image is taken by the truth; pose-from-points
//! (least-squares reprojection, as PnP and, at convergence, the EKF) uses
//! the model and returns cTo_hat. The closed loop puts the TRUE camera at
//! oTc* on the TRUE object, while the plan assumes the model camera at oTc*
//! on the estimated object, so the deviation the bounds must absorb is
//!
//!   oT'o = cTo_hat^-1 E cTo_t oTc* E^-1 oTc*^-1,
//!
//! (bTo_hat^-1 bTo_t = cTo_hat^-1 E cTo_t, then the eTc error at the goal).
//! The eTc terms cancel when the object was observed from the goal itself
//! (cTo_t = cTo*): an eye-in-hand goal does not depend on eTc there.
//!
//! Propagation. First order, by the implicit-function theorem on the
//! least-squares optimum (d pose = (J_p^T J_p)^-1 J_p^T J_c dc, zero
//! residual at c = 0) and the adjoints of the two eTc conjugations. Each
//! tolerance is a ball (focal: an interval; principal point: a disc; eTc
//! translation and rotation: balls, so the frame they are measured in does
//! not matter; each point: a ball), so the first-order worst case of each
//! deviation parameter is sum over blocks of tol_b |A_ib|_2, attained at a
//! known c*. Why it is conservative: that worst case is exact for the
//! linearised map, the exact map is then evaluated at +-c* (a PnP solve
//! each) to measure the second-order term, and the bound is the larger of
//! the two plus max(10 % of the first-order value, twice the measured
//! discrepancy) for the higher-order terms elsewhere in the tolerance set.
//! Not modelled: robot kinematic errors, a wrong desired pose, lens
//! distortion.

use common::camera::CameraIntrinsics;
use common::geometry::{rotation_from_theta_r, twist_transform};
use common::pnp::{PnpSettings, pose_measurement, projection_derivative, refine};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, Translation3, Vector3};

use super::{BoundsError, PoseDelta, PoseDeviation, check_isometry, check_non_negative};

/// Extra relative margin on the first-order bound (see the module docs).
const HIGHER_ORDER_MARGIN: f64 = 0.1;
const PNP_SETTINGS: PnpSettings = PnpSettings {
    max_iterations: 200,
    step_tolerance: 1e-13,
};
/// Calibration errors before the object-point blocks.
const FIXED_PARAMETERS: usize = 9;

/// Bounds on the calibration errors (each a magnitude).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationTolerances {
    /// |f_true / f_model - 1| (both pixel scales move with f).
    pub focal_rel: f64,
    /// |(u0, v0)_true - (u0, v0)_model|, px.
    pub principal_point_px: f64,
    /// |translation of eTc_model^-1 eTc_true|, m.
    pub e_t_c_translation_m: f64,
    /// Rotation angle of eTc_model^-1 eTc_true, rad.
    pub e_t_c_rotation_rad: f64,
    /// |P_true - P_model| for every object model point, m.
    pub object_point_m: f64,
}

impl CalibrationTolerances {
    /// A hand-measured lab calibration (thesis 6.9.1: eTc and the object
    /// points measured by hand, the intrinsics from a checkerboard): 2 %
    /// focal length, 10 px principal point, 5 mm and 2 deg of eTc, 1 mm per
    /// object point. Covers the shipped scenarios' truth-model differences
    /// (1.4 % focal, 4 mm and 1.3 deg of eTc, 0.7 mm of points). The point
    /// tolerance dominates on a small, nearly planar object (the conrod: 1 mm
    /// per point is worth about 0.2 rad of out-of-plane rotation, every
    /// point's error taken in its worst direction).
    pub const HAND_MEASURED: CalibrationTolerances = CalibrationTolerances {
        focal_rel: 0.02,
        principal_point_px: 10.0,
        e_t_c_translation_m: 0.005,
        e_t_c_rotation_rad: 2.0 * std::f64::consts::PI / 180.0,
        object_point_m: 0.001,
    };
}

/// What the estimator believed, where the loop closes, and how wrong the
/// beliefs may be.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationModel {
    /// The model intrinsics used by the estimator.
    pub intrinsics: CameraIntrinsics,
    /// The model points, object frame, m.
    pub object_points_m: Vec<Point3<f64>>,
    /// The desired camera pose oTc* (the teach pose).
    pub o_t_c_desired: Isometry3<f64>,
    pub tolerances: CalibrationTolerances,
}

/// The calibration part of Delta, with its pieces.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationDelta {
    /// First-order worst case over the tolerance set.
    pub linear: PoseDelta,
    /// The exact deviation at the first-order worst cases (largest of +-c*).
    pub evaluated: PoseDelta,
    /// What Delta gets: see the module docs.
    pub bound: PoseDelta,
    /// A = d(deviation) / dc, 6 x (9 + 3 points): columns dfocal/f, du0,
    /// dv0, t (3), r (3), then dP per point.
    pub sensitivity: DMatrix<f64>,
}

impl CalibrationModel {
    fn validate(&self) -> Result<(), BoundsError> {
        self.intrinsics
            .validate()
            .map_err(|e| BoundsError::Intrinsics(e.to_string()))?;
        check_isometry("oTc desired", &self.o_t_c_desired)?;
        let t = &self.tolerances;
        for (name, v) in [
            ("focal_rel", t.focal_rel),
            ("principal_point_px", t.principal_point_px),
            ("e_t_c_translation_m", t.e_t_c_translation_m),
            ("e_t_c_rotation_rad", t.e_t_c_rotation_rad),
            ("object_point_m", t.object_point_m),
        ] {
            check_non_negative(name, v)?;
        }
        if self.object_points_m.len() < 4 {
            return Err(BoundsError::DegenerateObservation {
                reason: format!("{} object points, need 4", self.object_points_m.len()),
            });
        }
        for (i, p) in self.object_points_m.iter().enumerate() {
            for v in p.iter() {
                super::check_finite(&format!("object point {i}"), *v)?;
            }
        }
        Ok(())
    }

    /// Parameter blocks of c with their tolerance radius.
    fn blocks(&self) -> Vec<(std::ops::Range<usize>, f64)> {
        let t = &self.tolerances;
        let mut blocks = vec![
            (0..1, t.focal_rel),
            (1..3, t.principal_point_px),
            (3..6, t.e_t_c_translation_m),
            (6..9, t.e_t_c_rotation_rad),
        ];
        for i in 0..self.object_points_m.len() {
            let start = FIXED_PARAMETERS + 3 * i;
            blocks.push((start..start + 3, t.object_point_m));
        }
        blocks
    }
}

/// Object-frame twist (v, omega) to the small deviation parameters
/// (v, omega_z, omega_y, omega_x): Txyz(d) Rz Ry Rx to first order.
fn parameters_from_twist() -> DMatrix<f64> {
    let mut m = DMatrix::zeros(6, 6);
    for (row, col) in [(0, 0), (1, 1), (2, 2), (3, 5), (4, 4), (5, 3)] {
        m[(row, col)] = 1.0;
    }
    m
}

/// The exact deviation oT'o for calibration errors `c` (truth - model), as
/// in the module docs, with the truth observed at `c_t_o`.
pub(crate) fn exact_deviation(
    c_t_o: &Isometry3<f64>,
    model: &CalibrationModel,
    c: &DVector<f64>,
) -> Result<PoseDeviation, BoundsError> {
    let truth_camera = CameraIntrinsics {
        focal_m: model.intrinsics.focal_m * (1.0 + c[0]),
        u0_px: model.intrinsics.u0_px + c[1],
        v0_px: model.intrinsics.v0_px + c[2],
        ..model.intrinsics
    };
    let features: Vec<Option<[f64; 2]>> = model
        .object_points_m
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let k = FIXED_PARAMETERS + 3 * i;
            let truth = p + Vector3::new(c[k], c[k + 1], c[k + 2]);
            truth_camera.project(&(c_t_o * truth))
        })
        .collect();
    if features.iter().any(Option::is_none) {
        return Err(BoundsError::DegenerateObservation {
            reason: "an object point is not in front of the camera".into(),
        });
    }
    let estimate = refine(
        c_t_o,
        &model.object_points_m,
        &features,
        &model.intrinsics,
        &PNP_SETTINGS,
    )
    .ok_or_else(|| BoundsError::DegenerateObservation {
        reason: "pose-from-points did not converge".into(),
    })?;
    let e = Isometry3::from_parts(
        Translation3::new(c[3], c[4], c[5]),
        rotation_from_theta_r(&Vector3::new(c[6], c[7], c[8])),
    );
    let o_t_c = &model.o_t_c_desired;
    let deviation = estimate.c_t_o.inverse() * e * c_t_o * o_t_c * e.inverse() * o_t_c.inverse();
    Ok(PoseDeviation::from_isometry(&deviation))
}

/// A = d(deviation parameters) / dc at c = 0 (see the module docs).
fn sensitivity(
    c_t_o: &Isometry3<f64>,
    model: &CalibrationModel,
) -> Result<DMatrix<f64>, BoundsError> {
    let n = model.object_points_m.len();
    let m = FIXED_PARAMETERS + 3 * n;
    let mut jp = DMatrix::zeros(2 * n, 6);
    let mut jc = DMatrix::zeros(2 * n, m);
    let r: Matrix3<f64> = c_t_o.rotation.to_rotation_matrix().into_inner();
    let k = &model.intrinsics;
    let degenerate = || BoundsError::DegenerateObservation {
        reason: "an object point is not in front of the camera".into(),
    };
    for (i, p) in model.object_points_m.iter().enumerate() {
        let (uv, d_pose) = pose_measurement(c_t_o, p, k).ok_or_else(degenerate)?;
        let d_point = projection_derivative(k, &(c_t_o * p)).ok_or_else(degenerate)?;
        jp.view_mut((2 * i, 0), (2, 6)).copy_from(&d_pose);
        jc[(2 * i, 0)] = uv[0] - k.u0_px;
        jc[(2 * i + 1, 0)] = uv[1] - k.v0_px;
        jc[(2 * i, 1)] = 1.0;
        jc[(2 * i + 1, 2)] = 1.0;
        jc.view_mut((2 * i, FIXED_PARAMETERS + 3 * i), (2, 3))
            .copy_from(&(d_point * r));
    }
    let normal = jp.transpose() * &jp;
    let cholesky = normal
        .cholesky()
        .ok_or_else(|| BoundsError::DegenerateObservation {
            reason: "the pose Jacobian of the points is rank deficient".into(),
        })?;
    // (dp, dtheta) of the estimate per unit c (dp, R = exp(dtheta) R).
    let d_pose = cholesky.solve(&(jp.transpose() * jc));
    // D = cTo_hat^-1 cTo_t has the object-frame twist (-R^T dp, -R^T dtheta).
    let mut twist = DMatrix::zeros(6, m);
    let r_t = DMatrix::from_fn(3, 3, |a, b| r[(b, a)]);
    twist
        .view_mut((0, 0), (3, m))
        .copy_from(&(-&r_t * d_pose.rows(0, 3)));
    twist
        .view_mut((3, 0), (3, m))
        .copy_from(&(-&r_t * d_pose.rows(3, 3)));
    // E conjugated into the object frame at the observation minus at the goal.
    let conjugation = twist_transform(&c_t_o.inverse()) - twist_transform(&model.o_t_c_desired);
    for row in 0..6 {
        for col in 0..6 {
            twist[(row, 3 + col)] += conjugation[(row, col)];
        }
    }
    Ok(parameters_from_twist() * twist)
}

/// The calibration part of Delta for an object observed at `c_t_o_observed`.
pub fn calibration_delta(
    c_t_o_observed: &Isometry3<f64>,
    model: &CalibrationModel,
) -> Result<CalibrationDelta, BoundsError> {
    check_isometry("observed cTo", c_t_o_observed)?;
    model.validate()?;
    let a = sensitivity(c_t_o_observed, model)?;
    let blocks = model.blocks();
    let mut linear = [0.0; 6];
    let mut evaluated = [0.0; 6];
    let mut bound = [0.0; 6];
    for i in 0..6 {
        let mut worst = DVector::zeros(a.ncols());
        for (range, tol) in &blocks {
            let row = a.view((i, range.start), (1, range.len())).transpose();
            let norm = row.norm();
            linear[i] += tol * norm;
            if norm > 0.0 {
                worst
                    .rows_mut(range.start, range.len())
                    .copy_from(&(row * (tol / norm)));
            }
        }
        for sign in [1.0, -1.0] {
            let exact = exact_deviation(c_t_o_observed, model, &(&worst * sign))?;
            evaluated[i] = f64::max(evaluated[i], exact.to_vector()[i].abs());
        }
        let discrepancy = (evaluated[i] - linear[i]).abs();
        bound[i] = linear[i].max(evaluated[i])
            + f64::max(HIGHER_ORDER_MARGIN * linear[i], 2.0 * discrepancy);
    }
    let delta = |v: [f64; 6]| PoseDelta::new([v[0], v[1], v[2]], [v[3], v[4], v[5]]);
    Ok(CalibrationDelta {
        linear: delta(linear)?,
        evaluated: delta(evaluated)?,
        bound: delta(bound)?,
        sensitivity: a,
    })
}

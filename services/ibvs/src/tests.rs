//! Direction of the law for elementary errors, the composed Jacobian against
//! central finite differences, closed loops on the model, limiting, DLS at
//! singularities.

use super::*;
use common::geometry::pose_from_spec;
use common::thesis::CONROD_POINTS_M;
use common::trajectory::{JointRef, Quintic};
use nalgebra::{Matrix2x6, Matrix6, Translation3, UnitQuaternion, Vector3};

/// Goal and bird's-eye start of docs/DESIGN.md §6 (truth and model), rad.
const Q_GOAL: JointVector = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];
const Q_START: JointVector = [1.603, 1.337, -2.604, 0.016, -1.765, 0.499];
const DT_S: f64 = 0.1;

fn model() -> IbvsModel {
    IbvsModel {
        arm: ArmModel::crs_a465(),
        e_t_c: pose_from_spec([0.0, -0.085, 0.070], "Rz(90) Rx(-12.5)").expect("spec"),
        camera: CameraIntrinsics::thesis_xc_hr70(),
        object_points_m: CONROD_POINTS_M.iter().map(|p| Point3::from(*p)).collect(),
    }
}

/// The true object pose of the start and goal of docs/DESIGN.md §6 (truth and model).
fn b_t_o() -> Isometry3<f64> {
    pose_from_spec([0.13, 0.46, 0.17], "Rz(135) Ry(10)").expect("spec")
}

#[allow(
    clippy::approx_constant,
    reason = "Table 6.3 prints 3.14 rad/s; it is a limit, not pi"
)]
fn gains() -> IbvsGains {
    IbvsGains {
        lambda_per_s: 1.0,
        dls_kappa_max: 0.02,
        dls_eps: 0.04,
        min_features: 4,
        qd_max_rad_s: [3.14, 3.14, 3.14, 2.99, 3.02, 2.99].map(|v| v * 0.05),
        velocity_fraction: 0.9,
        segment_limits: CommandLimits {
            q_min_rad: [-2.9845, 0.0, -3.5605, -3.1416, -1.8151, -3.1416],
            q_max_rad: [2.9845, 3.1416, 0.4189, 3.1416, 1.8151, 3.1416],
            qd_max_rad_s: [3.14, 3.14, 3.14, 2.99, 3.02, 2.99].map(|v| v * 0.05),
            qdd_max_rad_s2: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
            velocity_share: 0.98,
            accel_share: 0.5,
        },
    }
}

/// Pixels of every model point seen from camera pose `b_t_c`.
fn project(m: &IbvsModel, b_t_c: &Isometry3<f64>, b_t_o: &Isometry3<f64>) -> Vec<Option<[f64; 2]>> {
    let c_t_o = b_t_c.inverse() * b_t_o;
    m.object_points_m
        .iter()
        .map(|p| m.camera.project(&(c_t_o * p)))
        .collect()
}

fn cosine(a: &Vector6<f64>, b: &Vector6<f64>) -> f64 {
    a.dot(b) / (a.norm() * b.norm())
}

/// v_c for a camera at the goal view displaced by `delta` (camera-frame
/// twist applied for 1 s) from the desired camera, with exact depths.
fn twist_for_displacement(delta: &Vector6<f64>) -> Vector6<f64> {
    let m = model();
    let desired_b_t_c = m.arm.camera_pose(&Q_GOAL, &m.e_t_c);
    let c_star_t_c = Isometry3::new(
        delta.fixed_rows::<3>(0).into_owned(),
        delta.fixed_rows::<3>(3).into_owned(),
    )
    .inverse();
    let b_t_c = desired_b_t_c * c_star_t_c;
    let measured = project(&m, &b_t_c, &b_t_o());
    let desired = project(&m, &desired_b_t_c, &b_t_o());
    let c_t_o = b_t_c.inverse() * b_t_o();
    let depths: Vec<_> = m
        .object_points_m
        .iter()
        .map(|p| Some((c_t_o * p).z))
        .collect();
    let (l, e, _, used) = m.stacked(&measured, &desired, &depths);
    assert_eq!(used, 10);
    camera_twist(&l, &e, &gains()).expect("finite")
}

#[test]
fn translation_error_moves_the_camera_toward_the_goal() {
    for axis in 0..3 {
        // The desired camera is 5 mm along `axis` of the current camera.
        let delta = Vector6::ith(axis, 0.005);
        let v = twist_for_displacement(&delta);
        // To first order v = lambda * (goal - current) = lambda * delta.
        assert!(cosine(&v, &delta) > 0.995, "axis {axis}: {v}");
        assert!((v.norm() / (gains().lambda_per_s * delta.norm()) - 1.0).abs() < 0.05);
    }
}

#[test]
fn rotation_about_the_optical_axis_turns_the_camera_toward_the_goal() {
    let delta = Vector6::ith(5, 0.05);
    let v = twist_for_displacement(&delta);
    assert!(cosine(&v, &delta) > 0.995, "{v}");
    assert!(v[5] > 0.0);
    // Large rotations: right sense of rotation, plus the camera retreat of
    // thesis Figure 3.2 (moving back along the optical axis, v_z < 0).
    let delta = Vector6::ith(5, 1.2);
    let v = twist_for_displacement(&delta);
    assert!(v[5] > 0.0 && v[2] < 0.0, "{v}");
}

#[test]
fn composed_jacobian_matches_central_finite_differences() {
    // d(x_i, y_i)/dq = L_i(x, y, Z) J_c(q): the conventions of eq. 3.23 and
    // of jacobian_camera must agree for eq. 3.21 to be a descent direction.
    let m = model();
    let h = 1e-6;
    let normalized = |q: &JointVector| -> Vec<[f64; 2]> {
        project(&m, &m.arm.camera_pose(q, &m.e_t_c), &b_t_o())
            .into_iter()
            .map(|uv| m.camera.normalized_from_pixel(uv.expect("in view")))
            .collect()
    };
    for q in [Q_GOAL, Q_START, [1.5, 1.0, -2.5, 0.3, -1.2, 0.2]] {
        let x0 = normalized(&q);
        let depths = m.depths_m(&q, &b_t_o());
        let j_c = m.arm.jacobian_camera(&q, &m.e_t_c);
        for (i, xy) in x0.iter().enumerate() {
            let z = depths[i].expect("in front");
            let analytic: Matrix2x6<f64> = interaction_matrix(xy[0], xy[1], z) * j_c;
            for k in 0..6 {
                let (mut plus, mut minus) = (q, q);
                plus[k] += h;
                minus[k] -= h;
                let (xp, xm) = (normalized(&plus)[i], normalized(&minus)[i]);
                for row in 0..2 {
                    let fd = (xp[row] - xm[row]) / (2.0 * h);
                    let err = (analytic[(row, k)] - fd).abs();
                    assert!(err < 1e-7, "q {q:?} point {i} ({row}, {k}): {err}");
                }
            }
        }
    }
}

/// The joint server's reference `t_s` after a segment started: the quintic,
/// then coasting at its end velocity.
fn reference_at(segment: &Quintic, t_s: f64) -> JointRef {
    let duration_s = segment.duration_s();
    if t_s <= duration_s {
        return segment.sample(t_s);
    }
    let end = segment.end();
    JointRef {
        q: std::array::from_fn(|j| end.q[j] + end.qd[j] * (t_s - duration_s)),
        qd: end.qd,
        qdd: [0.0; 6],
    }
}

/// Runs the loop on the model: features projected with the model camera
/// (one period old if `delayed`), the arm on the joint server's reference
/// (q += the segment's motion, a kinematic plant), commands arriving every
/// dt +- 10 % so that a new segment often starts inside the previous one.
/// Every segment must pass the joint server's velocity and acceleration
/// checks. Returns the final rms, the steps, the final q and the smallest
/// distance of any feature to the image border (negative: left it), px.
fn closed_loop(
    q0: JointVector,
    depth_b_t_o: &Isometry3<f64>,
    steps: usize,
    delayed: bool,
) -> (f64, usize, JointVector, f64) {
    let (m, g) = (model(), gains());
    let desired = project(&m, &m.arm.camera_pose(&Q_GOAL, &m.e_t_c), &b_t_o());
    let mut segment = Quintic::new(&JointRef::at_rest(q0), &q0, &[0.0; 6], DT_S).expect("finite");
    let (mut q_previous, mut rms, mut margin_px) = (q0, f64::INFINITY, f64::INFINITY);
    for k in 0..steps {
        let arrival_s = DT_S * (1.0 + 0.1 * (1.7 * k as f64).sin());
        let reference = reference_at(&segment, arrival_s);
        let q = reference.q;
        let q_exposure = if delayed { q_previous } else { q };
        let measured = project(&m, &m.arm.camera_pose(&q_exposure, &m.e_t_c), &b_t_o());
        for [u, v] in measured.iter().flatten() {
            margin_px = margin_px.min(u.min(*v).min(1024.0 - u).min(768.0 - v));
        }
        let inputs = StepInputs {
            q_rad: q,
            reference,
            q_exposure_rad: q_exposure,
            measured_px: &measured,
            desired_px: &desired,
            b_t_o: depth_b_t_o,
            dt_s: DT_S,
        };
        let out = step(&m, &g, &inputs).expect("step");
        rms = out.rms_px;
        if rms < 0.5 {
            return (rms, k, q, margin_px);
        }
        assert!(out.segment_feasible, "step {k}");
        segment = Quintic::new(&reference, &out.q_target_rad, &out.qd_rad_s, DT_S).expect("finite");
        let ext = segment.extrema();
        for j in 0..6 {
            let (v, a) = (ext.qd_abs_max_rad_s[j], ext.qdd_abs_max_rad_s2[j]);
            assert!(v <= g.qd_max_rad_s[j], "step {k} joint {j}: {v} rad/s");
            assert!(
                a <= g.segment_limits.qdd_max_rad_s2[j],
                "step {k} joint {j}: {a} rad/s^2"
            );
        }
        q_previous = q;
    }
    (rms, steps, q_previous, margin_px)
}

#[test]
fn kinematic_closed_loop_from_near_the_goal_converges() {
    let q0: JointVector =
        std::array::from_fn(|j| Q_GOAL[j] + [0.03, -0.03, 0.04, 0.05, -0.04, 0.06][j]);
    // Exact depths, then depths from a model pose 2 cm and 5 deg off.
    let rough = Isometry3::from_parts(
        Translation3::new(0.02, -0.015, 0.01),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 5f64.to_radians()),
    ) * b_t_o();
    for depth_pose in [b_t_o(), rough] {
        let (rms, steps, q, _) = closed_loop(q0, &depth_pose, 400, false);
        assert!(rms < 0.5, "rms {rms} px after {steps} steps");
        let dq = q
            .iter()
            .zip(&Q_GOAL)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dq < 2e-3, "joint error {dq} rad");
    }
}

#[test]
fn velocity_scaling_bounds_every_joint_and_keeps_the_direction() {
    let limit = gains().qd_max_rad_s;
    let inside = [0.01, -0.02, 0.0, 0.1, -0.1, 0.05];
    assert_eq!(scale_to_limits(&inside, &limit), (inside, 1.0));
    let mut seed = 0x2545_f491_u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % 20_001) as f64 / 10_000.0 - 1.0
    };
    for _ in 0..1000 {
        let qd: JointVector = std::array::from_fn(|_| 3.0 * next());
        let (out, s) = scale_to_limits(&qd, &limit);
        assert!(s > 0.0 && s <= 1.0);
        for j in 0..6 {
            assert!(out[j].abs() <= limit[j] * (1.0 + 1e-12), "{out:?}");
            assert!((out[j] - s * qd[j]).abs() < 1e-15);
        }
        // One joint is at its limit unless none had to be scaled.
        let at_limit = (0..6).any(|j| (out[j].abs() - limit[j]).abs() < 1e-12);
        assert!(s == 1.0 || at_limit);
    }
}

#[test]
fn dls_keeps_the_law_finite_at_singularities() {
    let (m, g) = (model(), gains());
    // q5 = 0 aligns joint axes 4 and 6: J_c has rank 5.
    let q = [1.56, 0.85, -2.75, 0.2, 0.0, -0.1];
    let j_c: Matrix6<f64> = m.arm.jacobian_camera(&q, &m.e_t_c);
    assert!(j_c.singular_values().min() < 1e-9);
    // A twist about the lost direction and a generic one.
    for twist in [
        Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.05),
        Vector6::repeat(0.01),
    ] {
        let qd = joint_velocity(&m, &q, &twist, &g).expect("finite");
        assert!(qd.iter().all(|v| v.is_finite() && v.abs() < 10.0), "{qd:?}");
    }
    // Every feature at one point: L has rank 2.
    let measured = vec![Some([600.0, 400.0]); 10];
    let desired = vec![Some([500.0, 380.0]); 10];
    let (l, e, _, _) = m.stacked(&measured, &desired, &[Some(0.2); 10]);
    let v = camera_twist(&l, &e, &g).expect("finite");
    assert!(v.iter().all(|c| c.is_finite()));
}

#[test]
fn too_few_features_are_refused() {
    let (m, g) = (model(), gains());
    let mut measured = project(&m, &m.arm.camera_pose(&Q_START, &m.e_t_c), &b_t_o());
    let desired = project(&m, &m.arm.camera_pose(&Q_GOAL, &m.e_t_c), &b_t_o());
    for f in measured.iter_mut().skip(3) {
        *f = None;
    }
    let inputs = StepInputs {
        q_rad: Q_START,
        reference: JointRef::at_rest(Q_START),
        q_exposure_rad: Q_START,
        measured_px: &measured,
        desired_px: &desired,
        b_t_o: &b_t_o(),
        dt_s: DT_S,
    };
    assert_eq!(
        step(&m, &g, &inputs),
        Err(IbvsError::TooFewFeatures { used: 3, needed: 4 })
    );
}

#[test]
fn approach_from_the_birds_eye_start_converges_with_rough_depths() {
    // The start of docs/DESIGN.md §6 (truth and model), depths from the scenario's rough pose (6 cm, 45 deg
    // off), features one period old: on the model the approach stays well
    // inside the image (no FOV handling is needed here) and converges.
    let rough = pose_from_spec([0.10, 0.40, 0.15], "Rz(90)").expect("spec");
    let (rms, steps, _, margin_px) = closed_loop(Q_START, &rough, 300, true);
    assert!(rms < 0.5 && steps < 150, "rms {rms} px after {steps} steps");
    assert!(margin_px > 50.0, "{margin_px} px");
}

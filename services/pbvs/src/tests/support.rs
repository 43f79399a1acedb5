//! What the tests share: the conrod scene of docs/DESIGN.md §6 (truth and
//! model agree here), the thesis gains, and the closed loop on the robot
//! model through `step` with the joint server's quintics as the plant.

use common::camera::CameraIntrinsics;
use common::geometry::pose_from_spec;
use common::robot::{ArmModel, JointVector};
use common::thesis::CONROD_POINTS_M;
use common::trajectory::{CommandLimits, JointRef, Quintic};
use nalgebra::{Isometry3, Point3};

use crate::{
    AdaptiveGains, BellCurve, CurrentPose, ErrorFrame, PbvsGains, PbvsModel, StepInputs, step,
};

/// The pre-grasp goal and the bird's-eye start of docs/DESIGN.md §6, rad.
pub const Q_GOAL: JointVector = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];
pub const Q_START: JointVector = [1.603, 1.337, -2.604, 0.016, -1.765, 0.499];
pub const DT_S: f64 = 0.1;
/// Table 6.3 velocity limits at the scenario's 5 % scale, rad/s.
#[allow(
    clippy::approx_constant,
    reason = "Table 6.3 prints 3.14 rad/s; it is a limit, not pi"
)]
pub const QD_MAX_RAD_S: JointVector = [0.157, 0.157, 0.157, 0.1495, 0.151, 0.1495];

pub fn model() -> PbvsModel {
    PbvsModel {
        arm: ArmModel::crs_a465(),
        e_t_c: pose_from_spec([0.0, -0.085, 0.070], "Rz(90) Rx(-12.5)").expect("spec"),
        object_centre_m: PbvsModel::centroid(&points()),
    }
}

pub fn camera() -> CameraIntrinsics {
    CameraIntrinsics::thesis_xc_hr70()
}

pub fn points() -> Vec<Point3<f64>> {
    CONROD_POINTS_M.iter().map(|p| Point3::from(*p)).collect()
}

/// The true (= model) object pose.
pub fn b_t_o() -> Isometry3<f64> {
    pose_from_spec([0.13, 0.46, 0.17], "Rz(135) Ry(10)").expect("spec")
}

/// Thesis gains: lambda 1/s, DLS kappa_max 0.02, eps 0.04 (4.5.4), the bell
/// curve m = n = 5 over the whole sensor (4.5.3), 90 % of the velocity limits.
pub fn gains(frame: ErrorFrame, adaptive: bool) -> PbvsGains {
    // Table 6.2, as the joint server enforces them.
    let limits = common::robot::JointLimits::crs_a465();
    let mut fov = AdaptiveGains::for_image(&camera(), BellCurve::THESIS);
    fov.enabled = adaptive;
    PbvsGains {
        lambda_per_s: 1.0,
        error_frame: frame,
        adaptive: fov,
        dls_kappa_max: 0.02,
        dls_eps: 0.04,
        qd_max_rad_s: QD_MAX_RAD_S,
        velocity_fraction: 0.9,
        segment_limits: CommandLimits {
            q_min_rad: limits.q_min_rad,
            q_max_rad: limits.q_max_rad,
            qd_max_rad_s: QD_MAX_RAD_S,
            qdd_max_rad_s2: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
            velocity_share: 0.98,
            accel_share: 0.5,
        },
    }
}

/// The camera pose at q.
pub fn b_t_c(q: &JointVector) -> Isometry3<f64> {
    let m = model();
    m.arm.camera_pose(q, &m.e_t_c)
}

/// Every model point seen from `b_t_c`, in view or not: `None` only behind
/// the camera.
pub fn project_all(b_t_c: &Isometry3<f64>) -> Vec<Option<[f64; 2]>> {
    let c_t_o = b_t_c.inverse() * b_t_o();
    points()
        .iter()
        .map(|p| camera().project(&(c_t_o * p)))
        .collect()
}

/// What the camera measures: the projections inside the image.
pub fn measure(b_t_c: &Isometry3<f64>) -> Vec<Option<[f64; 2]>> {
    project_all(b_t_c)
        .into_iter()
        .map(|uv| uv.filter(|uv| camera().visible(*uv, 0.0)))
        .collect()
}

/// Smallest signed distance of any model point's image to the image
/// border, px: negative once a point has left the image, -inf behind it.
pub fn margin_px(b_t_c: &Isometry3<f64>) -> f64 {
    let (w, h) = (f64::from(camera().width_px), f64::from(camera().height_px));
    project_all(b_t_c)
        .iter()
        .map(|uv| uv.map_or(f64::NEG_INFINITY, |[u, v]| u.min(v).min(w - u).min(h - v)))
        .fold(f64::INFINITY, f64::min)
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

/// What a closed loop did.
#[derive(Debug, Clone)]
pub struct Run {
    /// Steps until the RMS error fell below 0.5 px (`None`: never).
    pub converged_after: Option<usize>,
    pub final_rms_px: f64,
    pub final_q: JointVector,
    /// Smallest [`margin_px`] over the run, px.
    pub min_margin_px: f64,
    /// The camera origin in the desired camera frame over the run, m.
    pub c_star_p_c: Vec<nalgebra::Vector3<f64>>,
    /// Steps with a segment that did not fit the limits.
    pub infeasible_segments: usize,
    /// Smallest entry of D_adaptive over the run.
    pub min_d: f64,
}

impl Run {
    /// Largest |component `axis`| of the camera origin in the desired camera
    /// frame over the run, m (axis 2: along the desired optical axis).
    pub fn max_excursion_m(&self, axis: usize) -> f64 {
        self.c_star_p_c
            .iter()
            .map(|p| p[axis].abs())
            .fold(0.0, f64::max)
    }

    /// Largest distance of the camera origin from the straight line between
    /// its start and the goal (the origin of the desired frame), m.
    pub fn max_line_deviation_m(&self) -> f64 {
        let Some(start) = self.c_star_p_c.first() else {
            return 0.0;
        };
        let dir = start.normalize();
        self.c_star_p_c
            .iter()
            .map(|p| (p - dir * p.dot(&dir)).norm())
            .fold(0.0, f64::max)
    }
}

/// Runs `step` on the model from `q0` to the camera at `q_goal`: features
/// projected with the model camera, the pose from the true bTo through the
/// kinematics at the exposure (a perfect estimate), the arm on the joint
/// server's reference (a kinematic plant), commands every dt +- 10 % so a new
/// segment often starts inside the previous one. Every segment must pass the
/// joint server's velocity and acceleration checks.
pub fn closed_loop(q0: JointVector, q_goal: JointVector, gains: &PbvsGains, steps: usize) -> Run {
    closed_loop_with(q0, q_goal, gains, steps, &PoseSource::Perfect)
}

/// Where the loop's pose estimate comes from.
#[derive(Debug, Clone, Copy)]
pub enum PoseSource {
    /// The true bTo.
    Perfect,
    /// bTo delta(t): an initial error `delta_0` (in the object frame) that
    /// decays as exp(-t / tau) in translation and angle, as a filter
    /// settling from a poor initial estimate (thesis 4.5.1, third task).
    Settling { delta_0: Isometry3<f64>, tau_s: f64 },
}

impl PoseSource {
    pub fn b_t_o(&self, t_s: f64) -> Isometry3<f64> {
        match self {
            PoseSource::Perfect => b_t_o(),
            PoseSource::Settling { delta_0, tau_s } => {
                let s = (-t_s / tau_s).exp();
                let delta = Isometry3::new(
                    delta_0.translation.vector * s,
                    delta_0.rotation.scaled_axis() * s,
                );
                b_t_o() * delta
            }
        }
    }
}

/// [`closed_loop`] with the pose from `source`.
pub fn closed_loop_with(
    q0: JointVector,
    q_goal: JointVector,
    gains: &PbvsGains,
    steps: usize,
    source: &PoseSource,
) -> Run {
    let m = model();
    let goal = b_t_c(&q_goal);
    let c_star_t_o = goal.inverse() * b_t_o();
    let desired = measure(&goal);
    let mut segment = Quintic::new(&JointRef::at_rest(q0), &q0, &[0.0; 6], DT_S).expect("finite");
    let mut run = Run {
        converged_after: None,
        final_rms_px: f64::INFINITY,
        final_q: q0,
        min_margin_px: f64::INFINITY,
        c_star_p_c: Vec::new(),
        infeasible_segments: 0,
        min_d: 1.0,
    };
    for k in 0..steps {
        let arrival_s = DT_S * (1.0 + 0.1 * (1.7 * k as f64).sin());
        let reference = reference_at(&segment, arrival_s);
        let q = reference.q;
        let camera_now = b_t_c(&q);
        run.final_q = q;
        run.min_margin_px = run.min_margin_px.min(margin_px(&camera_now));
        run.c_star_p_c
            .push((goal.inverse() * camera_now).translation.vector);
        let measured = measure(&camera_now);
        let inputs = StepInputs {
            q_rad: q,
            reference,
            current: CurrentPose::InBase {
                b_t_o: source.b_t_o(DT_S * k as f64),
                q_rad: q,
            },
            c_star_t_o: &c_star_t_o,
            measured_px: &measured,
            desired_px: &desired,
            dt_s: DT_S,
        };
        let out = step(&m, gains, &inputs).expect("step");
        run.min_d = run.min_d.min(out.law.d_diagonal.min());
        run.final_rms_px = out.law.convergence.rms_px.unwrap_or(f64::INFINITY);
        if run.final_rms_px < 0.5 && out.law.convergence.features_used == desired.len() {
            run.converged_after = Some(k);
            return run;
        }
        run.infeasible_segments += usize::from(!out.segment_feasible);
        segment = Quintic::new(&reference, &out.q_target_rad, &out.qd_rad_s, DT_S).expect("finite");
        let ext = segment.extrema();
        for j in 0..6 {
            let (v, a) = (ext.qd_abs_max_rad_s[j], ext.qdd_abs_max_rad_s2[j]);
            assert!(v <= gains.qd_max_rad_s[j], "step {k} joint {j}: {v} rad/s");
            assert!(
                a <= gains.segment_limits.qdd_max_rad_s2[j],
                "step {k} joint {j}: {a} rad/s^2"
            );
        }
    }
    run
}

/// The in-limit joint solution for camera pose `b_t_c` nearest `near`.
pub fn ik_near(b_t_c: &Isometry3<f64>, near: &JointVector) -> Option<JointVector> {
    let m = model();
    let b_t_e = b_t_c * m.e_t_c.inverse();
    let distance = |q: &JointVector| {
        q.iter()
            .zip(near)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    m.arm
        .inverse_kinematics(&b_t_e)
        .into_iter()
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
}

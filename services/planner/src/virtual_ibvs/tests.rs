//! Virtual IBVS tests on the conrod scenario (config/conrod.toml, the
//! controller-side model): convergence on the easy approach, the vertex
//! rules of eqs. 5.14-5.16, and a plan that keeps the conrod inside a ROI
//! shrunk by 1/3 per dimension where the straight interpolation does not.

use std::path::Path;

use common::config::Scenario;
use common::msg::Joints;
use common::robot::ArmModel;
use nalgebra::{Isometry3, Point3};

use super::*;
use crate::dvc::{DvcCheck, DvcConfig, Frustum, Roi as DvcRoi};
use crate::ik_selection::{Roi, desired_flange_pose};

const Z_MIN_M: f64 = 0.05;

struct Conrod {
    scene: IbvsScene,
    b_t_o: Isometry3<f64>,
    o_t_c: Isometry3<f64>,
    start: Joints,
    goal: Joints,
    fov_margin_px: f64,
}

fn pose(spec: &common::config::PoseSpec) -> Isometry3<f64> {
    spec.to_isometry().expect("valid pose")
}

fn conrod() -> Conrod {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
    let s = Scenario::load(&file).expect("config/conrod.toml loads");
    let arm = ArmModel::crs_a465();
    let b_t_o = pose(&s.model.object_pose);
    let e_t_c = pose(&s.model.e_t_c);
    let o_t_c = pose(&s.teach.camera_in_object);
    let b_t_e = desired_flange_pose(&b_t_o, &o_t_c.inverse(), &e_t_c);
    let start = s.robot.q_start_rad;
    let goal = arm
        .inverse_kinematics(&b_t_e)
        .into_iter()
        .min_by(|a, b| joint_distance_rad(a, &start).total_cmp(&joint_distance_rad(b, &start)))
        .expect("the teach view is reachable");
    let points_b_m = s
        .model
        .object_points_m
        .iter()
        .map(|p| b_t_o * Point3::from(*p))
        .collect();
    Conrod {
        scene: IbvsScene {
            arm,
            camera: s.model.camera,
            e_t_c,
            points_b_m,
        },
        b_t_o,
        o_t_c,
        start,
        goal,
        fov_margin_px: s.model.mpc.fov_margin_px,
    }
}

impl Conrod {
    /// The teach view backed off `back_m` along the optical axis and turned
    /// `roll_rad` about it, on the IK branch nearest the start.
    fn backed_off_goal(&self, back_m: f64, roll_rad: f64) -> Joints {
        let o_t_c = self.o_t_c
            * nalgebra::Translation3::new(0.0, 0.0, -back_m)
            * nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, roll_rad);
        let b_t_e = desired_flange_pose(&self.b_t_o, &o_t_c.inverse(), &self.scene.e_t_c);
        let near = |q: &Joints| joint_distance_rad(q, &self.start);
        self.scene
            .arm
            .inverse_kinematics(&b_t_e)
            .into_iter()
            .min_by(|a, b| near(a).total_cmp(&near(b)))
            .expect("reachable")
    }

    /// The DVC on the features for the image ROI, shrunk about its centre.
    fn dvc(&self, shrink: f64) -> DvcCheck {
        let roi = Roi::from_image(&self.scene.camera, self.fov_margin_px)
            .and_then(|r| r.shrunk_about_centre(shrink))
            .expect("valid ROI");
        let roi = DvcRoi {
            u_min_px: roi.u_min_px,
            u_max_px: roi.u_max_px,
            v_min_px: roi.v_min_px,
            v_max_px: roi.v_max_px,
        };
        let frustum = Frustum::new(&self.scene.camera, &roi, Z_MIN_M).expect("valid frustum");
        let s = &self.scene;
        DvcCheck::new(
            s.arm.clone(),
            s.e_t_c,
            frustum,
            s.points_b_m.clone(),
            DvcConfig::default(),
        )
        .expect("valid DVC")
    }

    fn run(&self, options: &VirtualIbvsOptions) -> IbvsTrajectory {
        let desired = features_px(&self.scene, &self.goal).expect("goal view projects");
        simulate(&self.scene, &self.start, &desired, options).expect("valid inputs")
    }

    /// Dense oracle: the first sample of qa -> qb where a feature projects
    /// outside `roi` (or not at all).
    fn leaves(&self, qa: &Joints, qb: &Joints, roi: &DvcRoi, samples: usize) -> Option<f64> {
        (0..=samples).map(|i| i as f64 / samples as f64).find(|t| {
            let q: Joints = std::array::from_fn(|j| qa[j] + t * (qb[j] - qa[j]));
            let c_t_b = self.scene.arm.camera_pose(&q, &self.scene.e_t_c).inverse();
            self.scene.points_b_m.iter().any(|p| {
                let p_c = c_t_b * p;
                p_c.z <= Z_MIN_M
                    || self
                        .scene
                        .camera
                        .project(&p_c)
                        .is_none_or(|uv| !roi.contains(uv))
            })
        })
    }
}

#[test]
fn converges_from_the_conrod_start_to_the_teach_view() {
    let c = conrod();
    let options = VirtualIbvsOptions::default();
    let run = c.run(&options);
    assert!(
        run.converged(),
        "{:?} after {} steps",
        run.end,
        run.q_rad.len()
    );
    let last = run.error_px.last().copied().expect("non-empty");
    assert!(last < options.tolerance_px, "{last}");
    // The camera pose is the goal's, and so is the IK branch.
    let end = run.q_rad.last().expect("non-empty");
    let off = joint_distance_rad(end, &c.goal);
    assert!(off < 0.01, "{off} rad from the goal: {end:?}");
    println!(
        "{} steps, start-goal {} rad",
        run.q_rad.len(),
        joint_distance_rad(&c.start, &c.goal)
    );
}

#[test]
fn half_distance_vertex_satisfies_eq_5_14_within_one_step() {
    let c = conrod();
    let run = c.run(&VirtualIbvsOptions::default());
    assert!(run.converged());
    let q = &run.q_rad;
    let (first, last) = (q[0], q[q.len() - 1]);
    let half = 0.5 * joint_distance_rad(&first, &last);
    for from in [HalfDistanceFrom::End, HalfDistanceFrom::Start] {
        let choice = select_vertex(&run, &c.goal, from).expect("a vertex");
        assert_eq!(choice.rule, SelectionRule::HalfDistance);
        let k = choice.index;
        let reference = match from {
            HalfDistanceFrom::End => last,
            HalfDistanceFrom::Start => first,
        };
        let distance = |m: usize| joint_distance_rad(&q[m], &reference);
        // Eq. 5.15 holds at k to within the step to its successor ...
        let step = joint_distance_rad(&q[k], &q[k + 1]);
        assert!((distance(k) - half).abs() <= step + 1e-12, "{from:?}");
        // ... and no later sample crosses: k is the largest zeta (eq. 5.14).
        for m in k + 1..q.len() {
            match from {
                HalfDistanceFrom::End => assert!(distance(m) < half, "{from:?} {m}"),
                HalfDistanceFrom::Start => assert!(distance(m) > half, "{from:?} {m}"),
            }
        }
        assert!(k > 0 && k + 1 < q.len());
    }
}

#[test]
fn partial_run_gives_the_closest_configuration_eq_5_16() {
    let c = conrod();
    let options = VirtualIbvsOptions {
        max_steps: 40,
        ..VirtualIbvsOptions::default()
    };
    let run = c.run(&options);
    assert_eq!(run.end, IbvsEnd::StepBudget);
    let choice = select_vertex(&run, &c.goal, HalfDistanceFrom::End).expect("progress");
    assert_eq!(choice.rule, SelectionRule::ClosestToGoal);
    let best = (1..run.q_rad.len())
        .map(|k| joint_distance_rad(&run.q_rad[k], &c.goal))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(joint_distance_rad(&choice.q_rad, &c.goal), best);
}

#[test]
fn inserted_vertices_keep_the_conrod_in_a_shrunk_roi() {
    // The full teach view does not fit the shrunk ROI (the conrod spans
    // ~550 px at 0.14 m); 0.1 m further back and rolled by -1 rad it does,
    // and the straight interpolation from the start loses it on the way.
    let c = conrod();
    let goal = c.backed_off_goal(0.1, -1.0);
    let dvc = c.dvc(1.0 / 3.0);
    let roi = *dvc.frustum().roi();
    assert!(dvc.margin(&goal).expect("finite").margin_m > 0.0);
    let straight = dvc.certify_segment(&c.start, &goal).expect("finite");
    assert!(!straight.is_certified(), "{straight:?}");
    // A real exit, not the DVC's conservatism.
    assert!(c.leaves(&c.start, &goal, &roi, 400).is_some());
    let plan = plan_visible_path(&c.scene, &dvc, &c.start, &goal, &PlanOptions::default())
        .expect("a visible path");
    let w = &plan.waypoints_rad;
    assert_eq!(w.first(), Some(&c.start));
    assert_eq!(w.last(), Some(&goal));
    assert!(!plan.inserted.is_empty());
    assert_eq!(w.len(), plan.inserted.len() + 2);
    for pair in w.windows(2) {
        let result = dvc.certify_segment(&pair[0], &pair[1]).expect("finite");
        assert!(result.is_certified(), "{result:?}");
        assert_eq!(c.leaves(&pair[0], &pair[1], &roi, 400), None);
    }
    println!("{} IBVS runs, {:?}", plan.ibvs_runs, plan.inserted);
}

#[test]
fn bad_inputs_are_errors() {
    let c = conrod();
    let desired = features_px(&c.scene, &c.goal).expect("projects");
    let options = VirtualIbvsOptions::default();
    let mut nan = c.start;
    nan[4] = f64::NAN;
    assert!(matches!(
        simulate(&c.scene, &nan, &desired, &options),
        Err(VirtualIbvsError::NonFiniteJoints { joint: 4, .. })
    ));
    assert!(matches!(
        simulate(&c.scene, &c.start, &desired[1..], &options),
        Err(VirtualIbvsError::FeatureCount { .. })
    ));
    let mut bad_feature = desired.clone();
    bad_feature[3][1] = f64::INFINITY;
    assert!(matches!(
        simulate(&c.scene, &c.start, &bad_feature, &options),
        Err(VirtualIbvsError::NonFiniteFeature { index: 3 })
    ));
    let bad_options = VirtualIbvsOptions {
        dt_s: f64::NAN,
        ..options
    };
    assert!(matches!(
        simulate(&c.scene, &c.start, &desired, &bad_options),
        Err(VirtualIbvsError::InvalidParameter { what: "dt_s", .. })
    ));
    let mut scene = c.scene.clone();
    scene.points_b_m[0].x = f64::NAN;
    assert!(matches!(
        features_px(&scene, &c.goal),
        Err(VirtualIbvsError::NonFinitePoint { index: 0 })
    ));
    let dvc = c.dvc(0.0);
    assert!(matches!(
        plan_visible_path(&c.scene, &dvc, &c.start, &nan, &PlanOptions::default()),
        Err(PlanError::Input(VirtualIbvsError::NonFiniteJoints { .. }))
    ));
}

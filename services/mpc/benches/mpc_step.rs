//! Timing of `MpcController::step` on the conrod scenario of thesis 6.9
//! (config/conrod.toml, MpcConfig::default(): Np 10, Nc 1, dt 0.1 s, W 1e4,
//! 3 SQP iterations, 10 features, 5 % velocity limits) over realistic
//! closed-loop sequences on a kinematic plant (q_{k+1} = q(1|k)) from the
//! bird's-eye start toward the taught view, every step timed: with the
//! refreshed object pose, with an extra (DCC) joint box that binds, with the
//! rough pose (FOV rows active), and with 2 and 1 SQP iterations (is the
//! third worth it?). A second pass records the controller's `mpc.*` trace
//! spans to show which phase dominates (the tracing adds a little).
//! Finally a cost sweep (issue 10, item 8): the refreshed-pose run at
//! horizons Np 5, 10, 20, 40 against 4, 10 and 32 features (4: a subset of
//! the conrod points; 32: the conrod plus 22 synthetic points on the plane
//! of its top face, z = 0 in the object frame), one line per size point;
//! then the same grid for a fixed amount of work: one cold step (no warm
//! start, one SQP iteration) at the start configuration, and the phases
//! of the largest point (Np 40, 32 features).
//! Run: `cargo bench -p mpc --bench mpc_step` (target: median <= 2 ms,
//! p99 <= 10 ms on the shared 2-core VM; its p99 is mostly other load).

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

use common::camera::CameraIntrinsics;
use common::config::Scenario;
use common::robot::{ArmModel, JointVector};
use common::timing::Summary;
use mpc::{JointBox, MpcController, PredictionModel, StepInputs};
use nalgebra::{Isometry3, Point3};
use tracing::span::{Attributes, Id, Record};
use tracing::{Event, Metadata, Subscriber};

/// Closed-loop steps per run: the approach from the bird's-eye start plus
/// the settling near the goal.
const STEPS: usize = 200;
/// Identical runs per variant (the samples differ only by machine noise).
const REPEATS: usize = 5;

/// Prediction horizons of the cost sweep.
const SWEEP_NP: [u32; 4] = [5, 10, 20, 40];
/// Timed cold steps per size point of the fixed-work sweep.
const COLD_STEPS: usize = 1_000;
/// Feature counts of the cost sweep (32 = `common::msg::MAX_FEATURES`).
const SWEEP_FEATURES: [usize; 3] = [4, 10, 32];
/// The conrod points kept for 4 features: the big end's two outer corners,
/// its inner tip and the small end (no three collinear).
const SUBSET_4: [usize; 4] = [0, 6, 3, 9];

/// The simulated world and the controller's model of it.
struct World {
    arm: ArmModel,
    truth_camera: CameraIntrinsics,
    truth_e_t_c: Isometry3<f64>,
    truth_b_t_o: Isometry3<f64>,
    truth_points: Vec<Point3<f64>>,
    model: PredictionModel,
    rough_b_t_o: Isometry3<f64>,
    q_start: JointVector,
    qd_max: JointVector,
    desired_px: Vec<[f64; 2]>,
    /// The taught view cTo (the reference of extra points).
    c_t_o_goal: Isometry3<f64>,
}

fn pose(spec: &common::config::PoseSpec) -> Isometry3<f64> {
    spec.to_isometry().unwrap_or_else(|e| panic!("pose: {e}"))
}

fn points(p: &[[f64; 3]]) -> Vec<Point3<f64>> {
    p.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect()
}

impl World {
    fn load() -> World {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
        let s = Scenario::load(&file).unwrap_or_else(|e| panic!("{e}"));
        let truth_points = points(&s.truth.object_points_m);
        // The taught reference: the real camera at the pre-grasp view.
        let c_t_o_goal = pose(&s.teach.camera_in_object).inverse();
        let desired_px = truth_points
            .iter()
            .map(|p| s.truth.camera.project(&(c_t_o_goal * p)))
            .collect::<Option<Vec<_>>>()
            .expect("goal view projects");
        let arm = ArmModel::crs_a465();
        World {
            model: PredictionModel {
                arm: arm.clone(),
                camera: s.model.camera,
                e_t_c: pose(&s.model.e_t_c),
                object_points_m: points(&s.model.object_points_m),
            },
            arm,
            truth_camera: s.truth.camera,
            truth_e_t_c: pose(&s.truth.e_t_c),
            truth_b_t_o: pose(&s.truth.object_pose),
            truth_points,
            rough_b_t_o: pose(&s.model.object_pose),
            q_start: s.robot.q_start_rad,
            qd_max: s.robot.qd_max_rad_s.map(|v| v * s.robot.velocity_scale),
            desired_px,
            c_t_o_goal,
        }
    }

    /// The same world with `n` features: the conrod points of [`SUBSET_4`]
    /// for 4, all ten for 10, and for more the ten plus synthetic points
    /// (identical in truth and model) from [`World::extra_points`].
    fn with_features(&self, n: usize) -> World {
        let mut w = World {
            arm: self.arm.clone(),
            model: self.model.clone(),
            truth_points: self.truth_points.clone(),
            desired_px: self.desired_px.clone(),
            ..*self
        };
        if n == SUBSET_4.len() {
            w.truth_points = SUBSET_4.iter().map(|&i| self.truth_points[i]).collect();
            w.model.object_points_m = SUBSET_4
                .iter()
                .map(|&i| self.model.object_points_m[i])
                .collect();
        } else if n > self.truth_points.len() {
            let extra = self.extra_points(n - self.truth_points.len());
            w.truth_points.extend(&extra);
            w.model.object_points_m.extend(&extra);
        } else {
            assert_eq!(n, self.truth_points.len(), "unsupported feature count");
        }
        w.desired_px = w
            .truth_points
            .iter()
            .map(|p| self.truth_camera.project(&(self.c_t_o_goal * p)))
            .collect::<Option<Vec<_>>>()
            .expect("goal view projects");
        w
    }

    /// `count` synthetic object points on the plane z = 0 of the object
    /// frame (the conrod's top face): candidates on a 5 mm grid that stay
    /// 60 px inside the image at the start and at the taught view and 8 mm
    /// from every conrod point, picked farthest-first (each the candidate
    /// farthest from every point chosen so far), so they spread over the
    /// visible part of the object.
    fn extra_points(&self, count: usize) -> Vec<Point3<f64>> {
        let start_c_t_o = self
            .arm
            .camera_pose(&self.q_start, &self.truth_e_t_c)
            .inverse()
            * self.truth_b_t_o;
        let cam = &self.truth_camera;
        let inside = |c_t_o: &Isometry3<f64>, p: &Point3<f64>| {
            let m = 60.0;
            cam.project(&(c_t_o * p)).is_some_and(|[u, v]| {
                u > m
                    && v > m
                    && u < f64::from(cam.width_px) - m
                    && v < f64::from(cam.height_px) - m
            })
        };
        let mut chosen: Vec<Point3<f64>> = self.truth_points.clone();
        let mut candidates: Vec<Point3<f64>> = (-10..=30)
            .flat_map(|i| {
                (-16..=16)
                    .map(move |j| Point3::new(0.005 * f64::from(i), 0.005 * f64::from(j), 0.0))
            })
            .filter(|p| {
                inside(&self.c_t_o_goal, p)
                    && inside(&start_c_t_o, p)
                    && chosen.iter().all(|c| (c - p).norm() >= 0.008)
            })
            .collect();
        let mut extra = Vec::with_capacity(count);
        while extra.len() < count {
            let gap = |p: &Point3<f64>| {
                chosen
                    .iter()
                    .map(|c| (c - p).norm())
                    .fold(f64::INFINITY, f64::min)
            };
            let k = (0..candidates.len())
                .max_by(|&a, &b| gap(&candidates[a]).total_cmp(&gap(&candidates[b])))
                .expect("enough visible candidate points");
            let p = candidates.swap_remove(k);
            chosen.push(p);
            extra.push(p);
        }
        extra
    }

    /// The real camera's view of the real object at q.
    fn measure(&self, q: &JointVector) -> Vec<Option<[f64; 2]>> {
        let c_t_o = self.arm.camera_pose(q, &self.truth_e_t_c).inverse() * self.truth_b_t_o;
        self.truth_points
            .iter()
            .map(|p| self.truth_camera.project(&(c_t_o * p)))
            .collect()
    }

    /// The refreshed model pose of docs/DESIGN.md §9 (controllers), bTo = bTe(q) eTc_model cTo, with
    /// a perfect observer's cTo.
    fn refreshed_b_t_o(&self, q: &JointVector) -> Isometry3<f64> {
        let c_t_o = self.arm.camera_pose(q, &self.truth_e_t_c).inverse() * self.truth_b_t_o;
        self.arm.camera_pose(q, &self.model.e_t_c) * c_t_o
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Pose {
    Refreshed,
    Rough,
}

/// One timed scenario.
#[derive(Clone, Copy)]
struct Variant {
    name: &'static str,
    pose: Pose,
    dcc: bool,
    sqp_iterations: u32,
    horizon_np: u32,
}

/// What one or more runs of a variant did, besides the step times.
#[derive(Default)]
struct Stats {
    /// Steps by accepted SQP iterations (0, 1, 2, 3+).
    iterations: [u32; 4],
    velocity_limit: u32,
    extra_bounds: u32,
    fov: u32,
    /// RMS error per step of the last run, px.
    rms_px: Vec<f64>,
}

/// One closed-loop run; pushes every step's wall time.
fn run(world: &World, v: Variant, samples_ns: &mut Vec<u64>, stats: &mut Stats) {
    let cfg = common::config::MpcConfig {
        sqp_max_iterations: v.sqp_iterations,
        horizon_np: v.horizon_np,
        ..Default::default()
    };
    let mut ctrl = MpcController::new(&cfg, world.model.clone(), world.qd_max)
        .unwrap_or_else(|e| panic!("{e}"));
    // A DCC box of half the horizon's reach around q_k: it binds whenever
    // the plan moves fast.
    let half = world
        .qd_max
        .map(|v| 0.5 * v * cfg.dt_s * f64::from(cfg.horizon_np));
    let mut q = world.q_start;
    stats.rms_px.clear();
    for _ in 0..STEPS {
        let measured = world.measure(&q);
        let b_t_o = match v.pose {
            Pose::Refreshed => world.refreshed_b_t_o(&q),
            Pose::Rough => world.rough_b_t_o,
        };
        let dcc_box = JointBox {
            q_min_rad: std::array::from_fn(|r| q[r] - half[r]),
            q_max_rad: std::array::from_fn(|r| q[r] + half[r]),
        };
        let inputs = StepInputs {
            q_rad: q,
            measured_px: &measured,
            desired_px: &world.desired_px,
            b_t_o: &b_t_o,
            extra_bounds: v.dcc.then_some(&dcc_box),
            object_twist: None,
            velocity_scale: 1.0,
            deadline_passed: None,
        };
        let t0 = Instant::now();
        let out = ctrl.step(black_box(&inputs));
        samples_ns.push(t0.elapsed().as_nanos() as u64);
        let out = out.unwrap_or_else(|e| panic!("step: {e}"));
        stats.iterations[(out.iterations as usize).min(3)] += 1;
        stats.velocity_limit += u32::from(out.active.velocity_limit);
        stats.extra_bounds += u32::from(out.active.extra_bounds);
        stats.fov += u32::from(out.active.fov);
        stats.rms_px.push(out.rms_px);
        q = out.q_target_rad;
    }
}

fn ms(ns: u64) -> f64 {
    ns as f64 / 1e6
}

fn report(name: &str, samples_ns: &mut [u64], stats: &Stats) {
    let n = samples_ns.len() as f64;
    let s = Summary::of(samples_ns);
    let its = &stats.iterations;
    let mean_its = (its[1] + 2 * its[2] + 3 * its[3]) as f64 / n;
    let pct = |c: u32| 100.0 * f64::from(c) / n;
    let below = |px: f64| {
        stats
            .rms_px
            .iter()
            .position(|r| *r < px)
            .map_or("never".into(), |k| format!("step {}", k + 1))
    };
    println!(
        "{name}: {} steps, median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        s.count,
        ms(s.p50),
        ms(s.p99),
        ms(s.max)
    );
    println!(
        "  SQP its mean {mean_its:.2} (0/1/2/3: {}/{}/{}/{}), active: velocity {:.0} %, \
         box {:.0} %, FOV {:.0} %; RMS < 1 px at {}, < 0.5 px at {}, final {:.2} px",
        its[0],
        its[1],
        its[2],
        its[3],
        pct(stats.velocity_limit),
        pct(stats.extra_bounds),
        pct(stats.fov),
        below(1.0),
        below(0.5),
        stats.rms_px.last().copied().unwrap_or(f64::NAN)
    );
}

/// Wall time per trace span name ("mpc.linearise", "mpc.qp_solve", ...):
/// spans of one name never nest, so the span id is the name's index.
#[derive(Default)]
struct Phases {
    names: Mutex<Vec<&'static str>>,
    open: Mutex<Vec<(u64, Instant)>>,
    samples: Mutex<BTreeMap<&'static str, Vec<u64>>>,
}

impl Subscriber for Phases {
    fn enabled(&self, _: &Metadata<'_>) -> bool {
        true
    }
    fn new_span(&self, span: &Attributes<'_>) -> Id {
        let mut names = self.names.lock().expect("lock");
        let name = span.metadata().name();
        let i = match names.iter().position(|n| *n == name) {
            Some(i) => i,
            None => {
                names.push(name);
                names.len() - 1
            }
        };
        Id::from_u64(i as u64 + 1)
    }
    fn record(&self, _: &Id, _: &Record<'_>) {}
    fn record_follows_from(&self, _: &Id, _: &Id) {}
    fn event(&self, _: &Event<'_>) {}
    fn enter(&self, span: &Id) {
        let now = Instant::now();
        self.open.lock().expect("lock").push((span.into_u64(), now));
    }
    fn exit(&self, span: &Id) {
        let now = Instant::now();
        let mut open = self.open.lock().expect("lock");
        if let Some(k) = open.iter().rposition(|(id, _)| *id == span.into_u64()) {
            let (id, t0) = open.remove(k);
            let name = self.names.lock().expect("lock")[id as usize - 1];
            let ns = now.duration_since(t0).as_nanos() as u64;
            self.samples
                .lock()
                .expect("lock")
                .entry(name)
                .or_default()
                .push(ns);
        }
    }
}

/// Per phase: calls per step, mean and median per call, and the share of
/// the total step time.
fn phase_breakdown(world: &World, v: Variant) {
    let phases = std::sync::Arc::new(Phases::default());
    let mut steps_ns = Vec::new();
    tracing::subscriber::with_default(phases.clone(), || {
        for _ in 0..REPEATS {
            run(world, v, &mut steps_ns, &mut Stats::default());
        }
    });
    let steps = steps_ns.len() as f64;
    let total: u64 = steps_ns.iter().sum();
    println!(
        "phases of {} (traced, mean step {:.3} ms):",
        v.name,
        ms(total) / steps
    );
    let samples = phases.samples.lock().expect("lock");
    for (name, v) in samples.iter() {
        let sum: u64 = v.iter().sum();
        let mut v = v.clone();
        let s = Summary::of(&mut v);
        println!(
            "    {name:<16} {:>5.2} calls/step, mean {:.3} ms, median {:.3} ms, \
             p99 {:.3} ms, {:>4.1} % of the step",
            v.len() as f64 / steps,
            ms(sum) / v.len() as f64,
            ms(s.p50),
            ms(s.p99),
            100.0 * sum as f64 / total as f64
        );
    }
}

fn main() {
    let world = World::load();
    let base = Variant {
        name: "conrod, refreshed pose",
        pose: Pose::Refreshed,
        dcc: false,
        sqp_iterations: 3,
        horizon_np: 10,
    };
    let dcc = Variant {
        name: "conrod, refreshed pose, DCC box",
        dcc: true,
        ..base
    };
    let variants = [
        base,
        dcc,
        Variant {
            name: "conrod, rough pose (thesis-pure)",
            pose: Pose::Rough,
            ..base
        },
        Variant {
            name: "conrod, refreshed pose, 2 SQP its",
            sqp_iterations: 2,
            ..base
        },
        Variant {
            name: "conrod, refreshed pose, 1 SQP it",
            sqp_iterations: 1,
            ..base
        },
    ];
    for v in variants {
        let mut samples = Vec::with_capacity(STEPS * REPEATS);
        let mut stats = Stats::default();
        for _ in 0..REPEATS {
            run(&world, v, &mut samples, &mut stats);
        }
        report(v.name, &mut samples, &stats);
    }
    phase_breakdown(&world, base);
    phase_breakdown(&world, dcc);
    sweep(&world, base);
    phase_breakdown(
        &world.with_features(32),
        Variant {
            name: "conrod + 22 points, refreshed pose, Np 40",
            horizon_np: 40,
            ..base
        },
    );
}

/// The cost sweep: every step of `REPEATS` closed-loop runs per size point.
/// The runs differ with Np and n, so each line also gives the mean accepted
/// SQP iterations, the share of steps with a binding FOV row and the final
/// RMS error of the last run.
fn sweep(world: &World, base: Variant) {
    println!("cost sweep (refreshed pose, Nc 1, at most 3 SQP its):");
    for n in SWEEP_FEATURES {
        let w = world.with_features(n);
        for np in SWEEP_NP {
            let v = Variant {
                horizon_np: np,
                ..base
            };
            let mut samples = Vec::with_capacity(STEPS * REPEATS);
            let mut stats = Stats::default();
            for _ in 0..REPEATS {
                run(&w, v, &mut samples, &mut stats);
            }
            let steps = samples.len() as f64;
            let its = &stats.iterations;
            let mean_its = f64::from(its[1] + 2 * its[2] + 3 * its[3]) / steps;
            let line = Summary::of(&mut samples).bench_line(
                &format!("step Np {np:>2}, {n:>2} features"),
                1e6,
                "ms",
                3,
            );
            println!(
                "{line}; SQP its {mean_its:.2}, FOV {:.0} %, final RMS {:.2} px",
                100.0 * f64::from(stats.fov) / steps,
                stats.rms_px.last().copied().unwrap_or(f64::NAN)
            );
        }
    }
    println!("fixed work (cold step at the start, 1 SQP it, refreshed pose):");
    for n in SWEEP_FEATURES {
        let w = world.with_features(n);
        for np in SWEEP_NP {
            let mut samples = cold_steps(&w, np);
            println!(
                "{}",
                Summary::of(&mut samples).bench_line(
                    &format!("cold step Np {np:>2}, {n:>2} features"),
                    1e6,
                    "ms",
                    3
                )
            );
        }
    }
}

/// [`COLD_STEPS`] times the same step: q_start, no previous plan, one SQP
/// iteration (one linearisation, one QP, one line search).
fn cold_steps(world: &World, horizon_np: u32) -> Vec<u64> {
    let cfg = common::config::MpcConfig {
        sqp_max_iterations: 1,
        horizon_np,
        ..Default::default()
    };
    let mut ctrl = MpcController::new(&cfg, world.model.clone(), world.qd_max)
        .unwrap_or_else(|e| panic!("{e}"));
    let q = world.q_start;
    let measured = world.measure(&q);
    let b_t_o = world.refreshed_b_t_o(&q);
    let inputs = StepInputs {
        q_rad: q,
        measured_px: &measured,
        desired_px: &world.desired_px,
        b_t_o: &b_t_o,
        extra_bounds: None,
        object_twist: None,
        velocity_scale: 1.0,
        deadline_passed: None,
    };
    let mut samples = Vec::with_capacity(COLD_STEPS);
    for _ in 0..COLD_STEPS {
        ctrl.reset();
        let t0 = Instant::now();
        let out = ctrl.step(black_box(&inputs));
        samples.push(t0.elapsed().as_nanos() as u64);
        black_box(out.unwrap_or_else(|e| panic!("step: {e}")));
    }
    samples
}

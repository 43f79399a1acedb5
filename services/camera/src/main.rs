//! `camera`: the simulated Sony XC-HR70 (thesis 6.9.1). At the frame rate,
//! on absolute deadlines, it takes the measured joint state interpolated to
//! the exposure time, puts the TRUE camera (true eTc, true intrinsics) there
//! and renders the TRUE scene straight into the loaned shared-memory frame
//! of `{ns}/camera/image`. `origin_ns` (the exposure time) starts here.
//! The true object moves by `[truth.object_motion]` and the frames suffer
//! the faults of `[truth.faults]` on the run clock (`CAVS_RUN_START_NS`);
//! every frame with an injected fault is reported on `{ns}/sim/faults`.
//!
//! `--teach DIR` instead renders the reference image from the scenario's
//! `[teach]` pose (reached by IK on the truth) into DIR and exits.

use std::path::{Path, PathBuf};
use std::time::Duration;

use camera::{ExposureInterpolator, FrameClock, WorldEvents};
use clap::Parser;
use common::bus::{Bus, install_shutdown_handler, shutdown_requested};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::Scenario;
use common::image_io::write_grey_png;
use common::msg::{ImageFrame, InjectedFault, JointState, Joints, process_state};
use common::reference::{REFERENCE_CAPTURE_FILE, REFERENCE_IMAGE_FILE, ReferenceCapture};
use common::robot::ArmModel;
use common::timing::{now_ns, run_start_ns, sleep_until_ns};
use nalgebra::{Isometry3, Point3};
use sim::render::{FrameInput, Renderer, Scene};

/// Longest wait for the joint state that brackets an exposure.
const JOINT_STATE_WAIT: Duration = Duration::from_millis(5);

/// Simulated camera: renders the true scene at the measured joint state.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Render the reference image of the scenario's [teach] pose into this
    /// directory (reference.png, reference_capture.toml) and exit.
    #[arg(long, value_name = "DIR")]
    teach: Option<PathBuf>,
}

struct World {
    arm: ArmModel,
    true_e_t_c: Isometry3<f64>,
    true_b_t_o: Isometry3<f64>,
    points: Vec<Point3<f64>>,
    renderer: Renderer,
    events: WorldEvents,
}

fn world(scenario: &Scenario) -> World {
    let fail = |e: String| -> ! { fatal("camera", e) };
    let truth = &scenario.truth;
    // The TRUE obstacles: the model's unless the scenario says where the real ones are.
    let geometry = truth
        .collision
        .as_ref()
        .unwrap_or(&scenario.model.collision);
    let scene = Scene::from_collision(geometry, &truth.render).unwrap_or_else(|e| fail(e));
    let true_b_t_o = truth.object_pose.to_isometry().unwrap_or_else(|e| fail(e));
    let points: Vec<Point3<f64>> = truth
        .object_points_m
        .iter()
        .map(|p| Point3::from(*p))
        .collect();
    World {
        arm: ArmModel::crs_a465(),
        true_e_t_c: truth.e_t_c.to_isometry().unwrap_or_else(|e| fail(e)),
        true_b_t_o,
        renderer: Renderer::with_scene(&truth.camera, &truth.render, scene)
            .unwrap_or_else(|e| fail(e)),
        events: WorldEvents::new(
            true_b_t_o,
            truth.object_motion.as_ref(),
            &truth.faults,
            points.len(),
            truth.render.frame_rate_hz,
        ),
        points,
    }
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    let mut world = world(&scenario);
    match &args.teach {
        Some(dir) => teach(&scenario, &mut world, dir),
        None => stream(&args, &scenario, &mut world),
    }
}

/// Renders the reference view: the camera at oTc of `[teach]` relative to the
/// TRUE object, through the IK solution nearest the start configuration.
fn teach(scenario: &Scenario, w: &mut World, dir: &Path) {
    let o_t_c = scenario
        .teach
        .camera_in_object
        .to_isometry()
        .unwrap_or_else(|e| fatal("camera", e));
    let b_t_e = w.true_b_t_o * o_t_c * w.true_e_t_c.inverse();
    let start = scenario.robot.q_start_rad;
    let distance = |q: &Joints| (0..6).map(|j| (q[j] - start[j]).abs()).fold(0.0, f64::max);
    let q = w
        .arm
        .inverse_kinematics(&b_t_e)
        .into_iter()
        .filter(|q| (0..6).all(|j| q[j] >= scenario.robot.q_min_rad[j] && q[j] <= scenario.robot.q_max_rad[j]))
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))
        .unwrap_or_else(|| fatal("camera", "teach: the [teach] camera pose is out of the robot's reach within its joint limits"));
    let width = scenario.truth.camera.width_px;
    let height = scenario.truth.camera.height_px;
    let mut pixels = vec![0u8; width as usize * height as usize];
    let b_t_c = w.arm.camera_pose(&q, &w.true_e_t_c);
    let stats = w
        .renderer
        .render(&b_t_c, &w.true_b_t_o, &w.points, &mut pixels)
        .unwrap_or_else(|e| fatal("camera", e));
    if let Err(e) = std::fs::create_dir_all(dir) {
        fatal(
            "camera",
            format!("teach: cannot create {}: {e}", dir.display()),
        );
    }
    let image = dir.join(REFERENCE_IMAGE_FILE);
    write_grey_png(&image, width, height, &pixels).unwrap_or_else(|e| fatal("camera", e));
    let capture =
        toml::to_string(&ReferenceCapture { q_rad: q }).unwrap_or_else(|e| fatal("camera", e));
    let capture_path = dir.join(REFERENCE_CAPTURE_FILE);
    std::fs::write(&capture_path, capture)
        .unwrap_or_else(|e| fatal("camera", format!("{}: {e}", capture_path.display())));
    println!(
        "camera: reference image {} at q = {q:.4?} ({} of {} features visible)",
        image.display(),
        stats.visible_features,
        w.points.len()
    );
}

/// The frame loop.
fn stream(args: &Args, scenario: &Scenario, w: &mut World) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("camera", e) };
    if let Err(e) = install_shutdown_handler() {
        fail(&e);
    }
    let bus = Bus::open(&args.common.ns, "camera").unwrap_or_else(|e| fail(&e));
    let states = bus.subscriber::<JointState>().unwrap_or_else(|e| fail(&e));
    let frames = bus.publisher::<ImageFrame>().unwrap_or_else(|e| fail(&e));
    let injected = bus
        .publisher::<InjectedFault>()
        .unwrap_or_else(|e| fail(&e));
    let run_start = run_start_ns(now_ns()).unwrap_or_else(|e| fail(&e));
    let rate_hz = scenario.truth.render.frame_rate_hz;
    let mut clock = FrameClock::new(rate_hz, now_ns());
    let mut status = bus
        .status_reporter(clock.period_ns())
        .unwrap_or_else(|e| fail(&e));
    let mut history = ExposureInterpolator::new();
    let (width, height) = (
        scenario.truth.camera.width_px,
        scenario.truth.camera.height_px,
    );
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!(rate_hz, "camera running on {}", frames.service());

    while !shutdown_requested() {
        let exposure_ns = clock.next_deadline_ns();
        sleep_until_ns(exposure_ns);
        let woke = now_ns();
        let late_frames = clock.advance(woke);
        if late_frames > 0 {
            status.record_overrun();
        }
        let plan = w.events.frame(exposure_ns, run_start, w.points.len());
        if plan.has_fault() {
            let reported = injected.publish_with(exposure_ns, |m| {
                m.frame_index = plan.frame_index;
                m.dropped = u32::from(plan.dropped);
                m.hidden_features = plan.hidden_count() as u32;
                m.delay_ns = plan.delay_ns;
            });
            if let Err(e) = reported {
                status.record_error(&e.to_string());
            }
        }
        if plan.dropped {
            let _ = status.tick();
            continue;
        }
        // The exposure's joint state: wait briefly for the 1 kHz sample
        // after the exposure so the interpolation brackets it.
        let mut q_qd = None;
        let wait_until = woke + JOINT_STATE_WAIT.as_nanos() as u64;
        while q_qd.is_none() && now_ns() < wait_until {
            let _ = states.drain(|s| history.push(s.header.stamp_ns, s.q_rad, s.qd_rad_s));
            q_qd = history.at(exposure_ns);
            if q_qd.is_none() {
                let _ = states.wait(Duration::from_millis(1));
            }
        }
        let Some((q, qd)) = q_qd else {
            status.record_error("no joint state around the exposure: frame skipped");
            let _ = status.tick();
            continue;
        };
        let b_t_c = w.arm.camera_pose(&q, &w.true_e_t_c);
        let mut render_error = None;
        let published = frames.publish_with(exposure_ns, |f| {
            f.width_px = width;
            f.height_px = height;
            f.q_at_exposure_rad = q;
            f.qd_at_exposure_rad_s = qd;
            let out = &mut f.pixels[..width as usize * height as usize];
            let frame = FrameInput {
                b_t_c: &b_t_c,
                b_t_o: &plan.b_t_o,
                object_points_o: &w.points,
                hidden: &plan.hidden,
                time_s: plan.t_s,
            };
            if let Err(e) = w.renderer.render_frame(&frame, out) {
                render_error = Some(e.to_string());
            }
            // A delay spike: the frame leaves the camera late.
            if plan.delay_ns > 0 {
                sleep_until_ns(now_ns() + plan.delay_ns);
            }
        });
        if let Some(e) = render_error.or_else(|| published.err().map(|e| e.to_string())) {
            status.record_error(&e);
            tracing::error!("{e}");
        }
        status.record_cycle(woke.saturating_sub(exposure_ns), now_ns() - woke);
        let _ = status.tick();
    }
    status.set_state(process_state::FINISHED);
    let _ = status.publish_now();
}

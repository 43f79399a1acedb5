//! `tracker`: follows the object's features in every `{ns}/camera/image`
//! frame (adaptive windows and thresholds, thesis 6.9.1) and publishes
//! `{ns}/vision/features` with the frame's `origin_ns` and joint state.
//! The first frame's blobs are matched to the MODEL's points around the
//! rough object pose (full-perspective check, `tracker::model_correspondence`);
//! later the observer's estimate (when it has one) predicts where lost
//! features come back.
//!
//! `--reference PNG --out FILE` instead tracks one reference image (the
//! teach step) and writes its features for the controller; it exits non-zero,
//! writing nothing, unless every model point was found unambiguously.

use std::path::{Path, PathBuf};

use clap::Parser;
use common::bus::{Bus, SHUTDOWN_POLL, install_shutdown_handler, shutdown_requested};
use common::camera::CameraIntrinsics;
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::{Scenario, load_toml};
use common::image_io::read_grey_png;
use common::msg::{Features, ImageFrame, Joints, PoseEstimate, process_state};
use common::reference::{REFERENCE_CAPTURE_FILE, ReferenceCapture, ReferenceFeatures};
use common::robot::ArmModel;
use common::timing::now_ns;
use nalgebra::{Isometry3, Point3};
use tracker::teach::reference_features;
use tracker::{ImageView, RoughView, Tracker, fill_features};

/// Feature tracker on the camera frames.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Track this one reference image (PNG) instead of the camera stream.
    #[arg(long, value_name = "PNG", requires = "out")]
    reference: Option<PathBuf>,
    /// Where to write the reference features (with --reference).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

/// What the controller side believes, to predict where features are.
struct Model {
    arm: ArmModel,
    e_t_c: Isometry3<f64>,
    camera: CameraIntrinsics,
    points: Vec<Point3<f64>>,
    rough_b_t_o: Isometry3<f64>,
}

impl Model {
    fn new(s: &Scenario) -> Model {
        let fail = |e: String| -> ! { fatal("tracker", e) };
        Model {
            arm: ArmModel::crs_a465(),
            e_t_c: s.model.e_t_c.to_isometry().unwrap_or_else(|e| fail(e)),
            camera: s.model.camera,
            points: s
                .model
                .object_points_m
                .iter()
                .map(|p| Point3::from(*p))
                .collect(),
            rough_b_t_o: s
                .model
                .object_pose
                .to_isometry()
                .unwrap_or_else(|e| fail(e)),
        }
    }

    /// The model's view from `q` of the object believed at `b_t_o`.
    fn rough_view(&self, q: &Joints, b_t_o: &Isometry3<f64>) -> RoughView {
        RoughView::from_configuration(
            &self.arm,
            q,
            &self.e_t_c,
            b_t_o,
            self.camera,
            self.points.clone(),
        )
    }

    /// Pixel predictions of every model point with the camera at `q`.
    fn predict(&self, q: &Joints, b_t_o: &Isometry3<f64>) -> Vec<Option<[f64; 2]>> {
        let c_t_o = self.arm.camera_pose(q, &self.e_t_c).inverse() * b_t_o;
        self.points
            .iter()
            .map(|p| self.camera.project(&(c_t_o * p)))
            .collect()
    }
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    let model = Model::new(&scenario);
    match (&args.reference, &args.out) {
        (Some(png), Some(out)) => track_reference(&scenario, &model, png, out),
        _ => stream(&args, &scenario, &model),
    }
}

/// The teach step's half on the controller side: detect and correspond once.
fn track_reference(scenario: &Scenario, model: &Model, png: &Path, out: &Path) {
    let image = read_grey_png(png).unwrap_or_else(|e| fatal("tracker", e));
    let view = ImageView::new(
        image.width_px as usize,
        image.height_px as usize,
        &image.pixels,
    )
    .unwrap_or_else(|e| fatal("tracker", format!("{}: {e}", png.display())));
    let config = &scenario.model.tracker;
    let capture_path = png.with_file_name(REFERENCE_CAPTURE_FILE);
    let started = if capture_path.is_file() {
        let capture: ReferenceCapture = load_toml(&capture_path).unwrap_or_else(|e| e.exit());
        let rough = model.rough_view(&capture.q_rad, &model.rough_b_t_o);
        Tracker::start_from_model(&view, config, &rough)
    } else if !config.explicit_correspondence.is_empty() {
        Tracker::start(&view, config, &vec![None; model.points.len()])
    } else {
        fatal(
            "tracker",
            format!(
                "{}: no {REFERENCE_CAPTURE_FILE} beside the image (the joint configuration it was taken at) and no model.tracker.explicit_correspondence: cannot match its features to the model",
                png.display()
            ),
        )
    };
    let features = started
        .and_then(|tracker| reference_features(tracker.features()))
        .unwrap_or_else(|e| fatal("tracker", format!("{}: {e}", png.display())));
    let reference = ReferenceFeatures {
        image: png
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        width_px: image.width_px,
        height_px: image.height_px,
        features,
    };
    reference.save(out).unwrap_or_else(|e| fatal("tracker", e));
    println!(
        "tracker: {} reference features written to {}",
        reference.features.len(),
        out.display()
    );
}

/// The frame loop.
fn stream(args: &Args, scenario: &Scenario, model: &Model) {
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("tracker", e) };
    if let Err(e) = install_shutdown_handler() {
        fail(&e);
    }
    let bus = Bus::open(&args.common.ns, "tracker").unwrap_or_else(|e| fail(&e));
    let frames = bus.subscriber::<ImageFrame>().unwrap_or_else(|e| fail(&e));
    let poses = bus
        .subscriber_with_buffer::<PoseEstimate>(1)
        .unwrap_or_else(|e| fail(&e));
    let out = bus.publisher::<Features>().unwrap_or_else(|e| fail(&e));
    let mut status = bus.status_reporter(0).unwrap_or_else(|e| fail(&e));
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!("tracker running on {}", frames.service());

    let mut tracker: Option<Tracker> = None;
    let mut b_t_o = model.rough_b_t_o;
    while !shutdown_requested() {
        let _ = status.tick();
        match frames.wait(SHUTDOWN_POLL) {
            Ok(true) => {}
            Ok(false) => continue,
            Err(e) => fail(&e),
        }
        if let Ok(Some(p)) = poses.latest().map(|p| p.filter(|p| p.valid != 0)) {
            b_t_o = p.b_t_o.to_isometry();
        }
        let _ = frames.listener().try_wait(|_| {});
        // Every frame in order: the buffer holds a few, none is skipped.
        while let Some(sample) = frames.receive().unwrap_or_else(|e| fail(&e)) {
            let woke = now_ns();
            let frame: &ImageFrame = sample.payload();
            let view = match ImageView::from_frame(frame) {
                Ok(v) => v,
                Err(e) => {
                    status.record_error(&e.to_string());
                    continue;
                }
            };
            let predictions = model.predict(&frame.q_at_exposure_rad, &b_t_o);
            let tracked = match &mut tracker {
                Some(t) => t.track(&view, &predictions),
                None => match Tracker::start_from_model(
                    &view,
                    &scenario.model.tracker,
                    &model.rough_view(&frame.q_at_exposure_rad, &b_t_o),
                ) {
                    Ok(t) => {
                        tracing::info!(
                            "correspondence found: {} of {} features",
                            t.features().iter().filter(|f| f.valid).count(),
                            predictions.len()
                        );
                        tracker.insert(t).features()
                    }
                    Err(e) => {
                        // Keep trying on the next frames; say why once a second.
                        status.record_error(&e.to_string());
                        if frame.header.seq % 30 == 1 {
                            tracing::warn!("no correspondence yet: {e}");
                        }
                        continue;
                    }
                },
            };
            let published = out.publish_with(frame.header.origin_ns, |f| {
                f.header.input_ns = woke;
                fill_features(tracked, f);
                f.frame_seq = frame.header.seq;
                f.q_at_exposure_rad = frame.q_at_exposure_rad;
                f.qd_at_exposure_rad_s = frame.qd_at_exposure_rad_s;
            });
            if let Err(e) = published {
                status.record_error(&e.to_string());
            }
            status.record_cycle(woke.saturating_sub(frame.header.origin_ns), now_ns() - woke);
        }
    }
    if let Some(t) = &tracker {
        tracing::info!(
            loss_events = t.loss_events(),
            "features went from valid to invalid {} times",
            t.loss_events()
        );
    }
    status.set_state(process_state::FINISHED);
    let _ = status.publish_now();
}

//! `observer`: the EKF pose observer (thesis ch. 4). Wakes on every
//! `{ns}/vision/features` message, takes the camera's self-motion between
//! exposures from the MODEL's kinematics and eTc at the measured joint
//! states the features carry, updates the 12-state filter and publishes
//! `{ns}/vision/pose` with the features' `origin_ns`.

use clap::Parser;
use common::bus::{Bus, SHUTDOWN_POLL, install_shutdown_handler, shutdown_requested};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::Scenario;
use common::msg::{Features, MAX_FEATURES, PoseEstimate, process_state};
use common::robot::ArmModel;
use common::timing::now_ns;
use nalgebra::{Isometry3, Vector6};
use observer::{Outcome, PoseObserver, mean_camera_twist};

/// Frame interval assumed before two exposures are known, s.
const FIRST_DT_S: f64 = 1.0 / 30.0;

/// EKF pose observer on the tracked features.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    let model = &scenario.model;
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("observer", e) };
    let e_t_c = model.e_t_c.to_isometry().unwrap_or_else(|e| fail(&e));
    let rough_b_t_o = model.object_pose.to_isometry().unwrap_or_else(|e| fail(&e));
    let mut ekf = PoseObserver::new(
        model.observer.clone(),
        model.dls,
        &model.object_points_m,
        model.camera,
    )
    .unwrap_or_else(|e| fail(&e));
    let arm = ArmModel::crs_a465();
    if let Err(e) = install_shutdown_handler() {
        fail(&e);
    }
    let bus = Bus::open(&args.common.ns, "observer").unwrap_or_else(|e| fail(&e));
    let features_in = bus.subscriber::<Features>().unwrap_or_else(|e| fail(&e));
    let pose_out = bus.publisher::<PoseEstimate>().unwrap_or_else(|e| fail(&e));
    let mut status = bus.status_reporter(0).unwrap_or_else(|e| fail(&e));
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!(
        points = model.object_points_m.len(),
        "observer running on {}",
        features_in.service()
    );

    let mut previous: Option<(u64, Isometry3<f64>)> = None;
    let mut last_outcome = Outcome::Waiting;
    while !shutdown_requested() {
        let _ = status.tick();
        match features_in.wait(SHUTDOWN_POLL) {
            Ok(true) => {}
            Ok(false) => continue,
            Err(e) => fail(&e),
        }
        let mut batch = Vec::new();
        if let Err(e) = features_in.drain(|f| batch.push(*f)) {
            fail(&e);
        }
        let received_ns = now_ns();
        for f in &batch {
            let woke = now_ns();
            let exposure_ns = f.header.origin_ns;
            let b_t_c = arm.camera_pose(&f.q_at_exposure_rad, &e_t_c);
            let (dt_s, twist) = match previous {
                Some((t_prev, b_t_c_prev)) if exposure_ns > t_prev => {
                    let dt = (exposure_ns - t_prev) as f64 * 1e-9;
                    (
                        dt,
                        mean_camera_twist(&b_t_c_prev, &b_t_c, dt).unwrap_or_else(Vector6::zeros),
                    )
                }
                _ => (FIRST_DT_S, Vector6::zeros()),
            };
            previous = Some((exposure_ns, b_t_c));
            let mut pixels = vec![None; model.object_points_m.len()];
            for item in f.items.iter().take((f.count as usize).min(MAX_FEATURES)) {
                let index = item.model_index as usize;
                if item.valid != 0 && index < pixels.len() {
                    pixels[index] = Some([item.u_px, item.v_px]);
                }
            }
            // A (re-)initialising PnP starts from the rough pose seen from
            // where the camera is now.
            ekf.set_prior(b_t_c.inverse() * rough_b_t_o);
            let report = match ekf.update(dt_s, twist, b_t_c.rotation.to_rotation_matrix(), &pixels)
            {
                Ok(r) => r,
                Err(e) => {
                    status.record_error(&e.to_string());
                    tracing::warn!("update skipped: {e}");
                    continue;
                }
            };
            if report.outcome != last_outcome && report.outcome != Outcome::Updated {
                tracing::info!(
                    features = report.features_used,
                    "filter {:?}",
                    report.outcome
                );
            }
            last_outcome = report.outcome;
            let published = pose_out.publish_with(exposure_ns, |p| {
                ekf.fill_pose_estimate(&b_t_c, p);
                p.header.input_ns = received_ns;
            });
            if let Err(e) = published {
                status.record_error(&e.to_string());
            }
            status.record_cycle(woke.saturating_sub(exposure_ns), now_ns() - woke);
        }
    }
    status.set_state(process_state::FINISHED);
    let _ = status.publish_now();
}

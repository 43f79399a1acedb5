//! Frame time of the renderer on the conrod scenario's start view (the
//! bird's-eye view of docs/DESIGN.md §6 (truth and model)): 300 frames each with the scenario's
//! settings, without noise, with a 0.8 px blur, and with the geometry of
//! config/conrod-cluttered.toml (obstacle solids, the conrod's body,
//! distractors, lighting drift); median and p99 ms/frame.
//! The close goal view of docs/DESIGN.md §6 (truth and model) (object 0.14 m ahead, large discs)
//! follows for comparison.
//!
//! `cargo bench -p sim --bench render`

use std::path::Path;
use std::process::ExitCode;

use common::config::{RenderConfig, Scenario};
use common::robot::ArmModel;
use common::timing::{Summary, now_ns};
use nalgebra::Point3;
use sim::render::{FrameInput, Renderer, Scene};

const FRAMES: usize = 300;
/// The goal configuration of docs/DESIGN.md §6 (truth and model) (object 0.14 m in front).
const GOAL_Q_RAD: [f64; 6] = [1.560, 0.851, -2.752, -0.035, -1.453, -0.140];

fn load(file: &str) -> Result<Scenario, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config")
        .join(file);
    Scenario::load(&path).map_err(|e| format!("config error: {e}"))
}

fn main() -> ExitCode {
    let loaded = load("conrod.toml").and_then(|s| {
        let cluttered = load("conrod-cluttered.toml")?;
        let truth = &cluttered.truth;
        let collision = truth
            .collision
            .as_ref()
            .unwrap_or(&cluttered.model.collision);
        let scene = Scene::from_collision(collision, &truth.render)?;
        Ok((s, truth.render.clone(), scene))
    });
    let (scenario, cluttered, scene) = match loaded {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let truth = &scenario.truth;
    let poses = truth.e_t_c.to_isometry().and_then(|e_t_c| {
        let b_t_o = truth.object_pose.to_isometry()?;
        Ok((e_t_c, b_t_o))
    });
    let (e_t_c, b_t_o) = match poses {
        Ok(p) => p,
        Err(e) => {
            eprintln!("bad pose in config/conrod.toml: {e}");
            return ExitCode::from(2);
        }
    };
    let arm = ArmModel::crs_a465();
    let views = [
        (
            "start view",
            arm.camera_pose(&scenario.robot.q_start_rad, &e_t_c),
        ),
        ("goal view", arm.camera_pose(&GOAL_Q_RAD, &e_t_c)),
    ];
    let points: Vec<Point3<f64>> = truth
        .object_points_m
        .iter()
        .map(|p| Point3::new(p[0], p[1], p[2]))
        .collect();
    let variants = [
        ("scenario settings", truth.render.clone(), Scene::default()),
        (
            "noise off",
            RenderConfig {
                noise_sigma_grey: 0.0,
                ..truth.render.clone()
            },
            Scene::default(),
        ),
        (
            "blur 0.8 px",
            RenderConfig {
                blur_sigma_px: 0.8,
                ..truth.render.clone()
            },
            Scene::default(),
        ),
        ("cluttered geometry", cluttered, scene),
    ];
    println!(
        "render: conrod, {}x{} px, {FRAMES} frames per line",
        truth.camera.width_px, truth.camera.height_px
    );
    for (view, b_t_c) in views {
        println!("{view}:");
        for (name, config, scene) in &variants {
            let mut renderer = match Renderer::with_scene(&truth.camera, config, scene.clone()) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("renderer: {e}");
                    return ExitCode::from(2);
                }
            };
            let mut out = vec![0u8; renderer.frame_len_px()];
            let mut samples = Vec::with_capacity(FRAMES);
            let mut visible = 0;
            for k in 0..FRAMES {
                let frame = FrameInput {
                    b_t_c: &b_t_c,
                    b_t_o: &b_t_o,
                    object_points_o: &points,
                    hidden: &[],
                    time_s: k as f64 / config.frame_rate_hz,
                };
                let start = now_ns();
                match renderer.render_frame(&frame, &mut out) {
                    Ok(stats) => visible = stats.visible_features,
                    Err(e) => {
                        eprintln!("render: {e}");
                        return ExitCode::FAILURE;
                    }
                }
                samples.push(now_ns() - start);
            }
            let s = Summary::of(&mut samples);
            println!(
                "  {name:<18} (noise {:.1}, blur {:.1} px): median {:.2} ms, p99 {:.2} ms, max {:.2} ms; {visible} features visible",
                config.noise_sigma_grey,
                config.blur_sigma_px,
                s.p50 as f64 * 1e-6,
                s.p99 as f64 * 1e-6,
                s.max as f64 * 1e-6,
            );
        }
    }
    ExitCode::SUCCESS
}

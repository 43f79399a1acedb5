//! The teach step (thesis 1, 6.9: teach-by-showing): commands that leave the
//! reference image and its tracked features in the run directory.

use std::path::Path;
use std::time::{Duration, Instant};

use common::bus::shutdown_requested;
use common::msg::Joints;
use common::reference::{
    REFERENCE_CAPTURE_FILE, REFERENCE_FEATURES_FILE, REFERENCE_IMAGE_FILE, ReferenceCapture,
};

use crate::pipeline::{RunContext, TeachStep, executable, expand_args};
use crate::supervise::{spawn_logged, tail};

/// A reference image the user supplies instead of rendering one.
pub struct UserReference<'a> {
    pub image: &'a Path,
    /// Joint configuration the image was taken at, if known (lets the tracker
    /// find the correspondence from the model's rough pose).
    pub capture_q_rad: Option<Joints>,
}

/// Runs the teach steps in order; each must exit 0 within `timeout`.
pub fn run_teach(
    steps: &[TeachStep],
    ctx: &RunContext,
    bin_dir: &Path,
    timeout: Duration,
    user: Option<&UserReference>,
) -> Result<(), String> {
    if steps.is_empty() {
        return Err("the pipeline has no [[teach]] steps".into());
    }
    if let Some(user) = user {
        let target = ctx.run_dir.join(REFERENCE_IMAGE_FILE);
        std::fs::copy(user.image, &target).map_err(|e| {
            format!(
                "--reference {}: cannot copy it into the run directory: {e}",
                user.image.display()
            )
        })?;
        if let Some(q) = user.capture_q_rad {
            let text =
                toml::to_string(&ReferenceCapture { q_rad: q }).map_err(|e| e.to_string())?;
            std::fs::write(ctx.run_dir.join(REFERENCE_CAPTURE_FILE), text)
                .map_err(|e| format!("cannot write {REFERENCE_CAPTURE_FILE}: {e}"))?;
        }
    }
    for step in steps {
        if step.renders_reference && user.is_some() {
            println!("teach: {} skipped (reference image supplied)", step.name);
            continue;
        }
        let log = ctx.run_dir.join(format!("teach-{}.log", step.name));
        let mut child = spawn_logged(
            &step.name,
            &executable(&step.binary, bin_dir),
            &expand_args(&step.args, &step.name, ctx),
            &log,
            ctx,
        )?;
        let start = Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
                break status;
            }
            if shutdown_requested() || start.elapsed() > timeout {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!(
                    "teach step `{}` {}",
                    step.name,
                    if shutdown_requested() {
                        "interrupted"
                    } else {
                        "timed out"
                    }
                ));
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        if !status.success() {
            let lines = tail(&log, 6).join("\n  | ");
            return Err(format!(
                "teach step `{}` failed ({status}):\n  | {lines}",
                step.name
            ));
        }
        println!("teach: {} done", step.name);
    }
    for file in [REFERENCE_IMAGE_FILE, REFERENCE_FEATURES_FILE] {
        if !ctx.run_dir.join(file).is_file() {
            return Err(format!(
                "the teach step did not leave {file} in {}",
                ctx.run_dir.display()
            ));
        }
    }
    Ok(())
}

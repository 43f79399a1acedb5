//! `object_velocity`: the observer's estimated object twist
//! (`vision/pose`, valid estimates) against the true twist (finite
//! differences of `sim/truth` bTo, `common::record::motion_truth`), drawn
//! only for a record whose true object moved.

use common::record::motion_truth::{SETTLE_WINDOW_S, TruthTwist};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::data::RunData;
use crate::draw::{Dashed, DrawResult, GREY, Line, Panel, color, draw_panel, font};

/// The figure: `(file stem, title, width, height)`, as in [`crate::PLOTS`].
pub const OBJECT_VELOCITY_PLOT: (&str, &str, u32, u32) = (
    "object_velocity",
    "Object velocity: EKF estimate vs truth",
    1400,
    1000,
);

/// Shown units per base unit: m/s -> mm/s, rad/s -> deg/s.
const MM_PER_M: f64 = 1e3;
const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;

/// A best-fit lag for the title, s.
fn lag(lag_s: Option<f64>) -> String {
    lag_s.map_or_else(|| "-".to_string(), |l| format!("{l:.2} s"))
}

/// True if the figure applies: the true object pose changed.
pub fn applies(run: &RunData) -> bool {
    run.object_motion.moved()
}

/// The true twist component `k` (0..6) as a step line `(t s, value x
/// scale)`: runs of equal values become one flat segment.
fn truth_steps(run: &RunData, twists: &[TruthTwist], k: usize, scale: f64) -> Vec<(f64, f64)> {
    let mut runs: Vec<(f64, f64, f64)> = Vec::new();
    for t in twists {
        let (x0, x1, y) = (run.t(t.from_ns), run.t(t.to_ns), t.twist[k] * scale);
        match runs.last_mut() {
            Some(last) if (last.2 - y).abs() <= 1e-9 * (1.0 + y.abs()) => last.1 = x1,
            _ => runs.push((x0, x1, y)),
        }
    }
    runs.into_iter()
        .flat_map(|(x0, x1, y)| [(x0, y), (x1, y)])
        .collect()
}

/// Two panels (linear in mm/s, angular in deg/s): estimate solid, truth
/// dashed, one colour per axis, the motion intervals shaded; the error
/// figures of the summary (RMS, max, best-fit lags) in the title.
pub fn object_velocity<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let motion = &run.object_motion;
    let title = match motion.velocity_error(&run.record) {
        Some(e) => format!(
            "Object twist (base frame): EKF estimate (solid) vs truth (dashed). While moving + \
             {SETTLE_WINDOW_S} s: |dv| RMS {:.2} max {:.2} mm/s, lag {}; |dw| RMS {:.2} max {:.2} \
             deg/s, lag {}",
            e.linear_rms_m_s * MM_PER_M,
            e.linear_max_m_s * MM_PER_M,
            lag(e.linear_lag_s),
            e.angular_rms_rad_s * DEG_PER_RAD,
            e.angular_max_rad_s * DEG_PER_RAD,
            lag(e.angular_lag_s),
        ),
        None => "Object twist (base frame): EKF estimate (solid) vs truth (dashed); \
                 no valid estimate while moving"
            .to_string(),
    };
    let root = root.titled(&title, font(17))?;
    let bands: Vec<(f64, f64)> = motion
        .moving
        .iter()
        .map(|&(a, b)| (run.t(a), run.t(b)))
        .collect();
    let estimates: Vec<(f64, [f64; 6])> = run
        .record
        .poses()
        .filter(|(_, p)| p.valid != 0)
        .map(|(ns, p)| (run.t(ns), p.object_twist_base))
        .collect();
    let rows = [
        (
            "v",
            "linear velocity of the object origin",
            "mm/s",
            MM_PER_M,
        ),
        ("w", "angular velocity", "deg/s", DEG_PER_RAD),
    ];
    for (row, (area, (sym, what, unit, scale))) in
        root.split_evenly((2, 1)).iter().zip(rows).enumerate()
    {
        let mut lines = Vec::new();
        let mut dashed = Vec::new();
        for a in 0..3 {
            let k = row * 3 + a;
            let axis = ["x", "y", "z"][a];
            let pts = estimates.iter().map(|(t, x)| (*t, x[k] * scale)).collect();
            lines.push(Line::new(format!("{sym}{axis} estimate"), color(a), pts));
            dashed.push(Dashed {
                label: format!("{sym}{axis} truth"),
                color: color(a),
                pts: truth_steps(run, &motion.twists, k, scale),
                markers: Vec::new(),
            });
        }
        draw_panel(
            area,
            &Panel {
                title: format!("object {what} (base frame)"),
                x_desc: "t [s]".into(),
                y_desc: format!("{sym} [{unit}]"),
                lines,
                dashed,
                x_range: Some(run.time_range()),
                x_bands: bands.clone(),
                x_band_color: Some(GREY),
                x_band_label: "object moving (truth)".into(),
                ..Default::default()
            },
        )?;
    }
    Ok(())
}

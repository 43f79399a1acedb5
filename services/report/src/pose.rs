//! The observer's pose estimate against the truth, and its object velocity.

use common::msg::{Header, Pose};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::data::RunData;
use crate::draw::{DrawResult, Line, Panel, Shade, color, draw_panel, font};

const NAMES: [&str; 6] = ["x", "y", "z", "rz (yaw)", "ry (pitch)", "rx (roll)"];
const UNITS: [&str; 6] = ["m", "m", "m", "rad", "rad", "rad"];

/// Component `k` (0..3 xyz, 3..6 zyx) of a pose.
fn comp(p: &Pose, k: usize) -> f64 {
    if k < 3 { p.xyz_m[k] } else { p.zyx_rad[k - 3] }
}

/// cTo estimate (valid ones) with a 3-sigma band, true cTo, object velocity.
pub fn pose_estimate<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let root = root.titled(
        "Observer estimate of cTo vs truth inv(bTc) bTo, band: +/- 3 sigma (EKF covariance)",
        font(20),
    )?;
    let est: Vec<(f64, &common::msg::PoseEstimate)> = run
        .record
        .poses()
        .filter(|(_, p)| p.valid != 0)
        .map(|(ns, p)| (run.t(ns), p))
        .collect();
    let truth: Vec<(f64, Pose)> = run
        .record
        .sim_truth()
        .map(|(ns, s)| {
            let c_t_o = s.b_t_c.to_isometry().inverse() * s.b_t_o.to_isometry();
            (run.t(ns), Pose::from_isometry(&c_t_o))
        })
        .collect();
    let areas = root.split_evenly((2, 4));
    for k in 0..6 {
        let area = &areas[(k / 3) * 4 + k % 3];
        let mut line_est: Vec<(f64, f64)> =
            est.iter().map(|(t, p)| (*t, comp(&p.c_t_o, k))).collect();
        let mut line_true: Vec<(f64, f64)> = truth.iter().map(|(t, p)| (*t, comp(p, k))).collect();
        if k >= 3 {
            unwrap(&mut line_est);
            unwrap(&mut line_true);
        }
        let mut shades = Vec::new();
        for (i, ((t, p), (_, v))) in est.iter().zip(&line_est).enumerate() {
            let var = p.covariance[k * 12 + k];
            let v = *v;
            if !(var.is_finite() && var >= 0.0 && v.is_finite()) {
                continue;
            }
            let s3 = 3.0 * var.sqrt();
            let t1 = est.get(i + 1).map(|n| n.0).unwrap_or(t + 0.03).min(t + 0.5);
            shades.push(Shade {
                x: (*t, t1),
                y: (v - s3, v + s3),
            });
        }
        // Bands that dwarf the motion (uninitialised filter) hide it: cap
        // the band half-height at the data span.
        let span = crate::draw::range_of(line_true.iter().chain(&line_est).map(|p| p.1), 0.0)
            .map(|r| (r.end - r.start).max(1e-3))
            .unwrap_or(1.0);
        for s in &mut shades {
            let mid = (s.y.0 + s.y.1) * 0.5;
            let half = ((s.y.1 - s.y.0) * 0.5).min(span);
            s.y = (mid - half, mid + half);
        }
        draw_panel(
            area,
            &Panel {
                title: format!("cTo {}", NAMES[k]),
                x_desc: "t [s]".into(),
                y_desc: format!("{} [{}]", NAMES[k], UNITS[k]),
                lines: vec![
                    Line::new("truth", color(3), line_true),
                    Line::new("estimate", color(0), line_est),
                ],
                shades,
                shade_label: "3 sigma".into(),
                x_range: Some(run.time_range()),
                ..Default::default()
            },
        )?;
    }
    for (row, (what, unit)) in [("v", "m/s"), ("w", "rad/s")].iter().enumerate() {
        let lines = (0..3)
            .map(|a| {
                let pts = est
                    .iter()
                    .map(|(t, p)| (*t, p.object_twist_base[row * 3 + a]))
                    .collect();
                Line::new(format!("{what}{}", ["x", "y", "z"][a]), color(a), pts)
            })
            .collect();
        draw_panel(
            &areas[row * 4 + 3],
            &Panel {
                title: format!("object {what} estimate (base frame)"),
                x_desc: "t [s]".into(),
                y_desc: format!("{what} [{unit}]"),
                lines,
                x_range: Some(run.time_range()),
                ..Default::default()
            },
        )?;
    }
    Ok(())
}

/// Removes 2 pi jumps between consecutive angles.
fn unwrap(pts: &mut [(f64, f64)]) {
    use std::f64::consts::{PI, TAU};
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for p in pts.iter_mut() {
        let raw = p.1;
        if let Some(q) = prev {
            let d = raw - q;
            if d > PI {
                offset -= TAU;
            } else if d < -PI {
                offset += TAU;
            }
        }
        prev = Some(raw);
        p.1 = raw + offset;
    }
}

/// `stamp - origin` in ms, when the origin is set and not after the stamp.
pub fn age_ms(h: &Header) -> Option<f64> {
    (h.origin_ns != 0 && h.stamp_ns >= h.origin_ns)
        .then(|| (h.stamp_ns - h.origin_ns) as f64 * 1e-6)
}

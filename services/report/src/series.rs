//! Time plots: joints with limits, the DCC box and the planned paths,
//! velocities with limits, image error and true clearance.

use common::msg::active_constraint::DCC_BOX;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::data::{RunData, per_joint};
use crate::draw::{
    BAND_COLOR, Dashed, DrawResult, Line, PLANNED_COLOR, Panel, Shade, color, draw_panel, font,
};

const T_DESC: &str = "t [s]";

/// DCC box bounds of joint `j` while the controller reported `DCC_BOX`
/// active, each held until the next status.
fn dcc_shades(run: &RunData, j: usize) -> Vec<Shade> {
    let st: Vec<(f64, &common::msg::ControlStatus)> = run
        .record
        .control_status()
        .map(|(ns, c)| (run.t(ns), c))
        .collect();
    let mut out = Vec::new();
    for (k, (t, c)) in st.iter().enumerate() {
        let (lo, hi) = (c.box_min_rad[j], c.box_max_rad[j]);
        if c.active_flags & DCC_BOX == 0 || !lo.is_finite() || !hi.is_finite() {
            continue;
        }
        let t1 = st.get(k + 1).map(|n| n.0).unwrap_or(t + 0.1).min(t + 1.0);
        out.push(Shade {
            x: (*t, t1),
            y: (lo, hi),
        });
    }
    out
}

/// Joint `j` of every planned path: the dashed trajectory with its waypoints
/// and, for a certified plan, the goal box edges from the path's end until
/// the next plan (or the end of the run), in the DCC box colour since the
/// DCC box then keeps the servoing inside it. Also the motions' intervals.
fn planned_overlays(run: &RunData, j: usize) -> (Vec<Dashed>, Vec<(f64, f64)>) {
    let mut dashed = Vec::new();
    let mut bands = Vec::new();
    let run_end = run.time_range().end;
    let mut labelled_box = false;
    for (k, m) in run.planned.iter().enumerate() {
        let (t0, t1) = (m.t_start_s, m.t_end_s());
        bands.push((t0, t1));
        dashed.push(Dashed {
            label: if k == 0 {
                "planned path".into()
            } else {
                String::new()
            },
            color: PLANNED_COLOR,
            pts: m.trajectory.iter().map(|(t, q)| (*t, q[j])).collect(),
            markers: m.waypoints.iter().map(|(t, q)| (*t, q[j])).collect(),
        });
        let (lo, hi) = (m.path.box_min_rad[j], m.path.box_max_rad[j]);
        if m.path.box_certified == 0 || !lo.is_finite() || !hi.is_finite() {
            continue;
        }
        let until = run
            .planned
            .get(k + 1)
            .map(|n| n.t_start_s)
            .unwrap_or(run_end)
            .max(t1);
        for (i, y) in [lo, hi].into_iter().enumerate() {
            let label = if !labelled_box && i == 0 {
                labelled_box = true;
                "certified goal box".to_string()
            } else {
                String::new()
            };
            dashed.push(Dashed {
                label,
                color: BAND_COLOR,
                pts: vec![(t1, y), (until, y)],
                markers: Vec::new(),
            });
        }
    }
    (dashed, bands)
}

/// Joint positions (and the server's reference) with the joint limits and
/// the planned paths the controller followed.
pub fn joints<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunData) -> DrawResult<DB> {
    let root = root.titled("Joint positions", font(22))?;
    let q = per_joint(run, run.record.joint_states(), |s| s.q_rad);
    let q_ref = per_joint(run, run.record.joint_states(), |s| s.q_ref_rad);
    for (j, area) in root.split_evenly((3, 2)).iter().enumerate() {
        let mut limits = Vec::new();
        if let Some(s) = &run.scenario {
            limits.push((s.robot.q_min_rad[j], "limits".to_string()));
            limits.push((s.robot.q_max_rad[j], "limits".to_string()));
        }
        let (dashed, x_bands) = planned_overlays(run, j);
        let panel = Panel {
            title: format!("q{}", j + 1),
            x_desc: T_DESC.into(),
            y_desc: format!("q{} [rad]", j + 1),
            lines: vec![
                Line::new("q_ref (server)", color(1), q_ref[j].clone()),
                Line::new("q", color(0), q[j].clone()),
            ],
            limits,
            shades: dcc_shades(run, j),
            shade_label: "DCC box (active)".into(),
            x_range: Some(run.time_range()),
            dashed,
            x_bands,
            x_band_color: Some(PLANNED_COLOR),
            x_band_label: "planned motion".into(),
        };
        draw_panel(area, &panel)?;
    }
    Ok(())
}

/// Joint velocities with the scaled velocity limits.
pub fn velocities<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let root = root.titled("Joint velocities", font(22))?;
    let qd = per_joint(run, run.record.joint_states(), |s| s.qd_rad_s);
    let limit = run.scenario.as_ref().map(|s| s.robot.scaled_qd_max_rad_s());
    for (j, area) in root.split_evenly((3, 2)).iter().enumerate() {
        let limits = limit
            .map(|l| {
                vec![
                    (l[j], "+/- qd_max x scale".to_string()),
                    (-l[j], String::new()),
                ]
            })
            .unwrap_or_default();
        let panel = Panel {
            title: format!("qd{}", j + 1),
            x_desc: T_DESC.into(),
            y_desc: format!("qd{} [rad/s]", j + 1),
            lines: vec![Line::new("qd", color(0), qd[j].clone())],
            limits,
            x_range: Some(run.time_range()),
            ..Default::default()
        };
        draw_panel(area, &panel)?;
    }
    Ok(())
}

/// Controller RMS pixel error and the true robot-obstacle clearance.
pub fn error_clearance<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let areas = root.split_evenly((2, 1));
    let rms: Vec<(f64, f64)> = run
        .record
        .control_status()
        .map(|(ns, c)| (run.t(ns), c.rms_px))
        .collect();
    draw_panel(
        &areas[0],
        &Panel {
            title: "Image feature error (control/status)".into(),
            x_desc: T_DESC.into(),
            y_desc: "RMS error [px]".into(),
            lines: vec![Line::new("rms_px", color(0), rms)],
            x_range: Some(run.time_range()),
            ..Default::default()
        },
    )?;
    let clearance: Vec<(f64, f64)> = run
        .record
        .sim_truth()
        .map(|(ns, s)| (run.t(ns), s.clearance_m))
        .collect();
    let mut limits = vec![(0.0, "contact (0 m)".to_string())];
    if let Some(s) = &run.scenario {
        limits.push((s.model.collision.safety_margin_m, String::new()));
    }
    draw_panel(
        &areas[1],
        &Panel {
            title: "True clearance robot-obstacles (sim/truth); red: 0 and safety margin".into(),
            x_desc: T_DESC.into(),
            y_desc: "clearance [m]".into(),
            lines: vec![Line::new("clearance_m", color(2), clearance)],
            limits,
            x_range: Some(run.time_range()),
            ..Default::default()
        },
    )
}

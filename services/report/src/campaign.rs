//! The campaign plot (`report --campaign DIR`): the empirical CDF of the
//! converged runs' times against their time-optimal bounds, and the outcome
//! counts. A comparison campaign's directory (`campaign.json` with
//! `controllers`, `./run.sh campaign --controllers`) gets the comparison
//! plot of [`crate::campaign_compare`] instead.

use std::path::{Path, PathBuf};

use common::campaign::compare::COMPARISON_PLOT;
use common::campaign::{CAMPAIGN_FILE, Campaign, Comparison};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::data::cdf;

/// `cdf` drawn as a staircase from 0: each run is a step.
pub(crate) fn steps(samples: Vec<f64>) -> Vec<(f64, f64)> {
    let c = cdf(samples);
    let mut out = Vec::with_capacity(2 * c.len() + 1);
    let mut below = 0.0;
    for (x, y) in c {
        if out.is_empty() {
            out.push((x, 0.0));
        }
        out.push((x, below));
        out.push((x, y));
        below = y;
    }
    out
}
use crate::draw::{DrawResult, GREY, Line, Panel, color, draw_panel, font, register_font};

/// File stem of the campaign plot.
pub const CAMPAIGN_PLOT: &str = "campaign";

/// Reads `dir/campaign.json` and writes `campaign.png` and `.svg` there, or
/// `comparison.png` and `.svg` for a comparison of controllers.
pub fn report_campaign_dir(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let path = dir.join(CAMPAIGN_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    register_font();
    if value.get("controllers").is_some() {
        let comparison: Comparison =
            serde_json::from_value(value).map_err(|e| format!("{}: {e}", path.display()))?;
        return crate::render!(
            dir,
            COMPARISON_PLOT,
            (1200, 500),
            crate::campaign_compare::draw_comparison,
            &comparison
        );
    }
    let campaign: Campaign =
        serde_json::from_value(value).map_err(|e| format!("{}: {e}", path.display()))?;
    crate::render!(dir, CAMPAIGN_PLOT, (1200, 500), draw_campaign, &campaign)
}

fn draw_campaign<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Campaign,
) -> DrawResult<DB> {
    let title = format!(
        "Campaign {} x {} ({}, seed {})",
        c.scenario, c.totals.runs, c.perturbation, c.seed
    );
    let root = root.titled(&title, font(20))?;
    let (left, right) = root.split_horizontally(720);
    let times: Vec<f64> = c.runs.iter().filter_map(|r| r.time_to_converge_s).collect();
    let bounds: Vec<f64> = c
        .runs
        .iter()
        .filter(|r| r.time_to_converge_s.is_some())
        .filter_map(|r| r.time_optimal_bound_s)
        .collect();
    draw_panel(
        &left,
        &Panel {
            title: format!("time to converge ({} converged runs)", times.len()),
            x_desc: "[s]".into(),
            y_desc: "fraction of converged runs <= x".into(),
            lines: vec![
                Line::new("time to converge", color(0), steps(times)),
                Line::new("time-optimal bound", GREY, steps(bounds)),
            ],
            ..Default::default()
        },
    )?;
    outcome_bars(&right, c)
}

fn outcome_bars<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Campaign) -> DrawResult<DB> {
    let t = &c.totals;
    let bars = [
        ("converged", t.converged, color(2)),
        (
            "stopped",
            t.stopped_with_reason - t.teach_failures,
            color(1),
        ),
        ("teach failed", t.teach_failures, color(4)),
        ("failed", t.failed, color(3)),
        ("collisions", t.collisions, color(3)),
        ("limit viol.", t.limit_violations, color(3)),
    ];
    let top = bars.iter().map(|b| b.1).max().unwrap_or(0).max(1) as f64 * 1.25;
    let mut chart = ChartBuilder::on(area)
        .caption("outcomes", font(16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..bars.len() as f64, 0.0..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("runs")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    for (i, (name, n, col)) in bars.iter().enumerate() {
        let x = i as f64;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x + 0.15, 0.0), (x + 0.85, *n as f64)],
            col.filled(),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            format!("{n}"),
            (x + 0.42, *n as f64 + top * 0.02),
            font(14),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            name.to_string(),
            (x + 0.08, *n as f64 + top * 0.09),
            font(12),
        )))?;
    }
    Ok(())
}

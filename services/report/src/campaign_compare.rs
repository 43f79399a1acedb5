//! The comparison plot (`report --campaign DIR` on the directory of
//! `./run.sh campaign --controllers ...`): per controller, the empirical CDF
//! of the times to converge as a fraction of ALL its runs (so each staircase
//! ends at the controller's success rate), and the success rates as bars.

use plotters::coord::Shift;
use plotters::prelude::*;

use common::campaign::{Comparison, ControllerRow};

use crate::campaign::steps;
use crate::draw::{DrawResult, Line, Panel, color, draw_panel, font};

/// The staircase of `row`'s converged times, scaled to its success rate and
/// carried on to `x_end` (so that every controller spans the axis).
fn scaled_steps(c: &Comparison, row: &ControllerRow, x_end: f64) -> Vec<(f64, f64)> {
    let times: Vec<f64> = c
        .runs
        .iter()
        .filter(|r| r.controller == row.controller && r.run.converged)
        .filter_map(|r| r.run.time_to_converge_s)
        .collect();
    let rate = row.success_rate.unwrap_or(0.0);
    let mut pts: Vec<(f64, f64)> = steps(times)
        .into_iter()
        .map(|(x, y)| (x, y * rate))
        .collect();
    if let Some(&(x, y)) = pts.last()
        && x < x_end
    {
        pts.push((x_end, y));
    }
    pts
}

/// Draws the comparison on `root`.
pub fn draw_comparison<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Comparison,
) -> DrawResult<DB> {
    let title = format!(
        "Controller comparison {} x {} worlds ({}, seed {})",
        c.scenario, c.worlds, c.perturbation, c.seed
    );
    let root = root.titled(&title, font(20))?;
    let (left, right) = root.split_horizontally(720);
    let x_end = c
        .runs
        .iter()
        .filter_map(|r| r.run.time_to_converge_s)
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max);
    let lines = c
        .comparison
        .iter()
        .enumerate()
        .map(|(k, row)| {
            Line::new(
                format!("{} ({}/{})", row.controller, row.converged, row.runs),
                color(k),
                scaled_steps(c, row, x_end),
            )
        })
        .collect();
    draw_panel(
        &left,
        &Panel {
            title: "time to converge".into(),
            x_desc: "[s]".into(),
            y_desc: "fraction of the controller's runs converged by x".into(),
            lines,
            limits: vec![(1.0, "every run".into())],
            ..Default::default()
        },
    )?;
    success_bars(&right, &c.comparison)
}

fn success_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rows: &[ControllerRow],
) -> DrawResult<DB> {
    let top = 125.0;
    let mut chart = ChartBuilder::on(area)
        .caption("success rate (converged / runs)", font(16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..rows.len().max(1) as f64, 0.0..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("%")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    for (i, row) in rows.iter().enumerate() {
        let x = i as f64;
        let pct = row.success_rate.map_or(0.0, |s| s * 100.0);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x + 0.15, 0.0), (x + 0.85, pct)],
            color(i).filled(),
        )))?;
        let label = match row.success_rate {
            Some(_) => format!("{pct:.0} % ({}/{})", row.converged, row.runs),
            None => "no runs".to_string(),
        };
        chart.draw_series(std::iter::once(Text::new(
            label,
            (x + 0.15, pct + top * 0.02),
            font(13),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            row.controller.clone(),
            (x + 0.15, pct + top * 0.08),
            font(14),
        )))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::campaign::compare::{ComparedRun, Controller, controller_rows};
    use common::campaign::{CampaignRun, Outcome, Perturbation, totals};

    fn run(controller: &str, index: usize, time_s: Option<f64>) -> ComparedRun {
        ComparedRun {
            controller: controller.into(),
            run: CampaignRun {
                index,
                seed: index as u64,
                perturbation: Perturbation::NONE,
                run_dir: format!("{controller}/run-{index:02}"),
                exit_code: Some(0),
                outcome: if time_s.is_some() {
                    Outcome::Converged
                } else {
                    Outcome::Stopped
                },
                converged: time_s.is_some(),
                reason: String::new(),
                time_to_converge_s: time_s,
                final_rms_px: None,
                min_true_clearance_m: None,
                collision: false,
                limits_respected: true,
                fov_exits: 0,
                time_optimal_bound_s: None,
                convergence_ratio: None,
                commands_rejected: 0,
                pipeline_latency_p99_ms: None,
                faults: None,
                process_restarts: 0,
            },
            joint_path_length_rad: None,
            camera_path_length_m: None,
            max_joint_limit_ratio: None,
            max_velocity_limit_ratio: None,
        }
    }

    #[test]
    fn each_staircase_ends_at_the_success_rate_and_spans_the_axis() {
        let controllers: Vec<Controller> = ["mpc", "ibvs"]
            .map(|n| Controller {
                name: n.into(),
                binary: n.into(),
            })
            .to_vec();
        let runs = vec![
            run("mpc", 1, Some(5.0)),
            run("ibvs", 1, None),
            run("mpc", 2, Some(9.0)),
            run("ibvs", 2, Some(7.0)),
        ];
        let plain: Vec<_> = runs.iter().map(|r| r.run.clone()).collect();
        let c = Comparison {
            scenario: "conrod".into(),
            perturbation: "none".into(),
            seed: 1,
            run_options: Vec::new(),
            faults: "none".into(),
            comparison: controller_rows(&controllers, &runs),
            controllers,
            worlds: 2,
            interrupted: false,
            totals: totals(&plain),
            runs,
        };
        let mpc = scaled_steps(&c, &c.comparison[0], 9.0);
        assert_eq!(mpc.last(), Some(&(9.0, 1.0)), "{mpc:?}");
        let ibvs = scaled_steps(&c, &c.comparison[1], 9.0);
        assert_eq!(ibvs.first(), Some(&(7.0, 0.0)), "{ibvs:?}");
        assert_eq!(ibvs.last(), Some(&(9.0, 0.5)), "{ibvs:?}");
        let dir = std::env::temp_dir().join(format!("cavs-report-compare-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        crate::draw::register_font();
        let files =
            crate::render!(&dir, "comparison", (1200, 500), draw_comparison, &c).expect("drawn");
        assert!(files.iter().all(|f| f.is_file()), "{files:?}");
    }
}

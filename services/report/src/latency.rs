//! Latency distributions: exposure to joint command, per-hop ages and the
//! joint loop's wake-up lateness, as empirical CDFs.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::data::{RunData, cdf};
use crate::draw::{DrawResult, Line, Panel, color, draw_panel, font};
use crate::pose::age_ms;

fn percentile(sorted: &[(f64, f64)], q: f64) -> Option<f64> {
    sorted.iter().find(|p| p.1 >= q).map(|p| p.0)
}

fn title(name: &str, unit: &str, c: &[(f64, f64)]) -> String {
    match (percentile(c, 0.5), percentile(c, 0.99), c.last()) {
        (Some(a), Some(b), Some(m)) => format!(
            "{name}: n={} p50={a:.2} p99={b:.2} max={:.2} {unit}",
            c.len(),
            m.0
        ),
        _ => format!("{name}: no samples"),
    }
}

pub fn latency<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunData) -> DrawResult<DB> {
    let root = root.titled("Latency (empirical CDFs)", font(22))?;
    let rec = &run.record;
    let stages = common::record::stage_samples(rec);
    let ms = |v: &[u64]| v.iter().map(|&ns| ns as f64 * 1e-6).collect::<Vec<f64>>();
    let sets: [(&str, &str, Vec<f64>); 5] = [
        (
            "exposure -> joint command",
            "ms",
            rec.joint_commands()
                .filter_map(|(_, c)| age_ms(&c.header))
                .collect(),
        ),
        (
            "features age",
            "ms",
            rec.features()
                .filter_map(|(_, f)| age_ms(&f.header))
                .collect(),
        ),
        (
            "pose age",
            "ms",
            rec.poses().filter_map(|(_, p)| age_ms(&p.header)).collect(),
        ),
        (
            "joint loop lateness",
            "us",
            rec.joint_states()
                .map(|(_, s)| s.loop_lateness_ns as f64 * 1e-3)
                .collect(),
        ),
        (
            "pipeline: image sent -> command sent",
            "ms",
            ms(&stages.pipeline),
        ),
    ];
    let areas = root.split_evenly((3, 2));
    for (i, (area, (name, unit, samples))) in areas.iter().zip(sets).enumerate() {
        let c = cdf(samples);
        draw_panel(
            area,
            &Panel {
                title: title(name, unit, &c),
                x_desc: format!("[{unit}]"),
                y_desc: "fraction <= x".into(),
                lines: vec![Line::new("", color(i), c)],
                ..Default::default()
            },
        )?;
    }
    // The pipeline's stages (without the simulated rendering), one CDF each.
    let lines = stages
        .named()
        .iter()
        .filter(|(name, _)| !matches!(*name, "render" | "pipeline (image -> command)"))
        .enumerate()
        .map(|(i, (name, v))| {
            let c = cdf(ms(v));
            let p50 = percentile(&c, 0.5).unwrap_or(f64::NAN);
            Line::new(format!("{name} (p50 {p50:.2})"), color(i), c)
        })
        .collect();
    if let Some(area) = areas.get(5) {
        draw_panel(
            area,
            &Panel {
                title: "stages of the pipeline".into(),
                x_desc: "[ms]".into(),
                y_desc: "fraction <= x".into(),
                lines,
                ..Default::default()
            },
        )?;
    }
    Ok(())
}

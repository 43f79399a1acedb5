//! Closed-loop goal configurations against their bounds (thesis Figs.
//! 6.11-6.13): one panel per joint pair, every sampled goal as a point (a
//! cross when it lies outside the linear bounds), the linear bounds dashed
//! and the nonlinear bounds solid. Plain data in.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::draw::{BAND_COLOR, DrawResult, GREY, LIMIT_COLOR, color, font, register_font};

/// Goals and the two boxes, rad.
pub struct JointBounds {
    pub goals_rad: Vec<[f64; 6]>,
    pub linear_rad: ([f64; 6], [f64; 6]),
    pub nonlinear_rad: ([f64; 6], [f64; 6]),
}

/// Writes `dir/stem.png` and `.svg`: joints (1, 2), (3, 4), (5, 6).
pub fn write_joint_bounds(
    dir: &Path,
    stem: &str,
    title: &str,
    data: &JointBounds,
) -> Result<Vec<PathBuf>, String> {
    if data.goals_rad.is_empty() {
        return Err(format!("{stem}: no goal configurations to draw"));
    }
    register_font();
    crate::render!(dir, stem, (1500, 520), draw, title, data)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    data: &JointBounds,
) -> DrawResult<DB> {
    let root = root.titled(title, font(20))?;
    for (k, area) in root.split_evenly((1, 3)).iter().enumerate() {
        draw_pair(area, data, 2 * k, 2 * k + 1)?;
    }
    Ok(())
}

fn span(data: &JointBounds, j: usize) -> (f64, f64) {
    let values = data
        .goals_rad
        .iter()
        .map(|q| q[j])
        .chain([data.linear_rad.0[j], data.linear_rad.1[j]])
        .chain([data.nonlinear_rad.0[j], data.nonlinear_rad.1[j]])
        .filter(|v| v.is_finite());
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let pad = 0.08 * (hi - lo).max(1e-3);
    (lo - pad, hi + pad)
}

fn rectangle(lo: &[f64; 6], hi: &[f64; 6], a: usize, b: usize) -> Vec<(f64, f64)> {
    vec![
        (lo[a], lo[b]),
        (hi[a], lo[b]),
        (hi[a], hi[b]),
        (lo[a], hi[b]),
        (lo[a], lo[b]),
    ]
}

fn draw_pair<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    data: &JointBounds,
    a: usize,
    b: usize,
) -> DrawResult<DB> {
    let (x, y) = (span(data, a), span(data, b));
    let mut chart = ChartBuilder::on(area)
        .caption(format!("q{} - q{}", a + 1, b + 1), font(15))
        .margin(10)
        .x_label_area_size(32)
        .y_label_area_size(48)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc(format!("q{} [rad]", a + 1))
        .y_desc(format!("q{} [rad]", b + 1))
        .label_style(font(11))
        .draw()?;
    let (nl_lo, nl_hi) = &data.nonlinear_rad;
    chart
        .draw_series(std::iter::once(PathElement::new(
            rectangle(nl_lo, nl_hi, a, b),
            BAND_COLOR.stroke_width(2),
        )))?
        .label("nonlinear bounds")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BAND_COLOR.stroke_width(2)));
    let (li_lo, li_hi) = &data.linear_rad;
    chart
        .draw_series(DashedLineSeries::new(
            rectangle(li_lo, li_hi, a, b),
            6,
            4,
            GREY.stroke_width(2),
        ))?
        .label("linear bounds")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], GREY.stroke_width(2)));
    let outside_linear =
        |q: &[f64; 6]| (0..6).any(|j| q[j] < data.linear_rad.0[j] || q[j] > data.linear_rad.1[j]);
    chart.draw_series(
        data.goals_rad
            .iter()
            .filter(|q| !outside_linear(q))
            .map(|q| Circle::new((q[a], q[b]), 3, color(0).filled())),
    )?;
    chart.draw_series(
        data.goals_rad
            .iter()
            .filter(|q| outside_linear(q))
            .map(|q| Cross::new((q[a], q[b]), 4, LIMIT_COLOR.stroke_width(2))),
    )?;
    chart
        .configure_series_labels()
        .label_font(font(11))
        .background_style(WHITE.mix(0.8))
        .border_style(GREY)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_both_files_and_refuses_no_goals() {
        let dir = std::env::temp_dir().join(format!("cavs-joint-bounds-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let data = JointBounds {
            goals_rad: vec![[0.1; 6], [0.3; 6]],
            linear_rad: ([0.0; 6], [0.2; 6]),
            nonlinear_rad: ([-0.1; 6], [0.4; 6]),
        };
        let files = write_joint_bounds(&dir, "b", "t", &data).expect("drawn");
        assert!(
            files
                .iter()
                .all(|f| f.metadata().is_ok_and(|m| m.len() > 100))
        );
        let empty = JointBounds {
            goals_rad: vec![],
            ..data
        };
        assert!(write_joint_bounds(&dir, "e", "t", &empty).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! Plots in space: the features' image trajectories (thesis Fig. 6.5) and
//! the true camera path among the obstacles, with the planned camera paths.

use std::collections::BTreeMap;

use nalgebra::Point3;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::data::RunData;
use crate::draw::{DrawResult, GREY, LIMIT_COLOR, PLANNED_COLOR, color, font, no_data, thin};

/// Image trajectory of every feature (by model index) over the frame.
pub fn image_trajectories<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let (w, h) = run.image_size();
    let mut tracks: BTreeMap<u32, Vec<(f64, f64)>> = BTreeMap::new();
    for (_, f) in run.record.features() {
        let n = (f.count as usize).min(f.items.len());
        for it in f.items[..n].iter().filter(|i| i.valid != 0) {
            if it.u_px.is_finite() && it.v_px.is_finite() {
                // v grows downwards in an image: plot -v, label v.
                tracks
                    .entry(it.model_index)
                    .or_default()
                    .push((it.u_px, -it.v_px));
            }
        }
    }
    let pad = 0.04 * w.max(h);
    let mut chart = ChartBuilder::on(root)
        .caption("Feature image trajectories", font(22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-pad..w + pad, -h - pad..pad)?;
    chart
        .configure_mesh()
        .x_desc("u [px]")
        .y_desc("v [px] (downwards)")
        .y_label_formatter(&|v| format!("{:.0}", -v))
        .label_style(font(14))
        .axis_desc_style(font(15))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    let frame = [(0.0, 0.0), (w, 0.0), (w, -h), (0.0, -h), (0.0, 0.0)];
    chart
        .draw_series(std::iter::once(PathElement::new(
            frame,
            BLACK.stroke_width(2),
        )))?
        .label(format!("image {w:.0} x {h:.0} px"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    if let Some(s) = &run.scenario {
        let m = s.model.mpc.fov_margin_px;
        let r = [(m, -m), (w - m, -m), (w - m, -h + m), (m, -h + m), (m, -m)];
        chart
            .draw_series(std::iter::once(PathElement::new(
                r,
                LIMIT_COLOR.stroke_width(1),
            )))?
            .label(format!("FOV margin {m:.0} px"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], LIMIT_COLOR));
    }
    for (i, (idx, pts)) in tracks.iter().enumerate() {
        let c = color(i);
        let pts = thin(pts.clone(), 3000);
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
            .label(format!("point {idx}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        if let (Some(a), Some(b)) = (pts.first(), pts.last()) {
            chart.draw_series([Circle::new(*a, 7, c.stroke_width(2))])?;
            chart.draw_series([Cross::new(*b, 7, c.stroke_width(2))])?;
        }
    }
    if let Some(r) = &run.reference {
        let pts: Vec<(f64, f64)> = r.features.iter().map(|f| (f.u_px, -f.v_px)).collect();
        chart
            .draw_series(
                pts.iter()
                    .map(|p| TriangleMarker::new(*p, 7, BLACK.filled())),
            )?
            .label("reference")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.filled()));
    }
    chart
        .configure_series_labels()
        .label_font(font(13))
        .background_style(WHITE.mix(0.85))
        .border_style(GREY)
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    root.draw(&Text::new(
        "o start   x end   \u{25b2} reference",
        (80, root.dim_in_pixel().1 as i32 - 22),
        font(14),
    ))?;
    if tracks.is_empty() {
        no_data(root)?;
    }
    Ok(())
}

/// Convex hull (monotone chain) of 2-D points, counter-clockwise, closed.
fn hull(mut p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut out: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = out.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while out.len() >= start + 2 && cross(out[out.len() - 2], out[out.len() - 1], q) <= 0.0
            {
                out.pop();
            }
            out.push(q);
        }
        out.pop();
    }
    if let Some(&f) = out.first() {
        out.push(f);
    }
    out
}

/// Obstacle corners in the base frame, per obstacle `(name, corners)`.
fn obstacle_corners(run: &RunData) -> Vec<(String, Vec<Point3<f64>>)> {
    let Some(s) = &run.scenario else {
        return Vec::new();
    };
    s.model
        .collision
        .obstacles
        .iter()
        .filter_map(|o| {
            let iso = o.pose.to_isometry().ok()?;
            let hs = o.size_m.map(|v| v * 0.5);
            let corners = (0..8)
                .map(|k| {
                    let sx = if k & 1 == 0 { -1.0 } else { 1.0 };
                    let sy = if k & 2 == 0 { -1.0 } else { 1.0 };
                    let sz = if k & 4 == 0 { -1.0 } else { 1.0 };
                    iso * Point3::new(sx * hs[0], sy * hs[1], sz * hs[2])
                })
                .collect();
            Some((o.name.clone(), corners))
        })
        .collect()
}

/// True camera path (`sim/truth` bTc) in three projections with the model
/// obstacles' outlines and, dashed, the camera paths of the planned joint
/// paths through the model kinematics (what the controller expected).
pub fn camera_path<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let path: Vec<[f64; 3]> = run.record.sim_truth().map(|(_, s)| s.b_t_c.xyz_m).collect();
    let object: Option<[f64; 3]> = run.record.sim_truth().last().map(|(_, s)| s.b_t_o.xyz_m);
    let obstacles = obstacle_corners(run);
    let title = if run.planned.is_empty() {
        "True camera path in the base frame (sim/truth)"
    } else {
        "True camera path in the base frame (sim/truth) and the planned path (model kinematics)"
    };
    let root = root.titled(title, font(22))?;
    let panels = root.split_evenly((1, 3));
    let axes = [(0usize, 1usize, "x-y"), (0, 2, "x-z"), (1, 2, "y-z")];
    let names = ["x [m]", "y [m]", "z [m]"];
    for (area, (a, b, title)) in panels.iter().zip(axes) {
        let pts = project(&path, a, b);
        let hulls: Vec<(String, Vec<(f64, f64)>)> = obstacles
            .iter()
            .map(|(n, c)| (n.clone(), hull(c.iter().map(|p| (p[a], p[b])).collect())))
            .collect();
        let planned: Vec<(Projected, Projected)> = run
            .planned
            .iter()
            .map(|m| {
                (
                    project(&m.camera_m, a, b),
                    project(&m.camera_waypoints_m, a, b),
                )
            })
            .collect();
        // Equal scales: one span for both axes, centred on the paths.
        let extra = object
            .map(|o| (o[a], o[b]))
            .into_iter()
            .chain(planned.iter().flat_map(|p| p.0.iter().copied()));
        let (xr, yr) = square_ranges(&pts, extra);
        let mut chart = ChartBuilder::on(area)
            .caption(title, font(18))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(xr, yr)?;
        chart
            .configure_mesh()
            .x_desc(names[a])
            .y_desc(names[b])
            .label_style(font(13))
            .axis_desc_style(font(14))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()?;
        for (i, (name, h)) in hulls.iter().enumerate() {
            chart.draw_series([PathElement::new(h.clone(), GREY.stroke_width(1))])?;
            let anno = chart.draw_series([Polygon::new(h.clone(), GREY.mix(0.25).filled())])?;
            if i == 0 {
                anno.label(format!("obstacles ({name}, ...)"))
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 20, y + 5)], GREY.mix(0.4).filled())
                    });
            }
        }
        let c = color(0);
        let thinned = thin(pts.clone(), 3000);
        chart
            .draw_series(LineSeries::new(thinned, c.stroke_width(2)))?
            .label("camera")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        if let (Some(s), Some(e)) = (pts.first(), pts.last()) {
            chart.draw_series([Circle::new(*s, 6, c.stroke_width(2))])?;
            chart.draw_series([Cross::new(*e, 6, c.stroke_width(2))])?;
        }
        for (k, (line, marks)) in planned.iter().enumerate() {
            let style = PLANNED_COLOR.stroke_width(2);
            let anno =
                chart.draw_series(DashedLineSeries::new(line.iter().copied(), 8, 5, style))?;
            if k == 0 {
                anno.label("planned path (model)").legend(move |(x, y)| {
                    plotters::element::DashedPathElement::new(
                        vec![(x, y), (x + 20, y)],
                        6,
                        3,
                        style,
                    )
                });
            }
            chart.draw_series(
                marks
                    .iter()
                    .map(|m| Circle::new(*m, 4, PLANNED_COLOR.filled())),
            )?;
        }
        if let Some(o) = object {
            chart
                .draw_series([TriangleMarker::new((o[a], o[b]), 7, BLACK.filled())])?
                .label("object (final)")
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.filled()));
        }
        chart
            .configure_series_labels()
            .label_font(font(12))
            .background_style(WHITE.mix(0.85))
            .border_style(GREY)
            .draw()?;
        if pts.is_empty() {
            no_data(area)?;
        }
    }
    Ok(())
}

/// 3-D points projected on one panel's axes.
type Projected = Vec<(f64, f64)>;

/// Finite `(p[a], p[b])` of 3-D points.
fn project(points: &[[f64; 3]], a: usize, b: usize) -> Projected {
    points
        .iter()
        .map(|p| (p[a], p[b]))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect()
}

fn square_ranges(
    pts: &[(f64, f64)],
    extra: impl Iterator<Item = (f64, f64)>,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let all = pts.iter().copied().chain(extra);
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return (-1.0..1.0, -1.0..1.0);
    }
    let half = ((x1 - x0).max(y1 - y0) * 0.6).max(0.05);
    let (cx, cy) = ((x0 + x1) * 0.5, (y0 + y1) * 0.5);
    (cx - half..cx + half, cy - half..cy + half)
}

#[cfg(test)]
mod tests {
    use super::hull;

    #[test]
    fn hull_of_square_with_inner_point() {
        let h = hull(vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.5, 0.5),
        ]);
        assert_eq!(h.len(), 5);
        assert_eq!(h.first(), h.last());
        assert!(!h.contains(&(0.5, 0.5)));
    }
}

//! Image trajectories of planned joint motions (thesis Figs. 5.4, 5.8-5.10):
//! one panel per candidate motion, every object point's path in the image
//! with its start ('o') and end ('x'), the region of interest and the image
//! border. Plain data in, so planners of any kind can draw with it.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::draw::{DrawResult, GREY, LIMIT_COLOR, color, font, register_font};

/// One motion's image paths: per object point, the pixel at each sample
/// (`None` where the point is behind the camera).
pub struct PathPanel {
    pub title: String,
    pub paths_px: Vec<Vec<Option<[f64; 2]>>>,
}

/// Image size and region of interest, px.
#[derive(Clone, Copy)]
pub struct ImageFrame {
    pub width_px: f64,
    pub height_px: f64,
    /// (u_min, u_max, v_min, v_max).
    pub roi_px: [f64; 4],
}

/// Writes `dir/stem.png` and `.svg`: the panels in a grid of two columns.
pub fn write_image_paths(
    dir: &Path,
    stem: &str,
    title: &str,
    frame: ImageFrame,
    panels: &[PathPanel],
) -> Result<Vec<PathBuf>, String> {
    if panels.is_empty() {
        return Err(format!("{stem}: no motion to draw"));
    }
    register_font();
    let rows = panels.len().div_ceil(2) as u32;
    let cols = panels.len().min(2) as u32;
    let (w, h) = (560 * cols, 60 + 430 * rows);
    crate::render!(dir, stem, (w, h), draw, title, frame, panels)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    frame: ImageFrame,
    panels: &[PathPanel],
) -> DrawResult<DB> {
    let root = root.titled(title, font(20))?;
    let rows = panels.len().div_ceil(2);
    let cols = panels.len().min(2);
    let areas = root.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(panels) {
        draw_panel(area, frame, panel)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    frame: ImageFrame,
    panel: &PathPanel,
) -> DrawResult<DB> {
    // Image convention: v grows downwards.
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, font(15))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(40)
        .build_cartesian_2d(0.0..frame.width_px, frame.height_px..0.0)?;
    chart
        .configure_mesh()
        .x_desc("u [px]")
        .y_desc("v [px]")
        .label_style(font(11))
        .disable_mesh()
        .draw()?;
    let [u0, u1, v0, v1] = frame.roi_px;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(u0, v0), (u1, v0), (u1, v1), (u0, v1), (u0, v0)],
        LIMIT_COLOR.stroke_width(1),
    )))?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![
            (0.0, 0.0),
            (frame.width_px, 0.0),
            (frame.width_px, frame.height_px),
            (0.0, frame.height_px),
            (0.0, 0.0),
        ],
        GREY.stroke_width(1),
    )))?;
    for (i, path) in panel.paths_px.iter().enumerate() {
        let c = color(i);
        // A point behind the camera breaks its line.
        for piece in path.split(Option::is_none) {
            let pts: Vec<(f64, f64)> = piece.iter().flatten().map(|p| (p[0], p[1])).collect();
            chart.draw_series(std::iter::once(PathElement::new(pts, c.stroke_width(1))))?;
        }
        if let Some(Some(s)) = path.first() {
            chart.draw_series(std::iter::once(Circle::new(
                (s[0], s[1]),
                4,
                c.stroke_width(1),
            )))?;
        }
        if let Some(Some(e)) = path.last() {
            chart.draw_series(std::iter::once(Cross::new(
                (e[0], e[1]),
                5,
                c.stroke_width(2),
            )))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_both_files_and_refuses_nothing_to_draw() {
        let dir = std::env::temp_dir().join(format!("cavs-image-paths-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let frame = ImageFrame {
            width_px: 1024.0,
            height_px: 768.0,
            roi_px: [20.0, 1004.0, 20.0, 748.0],
        };
        let panel = PathPanel {
            title: "a".into(),
            paths_px: vec![vec![Some([100.0, 100.0]), None, Some([200.0, 150.0])]],
        };
        let files = write_image_paths(&dir, "paths", "t", frame, &[panel]).expect("drawn");
        assert_eq!(files.len(), 2);
        assert!(
            files
                .iter()
                .all(|f| f.metadata().is_ok_and(|m| m.len() > 100))
        );
        assert!(write_image_paths(&dir, "none", "t", frame, &[]).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

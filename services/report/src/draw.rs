//! Drawing helpers shared by the plots: the bundled font, rendering one
//! figure as PNG and SVG, and a generic time-series panel with limits, bands
//! and a "no data" note.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans.LICENSE`):
/// text in the PNGs needs no system font library.
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

pub const FONT_FAMILY: &str = "sans-serif";

/// Result of drawing on a backend `DB`.
pub type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Most points a line keeps (longer series are thinned by a stride).
pub const MAX_LINE_POINTS: usize = 3000;

/// Line colours, in series order.
pub const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
pub const LIMIT_COLOR: RGBColor = RGBColor(200, 0, 0);
pub const BAND_COLOR: RGBColor = RGBColor(30, 110, 220);
pub const GREY: RGBColor = RGBColor(120, 120, 120);
/// Colour of the planned paths (joint trajectories, camera path, motion
/// bands): apart from the measured lines (colours 0, 1) it is drawn over.
pub const PLANNED_COLOR: RGBColor = COLORS[4];

pub fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

/// Registers the bundled font (idempotent).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT);
    });
}

/// Font of `px` pixels.
pub fn font(px: u32) -> TextStyle<'static> {
    (FONT_FAMILY, px).into_font().into()
}

/// Writes an RGB buffer as an 8-bit PNG.
pub fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| err(&e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| err(&e))?;
    writer.write_image_data(rgb).map_err(|e| err(&e))?;
    writer.finish().map_err(|e| err(&e))
}

/// Renders `$f(&root, args..)` (generic over the backend) into
/// `$dir/$stem.png` and `$dir/$stem.svg`; evaluates to
/// `Result<Vec<PathBuf>, String>`.
#[macro_export]
macro_rules! render {
    ($dir:expr, $stem:expr, ($w:expr, $h:expr), $f:path $(, $arg:expr)*) => {{
        use plotters::prelude::*;
        let (w, h): (u32, u32) = ($w, $h);
        let png_path = $dir.join(format!("{}.png", $stem));
        let svg_path = $dir.join(format!("{}.svg", $stem));
        let mut buf = vec![0u8; (w as usize) * (h as usize) * 3];
        let drawn: Result<(), String> = (|| {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            $f(&root $(, $arg)*).map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())
        })();
        drawn
            .map_err(|e| format!("{}: {e}", png_path.display()))
            .and_then(|_| $crate::draw::write_png(&png_path, w, h, &buf))
            .and_then(|_| {
                let root = SVGBackend::new(&svg_path, (w, h)).into_drawing_area();
                let r: Result<(), String> = (|| {
                    root.fill(&WHITE).map_err(|e| e.to_string())?;
                    $f(&root $(, $arg)*).map_err(|e| e.to_string())?;
                    root.present().map_err(|e| e.to_string())
                })();
                r.map_err(|e| format!("{}: {e}", svg_path.display()))
            })
            .map(|_| vec![png_path, svg_path])
    }};
}

/// Keeps at most `max` points of `pts`, evenly strided, always the last.
pub fn thin(pts: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if pts.len() <= max || max < 2 {
        return pts;
    }
    let step = pts.len().div_ceil(max);
    let last = pts[pts.len() - 1];
    let mut out: Vec<(f64, f64)> = pts.into_iter().step_by(step).collect();
    if out.last() != Some(&last) {
        out.push(last);
    }
    out
}

/// One data line of a panel.
pub struct Line {
    pub label: String,
    pub color: RGBColor,
    pub pts: Vec<(f64, f64)>,
}

impl Line {
    pub fn new(label: impl Into<String>, color: RGBColor, pts: Vec<(f64, f64)>) -> Line {
        let pts = pts
            .into_iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        Line {
            label: label.into(),
            color,
            pts: thin(pts, MAX_LINE_POINTS),
        }
    }
}

/// A shaded rectangle `[x0, x1] x [y0, y1]` in data coordinates.
#[derive(Clone, Copy)]
pub struct Shade {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

/// A dashed overlay with optional markers: something planned or bounding
/// (a planned trajectory and its waypoints, a goal box edge), drawn over the
/// measured lines so that both stay visible where they coincide.
pub struct Dashed {
    /// Legend entry; empty for none (repeat overlays label only one).
    pub label: String,
    pub color: RGBColor,
    pub pts: Vec<(f64, f64)>,
    /// Filled dots, e.g. the waypoints at the segment ends.
    pub markers: Vec<(f64, f64)>,
}

/// A chart of lines against a shared x axis.
#[derive(Default)]
pub struct Panel {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub lines: Vec<Line>,
    /// Horizontal limit lines `(y, label)` (label shown once in the legend).
    pub limits: Vec<(f64, String)>,
    /// Shaded areas (e.g. DCC box, 3-sigma band) and their legend label.
    pub shades: Vec<Shade>,
    pub shade_label: String,
    /// Forced x range (else from the data).
    pub x_range: Option<Range<f64>>,
    /// Dashed overlays, drawn last.
    pub dashed: Vec<Dashed>,
    /// Full-height background bands `[x0, x1]` (e.g. a planned motion's
    /// interval), their colour and legend label.
    pub x_bands: Vec<(f64, f64)>,
    pub x_band_color: Option<RGBColor>,
    pub x_band_label: String,
}

/// Padded range over `values` (finite ones); `None` without any.
pub fn range_of(values: impl Iterator<Item = f64>, pad_frac: f64) -> Option<Range<f64>> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        span * pad_frac
    } else {
        lo.abs().max(1.0) * 0.1
    };
    Some(lo - pad..hi + pad)
}

/// Writes "no data" centred on `area`.
pub fn no_data<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    let (w, h) = area.dim_in_pixel();
    let style = font(28).color(&GREY);
    area.draw(&Text::new(
        "no data",
        (w as i32 / 2 - 50, h as i32 / 2 - 14),
        style,
    ))
}

/// Draws `p` on `area`.
pub fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> DrawResult<DB> {
    let has_data = p.lines.iter().any(|l| !l.pts.is_empty());
    let x_range = p
        .x_range
        .clone()
        .or_else(|| range_of(p.lines.iter().flat_map(|l| l.pts.iter().map(|q| q.0)), 0.0))
        .unwrap_or(0.0..1.0);
    let ys = p
        .lines
        .iter()
        .flat_map(|l| l.pts.iter().map(|q| q.1))
        .chain(p.limits.iter().map(|l| l.0))
        .chain(p.shades.iter().flat_map(|s| [s.y.0, s.y.1]))
        .chain(
            p.dashed
                .iter()
                .flat_map(|d| d.pts.iter().chain(&d.markers).map(|q| q.1)),
        );
    let y_range = range_of(ys, 0.05).unwrap_or(0.0..1.0);
    let (y0, y1) = (y_range.start, y_range.end);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, font(16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x_range.clone(), y_range)?;
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .label_style(font(13))
        .axis_desc_style(font(14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let mut legend = false;
    if !p.x_bands.is_empty() {
        let c = p.x_band_color.unwrap_or(GREY);
        let anno = chart.draw_series(
            p.x_bands
                .iter()
                .map(|b| Rectangle::new([(b.0, y0), (b.1, y1)], c.mix(0.12).filled())),
        )?;
        if !p.x_band_label.is_empty() {
            legend = true;
            anno.label(p.x_band_label.as_str()).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], c.mix(0.25).filled())
            });
        }
    }
    if !p.shades.is_empty() {
        let style = BAND_COLOR.mix(0.18).filled();
        let anno = chart.draw_series(
            p.shades
                .iter()
                .map(|s| Rectangle::new([(s.x.0, s.y.0), (s.x.1, s.y.1)], style)),
        )?;
        if !p.shade_label.is_empty() {
            legend = true;
            anno.label(p.shade_label.as_str()).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], BAND_COLOR.mix(0.3).filled())
            });
        }
    }
    let mut labelled_limit = false;
    for (y, label) in &p.limits {
        let anno = chart.draw_series(LineSeries::new(
            [(x_range.start, *y), (x_range.end, *y)],
            LIMIT_COLOR.stroke_width(1),
        ))?;
        if !labelled_limit && !label.is_empty() {
            labelled_limit = true;
            legend = true;
            anno.label(label.as_str()).legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], LIMIT_COLOR.stroke_width(1))
            });
        }
    }
    for l in &p.lines {
        let c = l.color;
        let anno = chart.draw_series(LineSeries::new(l.pts.iter().copied(), c.stroke_width(2)))?;
        if !l.label.is_empty() {
            legend = true;
            anno.label(l.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
            });
        }
    }
    for d in &p.dashed {
        let c = d.color;
        let style = c.stroke_width(2);
        let anno = chart.draw_series(DashedLineSeries::new(d.pts.iter().copied(), 8, 5, style))?;
        if !d.label.is_empty() {
            legend = true;
            anno.label(d.label.as_str()).legend(move |(x, y)| {
                plotters::element::DashedPathElement::new(
                    vec![(x, y), (x + 20, y)],
                    6,
                    3,
                    c.stroke_width(2),
                )
            });
        }
        chart.draw_series(d.markers.iter().map(|m| Circle::new(*m, 4, c.filled())))?;
    }
    if legend {
        chart
            .configure_series_labels()
            .label_font(font(13))
            .background_style(WHITE.mix(0.85))
            .border_style(GREY)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    if !has_data {
        no_data(area)?;
    }
    Ok(())
}

/// Output files of one figure.
pub type Outputs = Vec<PathBuf>;

//! Local adaptive thresholding inside one window (thesis 6.9.1): the level
//! is set midway between the window's own background and its own peak, so
//! it follows the table texture and the lighting wherever the window is,
//! and every blob is cut at its half-contrast edge whatever its brightness.

use common::config::TrackerConfig;

use crate::centroid::{Refined, Refiner};
use crate::components::{Blob, Labeller};
use crate::image::{ImageView, Window};
use crate::threshold::quantile;

/// What a blob must look like to be a feature (from [`TrackerConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rules {
    pub min_contrast_grey: f64,
    pub min_area_px: f64,
    pub max_area_px: f64,
    pub min_fill_ratio: f64,
    pub max_aspect_ratio: f64,
    pub max_edge_width_px: f64,
    pub rim_px: f64,
}

impl Rules {
    pub fn from_config(c: &TrackerConfig) -> Rules {
        Rules {
            min_contrast_grey: c.min_contrast_grey,
            min_area_px: c.min_blob_area_px,
            max_area_px: c.max_blob_area_px,
            min_fill_ratio: c.min_fill_ratio,
            max_aspect_ratio: c.max_aspect_ratio,
            max_edge_width_px: c.max_edge_width_px,
            rim_px: c.centroid_rim_px,
        }
    }

    /// Shape test on the binary blob. A blob cut by the window or the frame
    /// is judged by its size only: its shape is not its own.
    fn plausible(&self, b: &Blob) -> bool {
        let cut = b.touches_frame || b.touches_window;
        b.area_px <= self.max_area_px
            && (cut
                || (b.area_px >= self.min_area_px
                    && b.fill_ratio() >= self.min_fill_ratio
                    && b.aspect_ratio() <= self.max_aspect_ratio))
    }
}

/// A blob found in a window, with the level it was cut at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Found {
    pub blob: Blob,
    pub level: u8,
}

/// Reusable buffers for scanning windows.
#[derive(Debug, Default)]
pub(crate) struct Scanner {
    labeller: Labeller,
    refiner: Refiner,
    blobs: Vec<Blob>,
}

impl Scanner {
    /// The plausible blobs of `window`, appended to `out`. Nothing when the
    /// window's peak is less than `min_contrast_grey` above its background
    /// (plain table: a half-contrast level would cut the texture).
    pub fn scan(
        &mut self,
        view: &ImageView<'_>,
        window: Window,
        rules: &Rules,
        out: &mut Vec<Found>,
    ) {
        let Some(level) = local_level(view, window, rules.min_contrast_grey) else {
            return;
        };
        self.blobs.clear();
        self.labeller.label(view, window, level, &mut self.blobs);
        out.extend(
            self.blobs
                .iter()
                .filter(|b| rules.plausible(b))
                .map(|&blob| Found { blob, level }),
        );
    }

    /// Sub-pixel measurement of a blob that is not cut off, checked for
    /// contrast, edge sharpness and area.
    pub fn refine(
        &mut self,
        view: &ImageView<'_>,
        found: &Found,
        rules: &Rules,
    ) -> Option<Refined> {
        let r = self
            .refiner
            .refine(view, &found.blob, found.level, rules.rim_px)?;
        let ok = r.contrast_grey >= rules.min_contrast_grey
            && r.edge_width_px <= rules.max_edge_width_px
            && r.area_px >= rules.min_area_px
            && r.area_px <= rules.max_area_px;
        ok.then_some(r)
    }
}

/// Midway between the median of the window's border pixels (the window is
/// sized to be mostly table, so its border is) and its brightest pixel.
fn local_level(view: &ImageView<'_>, window: Window, min_contrast_grey: f64) -> Option<u8> {
    let mut border = [0u32; 256];
    let mut peak = 0u8;
    for y in window.y0..window.y1 {
        let row = view.row(y, window.x0, window.x1);
        peak = peak.max(row.iter().copied().max().unwrap_or(0));
        if y == window.y0 || y + 1 == window.y1 {
            for &p in row {
                border[usize::from(p)] += 1;
            }
        } else if let (Some(&first), Some(&last)) = (row.first(), row.last()) {
            border[usize::from(first)] += 1;
            border[usize::from(last)] += 1;
        }
    }
    let background = quantile(&border, 0.5);
    let peak = f64::from(peak);
    (peak - background >= min_contrast_grey).then(|| (0.5 * (background + peak)).ceil() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_texture_gives_no_level_and_a_disc_the_midpoint() {
        let (w, h) = (40, 40);
        let mut pixels: Vec<u8> = (0..w * h).map(|i| 80 + (i % w) as u8).collect();
        let view = ImageView::new(w, h, &pixels).expect("view");
        assert_eq!(local_level(&view, view.full(), 50.0), None);
        for y in 18..22 {
            for x in 18..22 {
                pixels[y * w + x] = 230;
            }
        }
        let view = ImageView::new(w, h, &pixels).expect("view");
        let level = local_level(&view, view.full(), 50.0).expect("disc");
        // Border median: the ramp 80..119 -> ~100; peak 230.
        assert!((160..=170).contains(&level), "{level}");
    }
}

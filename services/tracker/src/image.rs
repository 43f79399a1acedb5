//! A borrowed 8-bit mono frame and the rectangular windows the tracker scans.
//!
//! Pixel convention (shared with the simulated camera): pixel (column c,
//! row r) covers [c - 0.5, c + 0.5) x [r - 0.5, r + 0.5), so its centre is
//! (u, v) = (c, r) in px.

use common::msg::ImageFrame;
use thiserror::Error;

/// A frame that cannot be viewed as width x height mono pixels.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ImageError {
    #[error("image of {width_px}x{height_px} px needs {needed} bytes, got {got}")]
    WrongSize {
        width_px: usize,
        height_px: usize,
        needed: usize,
        got: usize,
    },
    #[error("image is empty ({width_px}x{height_px} px)")]
    Empty { width_px: usize, height_px: usize },
}

/// 8-bit mono pixels, row-major, stride = width. The size is checked once at
/// construction, so every later access inside the frame is in bounds.
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    width_px: usize,
    height_px: usize,
    pixels: &'a [u8],
}

impl<'a> ImageView<'a> {
    /// `pixels` must hold exactly `width_px * height_px` bytes.
    pub fn new(width_px: usize, height_px: usize, pixels: &'a [u8]) -> Result<Self, ImageError> {
        if width_px == 0 || height_px == 0 {
            return Err(ImageError::Empty {
                width_px,
                height_px,
            });
        }
        let needed = width_px.saturating_mul(height_px);
        if pixels.len() != needed {
            return Err(ImageError::WrongSize {
                width_px,
                height_px,
                needed,
                got: pixels.len(),
            });
        }
        Ok(ImageView {
            width_px,
            height_px,
            pixels,
        })
    }

    /// The used part of a camera message (its buffer is sized for the
    /// largest frame; the message's own width and height say how much is used).
    pub fn from_frame(frame: &'a ImageFrame) -> Result<Self, ImageError> {
        let (w, h) = (frame.width_px as usize, frame.height_px as usize);
        let needed = w.saturating_mul(h);
        match frame.pixels.get(..needed) {
            Some(pixels) => ImageView::new(w, h, pixels),
            None => Err(ImageError::WrongSize {
                width_px: w,
                height_px: h,
                needed,
                got: frame.pixels.len(),
            }),
        }
    }

    pub fn width_px(&self) -> usize {
        self.width_px
    }

    pub fn height_px(&self) -> usize {
        self.height_px
    }

    pub fn pixels(&self) -> &'a [u8] {
        self.pixels
    }

    /// Columns `x0..x1` of row `y` of a window clipped to this frame.
    pub(crate) fn row(&self, y: usize, x0: usize, x1: usize) -> &'a [u8] {
        let start = y * self.width_px;
        &self.pixels[start + x0..start + x1]
    }

    /// The whole frame as a window.
    pub(crate) fn full(&self) -> Window {
        Window {
            x0: 0,
            y0: 0,
            x1: self.width_px,
            y1: self.height_px,
        }
    }

    /// The square of half-size `half_px` around `centre_uv_px`, clipped to
    /// the frame; `None` when nothing of it is inside (or it is not finite).
    pub(crate) fn window(&self, centre_uv_px: [f64; 2], half_px: f64) -> Option<Window> {
        let [u, v] = centre_uv_px;
        if !(u.is_finite() && v.is_finite() && half_px.is_finite() && half_px >= 0.0) {
            return None;
        }
        let clip = |lo: f64, hi: f64, size: usize| -> Option<(usize, usize)> {
            let a = (lo.round().max(0.0) as usize).min(size);
            let b = ((hi.round() + 1.0).max(0.0) as usize).min(size);
            (a < b).then_some((a, b))
        };
        let (x0, x1) = clip(u - half_px, u + half_px, self.width_px)?;
        let (y0, y1) = clip(v - half_px, v + half_px, self.height_px)?;
        Some(Window { x0, y0, x1, y1 })
    }
}

/// Pixel rectangle [x0, x1) x [y0, y1), always inside its frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Window {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Window {
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_of_the_wrong_size_are_refused() {
        let buf = [0u8; 12];
        assert!(ImageView::new(4, 3, &buf).is_ok());
        let e = ImageView::new(5, 3, &buf).expect_err("too short");
        assert_eq!(e.to_string(), "image of 5x3 px needs 15 bytes, got 12");
        assert!(ImageView::new(0, 3, &buf[..0]).is_err());
    }

    #[test]
    fn windows_are_clipped_to_the_frame() {
        let buf = [0u8; 100];
        let view = ImageView::new(10, 10, &buf).expect("view");
        let w = view.window([1.2, 8.6], 3.0).expect("inside");
        assert_eq!((w.x0, w.x1, w.y0, w.y1), (0, 5, 6, 10));
        assert!(view.window([-20.0, 5.0], 3.0).is_none());
        assert!(view.window([f64::NAN, 5.0], 3.0).is_none());
    }
}

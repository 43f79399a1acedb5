//! Connected components (8-connectivity) of the pixels at or above a grey
//! level inside a window, by run-length labelling with union-find: only the
//! runs of bright pixels are stored, so a window of table texture with a few
//! discs costs one pass over its bytes.

use crate::image::{ImageView, Window};

/// A connected set of pixels `>= level`, with its first and second moments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Blob {
    /// Number of pixels.
    pub area_px: f64,
    /// Mean pixel centre, px.
    pub centroid_uv_px: [f64; 2],
    /// Covariance (uu, uv, vv) of the pixel squares, px^2 (each pixel adds
    /// its own 1/12 per axis, so a single pixel is not degenerate).
    pub covariance_px2: [f64; 3],
    /// Bounding box, inside the frame.
    pub bbox: Window,
    /// The blob reaches the edge of the frame: it is cut off, its centroid
    /// is biased inwards.
    pub touches_frame: bool,
    /// The blob reaches an edge of the scanned window that is not the frame
    /// edge: it may continue outside the window.
    pub touches_window: bool,
}

impl Blob {
    /// Eigenvalues (largest first) of the covariance, px^2.
    pub fn principal_variances_px2(&self) -> (f64, f64) {
        let [a, b, c] = self.covariance_px2;
        let mean = 0.5 * (a + c);
        let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        (mean + d, (mean - d).max(1e-12))
    }

    /// Area over the area of the second-moment ellipse (4 pi sqrt(det)):
    /// 1 for a filled disc or ellipse, lower for ragged or hollow shapes.
    pub fn fill_ratio(&self) -> f64 {
        let (l1, l2) = self.principal_variances_px2();
        self.area_px / (4.0 * std::f64::consts::PI * (l1 * l2).sqrt())
    }

    /// Major over minor axis of the second-moment ellipse.
    pub fn aspect_ratio(&self) -> f64 {
        let (l1, l2) = self.principal_variances_px2();
        (l1 / l2).sqrt()
    }

    /// Radius of the disc of the same area, px.
    pub fn radius_px(&self) -> f64 {
        (self.area_px / std::f64::consts::PI).sqrt()
    }
}

#[derive(Debug, Clone, Copy)]
struct Run {
    y: usize,
    /// Columns [x0, x1).
    x0: usize,
    x1: usize,
}

/// Sums of one component, accumulated run by run.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: f64,
    su: f64,
    sv: f64,
    suu: f64,
    suv: f64,
    svv: f64,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

/// Reusable buffers, so that tracking allocates nothing per frame once warm.
#[derive(Debug, Default)]
pub(crate) struct Labeller {
    runs: Vec<Run>,
    parent: Vec<u32>,
    slot: Vec<u32>,
    moments: Vec<Moments>,
}

impl Labeller {
    /// Components of `pixel >= level` inside `window`, appended to `out`.
    pub fn label(&mut self, view: &ImageView<'_>, window: Window, level: u8, out: &mut Vec<Blob>) {
        self.runs.clear();
        self.parent.clear();
        let mut prev = 0..0;
        for y in window.y0..window.y1 {
            let row = view.row(y, window.x0, window.x1);
            let first = self.runs.len();
            let mut j = prev.start;
            let mut x = 0;
            while x < row.len() {
                // Table pixels are the bulk: skip them a chunk at a time (a
                // max over 16 bytes vectorises; a per-byte branch does not).
                while x + SKIP <= row.len() && chunk_max(&row[x..x + SKIP]) < level {
                    x += SKIP;
                }
                if x >= row.len() {
                    break;
                }
                if row[x] < level {
                    x += 1;
                    continue;
                }
                let start = x;
                while x < row.len() && row[x] >= level {
                    x += 1;
                }
                let id = self.runs.len() as u32;
                let run = Run {
                    y,
                    x0: window.x0 + start,
                    x1: window.x0 + x,
                };
                self.runs.push(run);
                self.parent.push(id);
                // Runs of the row above that end left of this one cannot touch
                // any later run of this row either.
                while j < prev.end && self.runs[j].x1 < run.x0 {
                    j += 1;
                }
                let mut k = j;
                while k < prev.end && self.runs[k].x0 <= run.x1 {
                    self.union(k as u32, id);
                    k += 1;
                }
            }
            prev = first..self.runs.len();
        }
        self.collect(view, window, out);
    }

    fn find(&mut self, mut i: u32) -> u32 {
        while self.parent[i as usize] != i {
            let grand = self.parent[self.parent[i as usize] as usize];
            self.parent[i as usize] = grand;
            i = grand;
        }
        i
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.parent[hi as usize] = lo;
        }
    }

    fn collect(&mut self, view: &ImageView<'_>, window: Window, out: &mut Vec<Blob>) {
        self.slot.clear();
        self.slot.resize(self.runs.len(), u32::MAX);
        self.moments.clear();
        for i in 0..self.runs.len() {
            let root = self.find(i as u32) as usize;
            if self.slot[root] == u32::MAX {
                self.slot[root] = self.moments.len() as u32;
                let r = self.runs[i];
                self.moments.push(Moments {
                    x0: r.x0,
                    y0: r.y,
                    x1: r.x1,
                    y1: r.y + 1,
                    ..Moments::default()
                });
            }
            let m = &mut self.moments[self.slot[root] as usize];
            add_run(m, self.runs[i]);
        }
        let (w, h) = (view.width_px(), view.height_px());
        for m in &self.moments {
            let (mu, mv) = (m.su / m.n, m.sv / m.n);
            let bbox = Window {
                x0: m.x0,
                y0: m.y0,
                x1: m.x1,
                y1: m.y1,
            };
            let touches_frame = bbox.x0 == 0 || bbox.y0 == 0 || bbox.x1 == w || bbox.y1 == h;
            let touches_window = (bbox.x0 == window.x0 && window.x0 > 0)
                || (bbox.y0 == window.y0 && window.y0 > 0)
                || (bbox.x1 == window.x1 && window.x1 < w)
                || (bbox.y1 == window.y1 && window.y1 < h);
            out.push(Blob {
                area_px: m.n,
                centroid_uv_px: [mu, mv],
                covariance_px2: [
                    m.suu / m.n - mu * mu + 1.0 / 12.0,
                    m.suv / m.n - mu * mv,
                    m.svv / m.n - mv * mv + 1.0 / 12.0,
                ],
                bbox,
                touches_frame,
                touches_window,
            });
        }
    }
}

/// Bytes skipped at once when they are all below the level.
const SKIP: usize = 16;

fn chunk_max(chunk: &[u8]) -> u8 {
    chunk.iter().fold(0, |m, &p| m.max(p))
}

/// Adds the pixels x0..x1 of row y in closed form (sums of k and k^2).
fn add_run(m: &mut Moments, r: Run) {
    let sum_sq = |k: f64| k * (k + 1.0) * (2.0 * k + 1.0) / 6.0;
    let (a, b, y) = (r.x0 as f64, r.x1 as f64 - 1.0, r.y as f64);
    let n = b - a + 1.0;
    let su = n * (a + b) / 2.0;
    m.n += n;
    m.su += su;
    m.sv += n * y;
    m.suu += sum_sq(b) - sum_sq(a - 1.0);
    m.suv += su * y;
    m.svv += n * y * y;
    m.x0 = m.x0.min(r.x0);
    m.x1 = m.x1.max(r.x1);
    m.y0 = m.y0.min(r.y);
    m.y1 = m.y1.max(r.y + 1);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blobs(text: &[&str]) -> Vec<Blob> {
        let w = text[0].len();
        let pixels: Vec<u8> = text
            .iter()
            .flat_map(|row| row.bytes().map(|c| if c == b'#' { 200 } else { 10 }))
            .collect();
        let view = ImageView::new(w, text.len(), &pixels).expect("view");
        let mut out = Vec::new();
        Labeller::default().label(&view, view.full(), 100, &mut out);
        out.sort_by(|a, b| b.area_px.total_cmp(&a.area_px));
        out
    }

    #[test]
    fn diagonal_neighbours_join_and_separate_shapes_do_not() {
        let b = blobs(&[
            "..........",
            ".##....#..",
            "...#...#..",
            "....#.....",
            ".#.#......",
            "..#.......",
        ]);
        // A "U" closed diagonally: every '#' at left is one component.
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!(b[0].area_px, 7.0);
        assert_eq!(b[1].area_px, 2.0);
        assert_eq!(b[1].centroid_uv_px, [7.0, 1.5]);
    }

    #[test]
    fn moments_of_a_square_and_its_border_flags() {
        let b = blobs(&["###...", "###...", "###...", "......"]);
        assert_eq!(b.len(), 1);
        let s = b[0];
        assert_eq!(s.centroid_uv_px, [1.0, 1.0]);
        // Discrete variance 2/3 plus the pixel's own 1/12.
        assert!((s.covariance_px2[0] - 0.75).abs() < 1e-12, "{s:?}");
        assert!(s.covariance_px2[1].abs() < 1e-12);
        assert!(s.touches_frame && !s.touches_window);
        assert!((s.aspect_ratio() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_ring_has_a_low_fill_ratio() {
        let ring = blobs(&[
            ".......", ".#####.", ".#...#.", ".#...#.", ".#...#.", ".#####.", ".......",
        ]);
        let solid = blobs(&[
            ".......", ".#####.", ".#####.", ".#####.", ".#####.", ".#####.", ".......",
        ]);
        assert!(ring[0].fill_ratio() < 0.7, "{}", ring[0].fill_ratio());
        assert!(solid[0].fill_ratio() > 0.9, "{}", solid[0].fill_ratio());
    }
}

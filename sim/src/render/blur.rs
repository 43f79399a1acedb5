//! Optional Gaussian blur of the noise-free image: the lens and sensor
//! point-spread function. Separable (a row pass and a column pass), edges
//! replicated. The kernel is symmetric, so blob centroids do not move.

/// A normalised 1-D Gaussian kernel spanning 3 sigma each side, plus the
/// scratch image of the row pass and one edge-padded row.
#[derive(Debug, Clone)]
pub(crate) struct GaussianBlur {
    kernel: Vec<f32>,
    radius: usize,
    scratch: Vec<f32>,
    padded: Vec<f32>,
}

impl GaussianBlur {
    /// `None` for sigma <= 0 (blur off) or a non-finite sigma.
    pub(crate) fn new(sigma_px: f64, width: usize, height: usize) -> Option<Self> {
        if !(sigma_px > 0.0 && sigma_px.is_finite()) {
            return None;
        }
        let radius = (3.0 * sigma_px).ceil() as usize;
        let raw: Vec<f64> = (0..=2 * radius)
            .map(|k| {
                let x = k as f64 - radius as f64;
                (-0.5 * x * x / (sigma_px * sigma_px)).exp()
            })
            .collect();
        let total: f64 = raw.iter().sum();
        Some(GaussianBlur {
            kernel: raw.iter().map(|w| (w / total) as f32).collect(),
            radius,
            scratch: vec![0.0; width * height],
            padded: vec![0.0; width + 2 * radius],
        })
    }

    /// Blurs `image` (row-major, `width` px per row) in place. Both passes
    /// accumulate whole shifted rows per kernel tap, so they vectorise.
    pub(crate) fn apply(&mut self, image: &mut [f32], width: usize) {
        let r = self.radius;
        if width == 0 {
            return;
        }
        // Rows: image -> scratch, through a row padded by replicating its ends.
        for (src, dst) in image
            .chunks_exact(width)
            .zip(self.scratch.chunks_exact_mut(width))
        {
            let (left, rest) = self.padded.split_at_mut(r);
            let (middle, right) = rest.split_at_mut(width);
            left.fill(src[0]);
            middle.copy_from_slice(src);
            right.fill(src[width - 1]);
            dst.fill(0.0);
            for (k, w) in self.kernel.iter().enumerate() {
                for (out, v) in dst.iter_mut().zip(&self.padded[k..k + width]) {
                    *out += w * v;
                }
            }
        }
        // Columns: scratch -> image, edge rows replicated.
        let last_row = (image.len() / width).saturating_sub(1);
        for (row, dst) in image.chunks_exact_mut(width).enumerate() {
            dst.fill(0.0);
            for (k, w) in self.kernel.iter().enumerate() {
                let src_row = (row + k).saturating_sub(r).min(last_row);
                let src = &self.scratch[src_row * width..(src_row + 1) * width];
                for (out, v) in dst.iter_mut().zip(src) {
                    *out += w * v;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_flat_images_and_mass_and_spreads_a_point() {
        let (w, h) = (40, 30);
        let mut blur = GaussianBlur::new(1.5, w, h).expect("on");
        let mut flat = vec![77.0f32; w * h];
        blur.apply(&mut flat, w);
        assert!(flat.iter().all(|v| (v - 77.0).abs() < 1e-3));
        let mut point = vec![0.0f32; w * h];
        point[15 * w + 20] = 1000.0;
        blur.apply(&mut point, w);
        let mass: f32 = point.iter().sum();
        assert!((mass - 1000.0).abs() < 0.1, "{mass}");
        // Centroid unmoved, second moment = sigma^2 per axis.
        let (mut cu, mut var_u) = (0.0f64, 0.0f64);
        for (i, v) in point.iter().enumerate() {
            cu += (i % w) as f64 * f64::from(*v);
        }
        cu /= f64::from(mass);
        for (i, v) in point.iter().enumerate() {
            var_u += ((i % w) as f64 - cu).powi(2) * f64::from(*v);
        }
        var_u /= f64::from(mass);
        assert!((cu - 20.0).abs() < 1e-4, "{cu}");
        assert!((var_u - 2.25).abs() < 0.02, "{var_u}");
        assert!(point[15 * w + 20] < 100.0);
        assert!(GaussianBlur::new(0.0, w, h).is_none());
    }
}

//! Global grey-level thresholds of the first-frame detection, from the
//! frame's histogram (one pass over the pixels, then 256-bin arithmetic).

use crate::image::ImageView;

/// Grey-level histogram, 256 bins.
pub(crate) type Histogram = [u32; 256];

/// Which global threshold rule (the tracker's copy of the config choice).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Policy {
    /// median + k * 1.4826 * MAD: a mean + k sigma that the bright minority
    /// (the features) cannot drag upwards.
    RobustSigma { k: f64 },
    /// mean + k * sigma.
    MeanSigma { k: f64 },
    /// Otsu's between-class variance maximum.
    Otsu,
}

impl Policy {
    /// From the config's TOML spelling (see `common::config::TrackerConfig`).
    pub fn from_config(name: &str, k: f64) -> Policy {
        match name {
            "otsu" => Policy::Otsu,
            "mean_sigma" => Policy::MeanSigma { k },
            _ => Policy::RobustSigma { k },
        }
    }
}

pub(crate) fn histogram(view: &ImageView<'_>) -> Histogram {
    let mut hist = [0u32; 256];
    for &p in view.pixels() {
        hist[usize::from(p)] += 1;
    }
    hist
}

/// Share of the pixels above [`BRIGHTEST_QUANTILE`]: fewer than a close
/// view's discs, more than the far view's ten small ones (about 0.1 %).
const BRIGHTEST_QUANTILE: f64 = 0.9995;

/// Foreground is `pixel >= level`. The level is at most midway between the
/// median and the brightest pixels (the features are the brightest thing in
/// view: a background of dark and mid-grey solids has a spread that would
/// otherwise put a sigma rule above every feature), at least half the
/// smallest feature contrast above the median (a flat table has sigma 0,
/// and every feature's half-contrast edge is that far above the table), and
/// at least 1 (a black frame has no foreground).
pub(crate) fn level(hist: &Histogram, policy: Policy, min_contrast_grey: f64) -> u8 {
    let t = match policy {
        Policy::RobustSigma { k } => {
            let median = quantile(hist, 0.5);
            median + k * 1.4826 * mad(hist, median)
        }
        Policy::MeanSigma { k } => {
            let (mean, sigma) = mean_sigma(hist);
            mean + k * sigma
        }
        Policy::Otsu => otsu(hist) + 1.0,
    };
    let median = quantile(hist, 0.5);
    let t = t.min(0.5 * (median + quantile(hist, BRIGHTEST_QUANTILE)));
    let t = t.max(median + 0.5 * min_contrast_grey);
    t.ceil().clamp(1.0, 255.0) as u8
}

/// Smallest grey level g with at least `q` of the pixels at or below it.
pub(crate) fn quantile(hist: &Histogram, q: f64) -> f64 {
    let total: u64 = hist.iter().map(|&c| u64::from(c)).sum();
    let target = (q * total as f64).ceil().max(1.0) as u64;
    let mut seen = 0u64;
    for (g, &c) in hist.iter().enumerate() {
        seen += u64::from(c);
        if seen >= target {
            return g as f64;
        }
    }
    255.0
}

/// Median absolute deviation from `median`, grey levels.
fn mad(hist: &Histogram, median: f64) -> f64 {
    let mut deviations = [0u32; 256];
    for (g, &c) in hist.iter().enumerate() {
        let d = (g as f64 - median).abs() as usize;
        deviations[d.min(255)] += c;
    }
    quantile(&deviations, 0.5)
}

fn mean_sigma(hist: &Histogram) -> (f64, f64) {
    let (mut n, mut s, mut s2) = (0.0, 0.0, 0.0);
    for (g, &c) in hist.iter().enumerate() {
        let (g, c) = (g as f64, f64::from(c));
        n += c;
        s += c * g;
        s2 += c * g * g;
    }
    if n == 0.0 {
        return (0.0, 0.0);
    }
    let mean = s / n;
    (mean, (s2 / n - mean * mean).max(0.0).sqrt())
}

/// The level g maximising w0 w1 (mu0 - mu1)^2 with class 0 = levels <= g.
fn otsu(hist: &Histogram) -> f64 {
    let total: f64 = hist.iter().map(|&c| f64::from(c)).sum();
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(g, &c)| g as f64 * f64::from(c))
        .sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let (mut best, mut best_g) = (-1.0, 0.0);
    for (g, &c) in hist.iter().enumerate() {
        w0 += f64::from(c);
        sum0 += g as f64 * f64::from(c);
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let d = sum0 / w0 - (sum_all - sum0) / w1;
        let between = w0 * w1 * d * d;
        if between > best {
            best = between;
            best_g = g as f64;
        }
    }
    best_g
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured table (uniform 60..=140) with 0.5 % of bright pixels.
    fn table_with_discs(disc_fraction: f64) -> Histogram {
        let mut hist = [0u32; 256];
        let n = 100_000.0;
        let bright = (disc_fraction * n) as u32;
        for bin in &mut hist[60..=140] {
            *bin = ((n - f64::from(bright)) / 81.0) as u32;
        }
        hist[230] = bright;
        hist
    }

    #[test]
    fn robust_sigma_separates_discs_from_texture_even_in_close_views() {
        for fraction in [0.005, 0.035, 0.1] {
            let t = level(
                &table_with_discs(fraction),
                Policy::RobustSigma { k: 3.0 },
                50.0,
            );
            assert!(t > 150 && t < 220, "fraction {fraction}: {t}");
        }
    }

    #[test]
    fn mean_sigma_rises_with_the_disc_fraction_but_stays_below_the_discs() {
        let far = level(&table_with_discs(0.005), Policy::MeanSigma { k: 3.0 }, 50.0);
        let near = level(&table_with_discs(0.2), Policy::MeanSigma { k: 3.0 }, 50.0);
        assert!(far > 150 && far < 220, "{far}");
        // The classic rule alone would pass 220 and lose close views.
        assert!(near > far && near < 230, "{near}");
    }

    #[test]
    fn dark_and_mid_grey_solids_do_not_lift_the_level_above_the_features() {
        // A close view in the cluttered scene: a dark body, mid-grey
        // obstacles, 3 % bright discs. The sigma rule alone lands above 255.
        let mut hist = [0u32; 256];
        for bin in &mut hist[55..=65] {
            *bin = 4_000;
        }
        for bin in &mut hist[115..=145] {
            *bin = 1_700;
        }
        hist[230] = 3_000;
        let t = level(&hist, Policy::RobustSigma { k: 3.0 }, 50.0);
        assert!(t > 145 && t < 230, "{t}");
    }

    #[test]
    fn otsu_splits_a_bimodal_histogram_between_the_modes() {
        let mut hist = [0u32; 256];
        hist[50] = 500;
        hist[200] = 400;
        let t = level(&hist, Policy::Otsu, 50.0);
        assert!(t > 50 && t <= 200, "{t}");
        // ...but on a textured table with small discs it cuts the texture.
        let t = level(&table_with_discs(0.005), Policy::Otsu, 0.0);
        assert!(t < 150, "{t}");
    }

    #[test]
    fn a_flat_table_puts_the_level_half_a_contrast_above_it() {
        let mut hist = [0u32; 256];
        hist[90] = 10_000;
        hist[230] = 100;
        assert_eq!(level(&hist, Policy::RobustSigma { k: 3.0 }, 50.0), 115);
    }

    #[test]
    fn a_black_frame_has_no_foreground() {
        let mut hist = [0u32; 256];
        hist[0] = 1000;
        for p in [Policy::RobustSigma { k: 4.0 }, Policy::Otsu] {
            assert!(level(&hist, p, 0.0) >= 1);
        }
    }
}

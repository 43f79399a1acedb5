//! The sensor: additive Gaussian pixel noise and 8-bit quantisation.
//!
//! Model: g = round(clamp(I + sigma n, 0, 255)) (to nearest, ties to even) with n ~ N(0, 1) independent
//! per pixel and frame; I is the noise-free (anti-aliased, blurred) grey
//! level. Signal-dependent shot noise, fixed-pattern noise and dark current
//! are not modelled: read noise dominates at these grey levels, and what the
//! tracker must cope with is a jittering threshold crossing. Rounding adds a
//! variance of 1/12 grey^2 on top of sigma^2.
//!
//! n is drawn by inverse-CDF sampling, n = Phi^-1(U), with U uniform on the
//! 2^16 midpoints (k + 1/2) / 2^16: four samples per 64-bit random word and
//! one table lookup each. The 16-bit U is far finer than the 8-bit output
//! (steps of 4e-5 sigma near the mean; the tails beyond 4.3 sigma,
//! probability 1.5e-5, fold onto the last level). The ziggurat of `rand_distr` cost 7 ms per 1024x768 frame on the
//! target machine, the table 1.5 ms.

use rand::rngs::SmallRng;
use rand::{RngCore, SeedableRng};

/// Entries of the quantile table (16-bit uniforms).
const LEVELS: usize = 1 << 16;

/// Noise source and quantiser. The random stream continues from frame to
/// frame, so a renderer started from the same seed repeats the same frames
/// (on one platform and `rand` version: `SmallRng` is not portable).
#[derive(Debug, Clone)]
pub(crate) struct Sensor {
    /// sigma Phi^-1((k + 1/2) / LEVELS), scaled to variance sigma^2; empty
    /// when the noise is off.
    quantiles_grey: Vec<f32>,
    rng: SmallRng,
    /// One row of noise samples.
    row: Vec<f32>,
}

impl Sensor {
    pub(crate) fn new(sigma_grey: f64, seed: u64, width: usize) -> Self {
        let quantiles_grey = if sigma_grey > 0.0 {
            let z: Vec<f64> = (0..LEVELS)
                .map(|k| inverse_normal_cdf((k as f64 + 0.5) / LEVELS as f64))
                .collect();
            // Unit variance exactly (the midpoint rule and the cut tails
            // leave it 1e-4 short); the mean is 0 by symmetry.
            let std = (z.iter().map(|v| v * v).sum::<f64>() / LEVELS as f64).sqrt();
            z.iter().map(|v| (sigma_grey * v / std) as f32).collect()
        } else {
            Vec::new()
        };
        Sensor {
            quantiles_grey,
            rng: SmallRng::seed_from_u64(seed),
            row: vec![0.0; width],
        }
    }

    /// Writes the 8-bit image of `radiance` times the lighting `gain` into
    /// `out` (same length, rows of the width given to `new`): the gain
    /// scales the light reaching the sensor, the noise is added after it.
    pub(crate) fn expose(&mut self, radiance: &[f32], gain: f32, out: &mut [u8]) {
        if self.quantiles_grey.is_empty() {
            for (o, r) in out.iter_mut().zip(radiance) {
                *o = quantise(r * gain);
            }
            return;
        }
        let width = self.row.len();
        for (out_row, radiance_row) in out.chunks_mut(width).zip(radiance.chunks(width)) {
            for four in self.row.chunks_mut(4) {
                let bits = self.rng.next_u64();
                for (k, n) in four.iter_mut().enumerate() {
                    *n = self.quantiles_grey[((bits >> (16 * k)) & 0xffff) as usize];
                }
            }
            for ((o, r), n) in out_row.iter_mut().zip(radiance_row).zip(&self.row) {
                *o = quantise(r * gain + n);
            }
        }
    }
}

/// 2^23: adding it to a float in [0, 2^23) leaves the value rounded to the
/// nearest integer (ties to even) in the low mantissa bits.
const ROUNDING_BIAS: f32 = 8_388_608.0;

/// Nearest 8-bit level, saturating; NaN becomes 0. The bit trick instead of
/// a saturating `as` cast lets the loop vectorise (0.4 instead of 1 ms per
/// frame here).
#[inline]
fn quantise(grey: f32) -> u8 {
    (grey.clamp(0.0, 255.0) + ROUNDING_BIAS).to_bits() as u8
}

/// Phi^-1(p) for p in (0, 1): P. J. Acklam's rational approximation,
/// relative error below 1.2e-9.
fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    const P_LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - P_LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_rounds_and_saturates() {
        assert_eq!(quantise(-3.0), 0);
        assert_eq!(quantise(0.49), 0);
        assert_eq!(quantise(0.51), 1);
        assert_eq!(quantise(254.6), 255);
        assert_eq!(quantise(300.0), 255);
        assert_eq!(quantise(f32::NAN), 0);
        assert_eq!(quantise(127.5), 128);
        assert_eq!(quantise(128.5), 128);
        assert_eq!(quantise(254.5), 254);
        assert_eq!(quantise(254.51), 255);
    }

    #[test]
    fn inverse_cdf_matches_tabulated_quantiles() {
        // (p, Phi^-1(p)) from standard tables.
        for (p, z) in [
            (0.5, 0.0),
            (0.841_344_746_068_543, 1.0),
            (0.975, 1.959_963_984_540_054),
            (0.001, -3.090_232_306_167_814),
            (0.02, -2.053_748_910_631_823),
            (1.0 - 1e-5, 4.264_890_793_922_602),
        ] {
            let got = inverse_normal_cdf(p);
            assert!(
                (got - z).abs() < 1e-8 * z.abs().max(1.0),
                "{p}: {got} vs {z}"
            );
        }
    }

    #[test]
    fn quantile_table_has_the_sigma_and_is_symmetric() {
        let sensor = Sensor::new(2.0, 1, 8);
        let q = &sensor.quantiles_grey;
        let var = q.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / q.len() as f64;
        assert!((var - 4.0).abs() < 1e-4, "{var}");
        assert!((q[0] + q[LEVELS - 1]).abs() < 1e-5 && q[0] < -8.0);
        assert!(q.windows(2).all(|w| w[0] < w[1]));
    }
}

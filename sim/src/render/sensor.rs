//! The sensor: additive Gaussian pixel noise and 8-bit quantisation.
//!
//! Model: g = clamp(round(I + sigma n), 0, 255) with n ~ N(0, 1) independent
//! per pixel and frame; I is the noise-free (anti-aliased, blurred) grey
//! level. Signal-dependent shot noise, fixed-pattern noise and dark current
//! are not modelled: at the grey levels used, read noise dominates, and what
//! the tracker must cope with is a jittering threshold crossing. Rounding
//! adds a variance of 1/12 grey^2 on top of sigma^2.

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// Noise source and quantiser; the random stream continues from frame to
/// frame, so a renderer started from the same seed repeats the same frames.
#[derive(Debug, Clone)]
pub(crate) struct Sensor {
    sigma_grey: f32,
    rng: SmallRng,
}

impl Sensor {
    pub(crate) fn new(sigma_grey: f64, seed: u64) -> Self {
        Sensor {
            sigma_grey: sigma_grey as f32,
            rng: SmallRng::seed_from_u64(seed),
        }
    }

    /// Writes the 8-bit image of `radiance` into `out` (same length).
    pub(crate) fn expose(&mut self, radiance: &[f32], out: &mut [u8]) {
        if self.sigma_grey > 0.0 {
            let sigma = self.sigma_grey;
            for (o, r) in out.iter_mut().zip(radiance) {
                let n: f32 = self.rng.sample(StandardNormal);
                *o = quantise(r + sigma * n);
            }
        } else {
            for (o, r) in out.iter_mut().zip(radiance) {
                *o = quantise(*r);
            }
        }
    }
}

/// Nearest 8-bit level, saturating; NaN becomes 0.
#[inline]
fn quantise(grey: f32) -> u8 {
    (grey.clamp(0.0, 255.0) + 0.5) as u8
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
    }
}

//! The table background around a blob, from the pixels of a ring just
//! outside it: a least-squares plane (refitted without outliers), plus a
//! per-direction correction of what the plane misses.

use nalgebra::{Matrix3, Vector3};

use crate::threshold::quantile;

/// One ring or edge pixel relative to the blob's binary centroid.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample {
    pub du: f32,
    pub dv: f32,
    /// Normalised radius (1 on the half-contrast edge).
    pub s: f32,
    pub grey: f32,
}

/// The background model: b(du, dv, s) = plane + sector correction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Background {
    plane: Plane,
    sectors: Sectors,
}

impl Background {
    /// From the ring samples; `None` when the ring is empty.
    pub fn fit(ring: &[Sample], perimeter_px: f64) -> Option<Background> {
        let plane = fit_plane(ring).or_else(|| flat(ring))?;
        let (plane, limit) = refit_robust(ring, plane);
        let sectors = Sectors::of(ring, &plane, limit, perimeter_px);
        Some(Background { plane, sectors })
    }

    pub fn at(&self, du: f64, dv: f64, s: f64) -> f64 {
        self.plane.at(du, dv) + self.sectors.at(du, dv, s)
    }

    /// The plane alone (away from the ring).
    pub fn plane_at(&self, du: f64, dv: f64) -> f64 {
        self.plane.at(du, dv)
    }
}

/// Table grey b = c0 + c1 du + c2 dv around the blob.
#[derive(Debug, Clone, Copy)]
struct Plane([f64; 3]);

impl Plane {
    fn at(&self, du: f64, dv: f64) -> f64 {
        self.0[0] + self.0[1] * du + self.0[2] * dv
    }
}

/// Least squares over `samples` accepted by `keep`; `None` when too few
/// or degenerate (e.g. a ring cut away by the frame edge on one side only
/// still fits; a ring of one row does not).
fn fit_plane_where(samples: &[Sample], keep: impl Fn(&Sample) -> bool) -> Option<Plane> {
    // Normal equations as scalar sums (a 3x3 outer product per pixel costs
    // more than the rest of the centroid).
    let [mut n, mut su, mut sv, mut suu, mut suv, mut svv] = [0.0f64; 6];
    let [mut sg, mut sug, mut svg] = [0.0f64; 3];
    for s in samples.iter().filter(|s| keep(s)) {
        let (u, v, g) = (f64::from(s.du), f64::from(s.dv), f64::from(s.grey));
        n += 1.0;
        su += u;
        sv += v;
        suu += u * u;
        suv += u * v;
        svv += v * v;
        sg += g;
        sug += u * g;
        svg += v * g;
    }
    if n < 12.0 {
        return None;
    }
    #[rustfmt::skip]
    let normal = Matrix3::new(
        n, su, sv,
        su, suu, suv,
        sv, suv, svv,
    );
    let c = normal.lu().solve(&Vector3::new(sg, sug, svg))?;
    c.iter()
        .all(|v| v.is_finite())
        .then_some(Plane([c[0], c[1], c[2]]))
}

fn fit_plane(samples: &[Sample]) -> Option<Plane> {
    fit_plane_where(samples, |_| true)
}

/// The median of the ring as a flat background, when a plane is not
/// determined.
fn flat(samples: &[Sample]) -> Option<Plane> {
    let mut hist = [0u32; 256];
    for s in samples {
        hist[s.grey as usize] += 1;
    }
    (!samples.is_empty()).then(|| Plane([quantile(&hist, 0.5), 0.0, 0.0]))
}

fn residual(plane: &Plane, s: &Sample) -> f64 {
    f64::from(s.grey) - plane.at(f64::from(s.du), f64::from(s.dv))
}

/// Refit without the ring pixels more than 3 robust sigmas (1.4826 MAD,
/// at least 2 grey levels) off the first plane: the anti-aliased rim of a
/// nearby blob or a texture speck must not tilt the background. Returns the
/// plane and the outlier limit, grey levels.
fn refit_robust(samples: &[Sample], plane: Plane) -> (Plane, f64) {
    let mut hist = [0u32; 256];
    for s in samples {
        hist[(residual(&plane, s).abs() as usize).min(255)] += 1;
    }
    let limit = (3.0 * 1.4826 * (quantile(&hist, 0.5) + 0.5)).max(2.0);
    // Usually nothing is that far off: then the first plane stands.
    let first_out = (limit.floor() as usize).min(256);
    if hist[first_out..].iter().all(|&c| c == 0) {
        return (plane, limit);
    }
    let refit = fit_plane_where(samples, |s| residual(&plane, s).abs() <= limit);
    (refit.unwrap_or(plane), limit)
}

/// Most angular sectors of the background correction.
const MAX_SECTORS: usize = 32;

/// What the plane misses of the table around the blob, by direction: in
/// each angular sector a line in the normalised radius fitted to the ring
/// residuals, extrapolated inwards over the few pixels to the rim band.
/// Texture finer than the blob (its structure is 10-40 px) is not a plane
/// across a large disc, and an error of the background in the rim band moves
/// the centroid in proportion to its first angular harmonic.
#[derive(Debug, Clone, Copy)]
struct Sectors {
    count: usize,
    /// Residual at `s_ref` and its slope per unit of s.
    mean: [f64; MAX_SECTORS],
    slope: [f64; MAX_SECTORS],
    s_ref: f64,
}

impl Sectors {
    /// About one sector per 6 px of edge, 8 to 32.
    fn of(ring: &[Sample], plane: &Plane, limit: f64, perimeter_px: f64) -> Sectors {
        let count = ((perimeter_px / 6.0).round() as usize).clamp(8, MAX_SECTORS);
        let mut out = Sectors {
            count,
            mean: [0.0; MAX_SECTORS],
            slope: [0.0; MAX_SECTORS],
            s_ref: 0.0,
        };
        // Per sector: n, sum s, sum r, sum s^2, sum s r (one pass; s spans
        // ~0.1-0.5 around ~1.2, well conditioned in f64).
        let mut acc = [[0.0f64; 5]; MAX_SECTORS];
        let (mut n_all, mut s_all) = (0.0, 0.0);
        for s in ring {
            let r = residual(plane, s);
            if r.abs() > limit {
                continue;
            }
            let x = f64::from(s.s);
            let a = &mut acc[sector(f64::from(s.du), f64::from(s.dv), count)];
            a[0] += 1.0;
            a[1] += x;
            a[2] += r;
            a[3] += x * x;
            a[4] += x * r;
            n_all += 1.0;
            s_all += x;
        }
        if n_all == 0.0 {
            return out;
        }
        out.s_ref = s_all / n_all;
        let s_ref = out.s_ref;
        // Line r = mean + slope (s - s_ref); flat with too few pixels.
        let fit = |a: &[f64; 5]| {
            let var = a[3] * a[0] - a[1] * a[1];
            let slope = if a[0] >= 6.0 && var > 1e-12 {
                (a[4] * a[0] - a[1] * a[2]) / var
            } else {
                0.0
            };
            ((a[2] - slope * a[1]) / a[0] + slope * s_ref, slope)
        };
        for k in 0..count {
            // An empty sector (ring cut by the frame or by another blob)
            // takes the nearest filled one.
            let j = (0..count)
                .flat_map(|d| [(k + d) % count, (k + count - d) % count])
                .find(|&j| acc[j][0] > 0.0);
            if let Some(j) = j {
                (out.mean[k], out.slope[k]) = fit(&acc[j]);
            }
        }
        out
    }

    /// Correction at offset (du, dv) and normalised radius s, linear between
    /// sector centres.
    fn at(&self, du: f64, dv: f64, s: f64) -> f64 {
        if du == 0.0 && dv == 0.0 {
            return 0.0;
        }
        let t = diamond_angle(du, dv) / 4.0 * self.count as f64 - 0.5;
        let base = t.floor();
        let frac = t - base;
        let i0 = (base as isize).rem_euclid(self.count as isize) as usize;
        let i1 = (i0 + 1) % self.count;
        let x = s - self.s_ref;
        let value = |i: usize| self.mean[i] + self.slope[i] * x;
        (1.0 - frac) * value(i0) + frac * value(i1)
    }
}

fn sector(du: f64, dv: f64, count: usize) -> usize {
    ((diamond_angle(du, dv) / 4.0 * count as f64) as usize).min(count - 1)
}

/// A monotonic stand-in for atan2 in [0, 4) (0 along +u, 1 along +v, ...):
/// one division instead of a transcendental per pixel.
fn diamond_angle(du: f64, dv: f64) -> f64 {
    if dv >= 0.0 {
        if du >= 0.0 {
            dv / (du + dv)
        } else {
            1.0 - du / (dv - du)
        }
    } else if du < 0.0 {
        2.0 - dv / (-du - dv)
    } else {
        3.0 + du / (du - dv)
    }
}

//! Adaptive gains for the camera's field of view (thesis 4.2.3-4.2.4): the
//! bell curve f(x) of eq. 4.21 and the diagonal D_adaptive of eq. 4.20.
//!
//! # The bell curve (eq. 4.21, reconstructed)
//!
//! The printed formula is garbled in the text; its intended form is
//!
//! f(x) = exp(-(x - x_mid)^(2n) / ((x - x_min)^m (x_max - x)^m)) on
//! (x_min, x_max), 0 elsewhere, x_mid = (x_min + x_max) / 2,
//!
//! so f(x_mid) = 1, f -> 0 at both bounds, f is symmetric about x_mid, smooth
//! inside and continuous everywhere (for m, n >= 1), with 0 <= f <= 1.
//!
//! NORMALISATION: x is first mapped to t = (x - x_mid) / w in [-1, 1], w the
//! half-width, and f = exp(-t^(2n) / ((1 + t)^m (1 - t)^m)). The printed
//! ratio on pixels equals the normalised one times w^(2(n - m)): for m = n
//! (the thesis's m = n = 5, 4.5.3) the two are identical, whatever the image
//! size. For m != n the printed shape would depend on the image size in
//! pixels (a factor 512^2 per unit of n - m on a 1024 px image); normalised,
//! it depends on m and n only. It also keeps every power in [0, 1] (no
//! overflow of (x - x_mid)^(2n) in pixels for large n), and at the bounds the
//! denominator underflows to 0, giving exp(-inf) = 0, never NaN.
//!
//! With m = n = 5, f = exp(-(t^2 / (1 - t^2))^5): 0.99 at |t| = 0.53, 0.5 at
//! |t| = 0.69, 0.01 at |t| = 0.76; the penalty region is the outer quarter of
//! each half of the range. A region of interest narrower or wider than the
//! image moves it.
//!
//! # D_adaptive (eq. 4.20)
//!
//! D = diag(1, f_u(u), f_u(u) f_v(v), f_u(u) f_v(v) I_3) on
//! [e_x, e_y, e_z, theta r], as printed: x translation is never attenuated,
//! y translation only while u nears its border, approach along z and all
//! rotation while either does. This is the hierarchy of 4.2.4: near the border
//! rotation and approach freeze, and the translation that moves the violated
//! image coordinate stays active (x for u, x and y for v), bringing the
//! object back; with the camera-frame error (`ErrorFrame::Camera`, thesis
//! task 3) e_x and e_y are exactly the object's lateral offsets in the
//! current camera, so that translation recentres the image. D is diagonal with
//! entries in [0, 1], so it never changes the sign of an eigenvalue of the
//! loop (4.2.4).
//!
//! # Which (u, v)
//!
//! Eq. 4.20 reads "the pixel coordinates (u, v) of the object's center"
//! (4.2.3, "of the target frame" in 4.2.4); 4.5.3 has the gains "capture the
//! violating image point as it enters into the high penalty region ... prior
//! to its exit". Both are here, always from the MEASURED features, never
//! from a projection through the pose estimate: what must stay in view is
//! the image, and in the thesis's third task it is a poor estimate that takes
//! the object out of it (4.5.1).
//!
//! - [`FovPoint::Centre`], the default: (u, v) the centroid of the measured
//!   features, eq. 4.20 as printed. It lets the task converge wherever the
//!   taught view puts the features, but an object as large in the image as
//!   the conrod near its pre-grasp view (560 px across a 1024 px image)
//!   loses its ends long before its centre nears the border: it does not
//!   engage in the FOV test, where plain PBVS loses features by 90 px.
//! - [`FovPoint::EveryFeature`]: the curve at every measured feature, the
//!   smallest factor per axis, f_u = min_i f(u_i). It keeps every feature in
//!   view (98 px margin in the FOV test), at a price: a taught view with a
//!   feature inside the penalty region freezes approach and rotation near
//!   the goal (the conrod scenario's reference has one 43 px from the
//!   border: the run halts 31 px RMS short of it), and so does a task whose
//!   image path must pass near the border (the half turn at the pre-grasp
//!   distance), as 4.2.4 warns ("visual servoing may be brought to a halt").
//!
//! No measured feature counts as outside: f = 0.

use common::camera::CameraIntrinsics;
use nalgebra::Vector6;

use crate::PbvsError;

/// The shape parameters of eq. 4.21 (integers >= 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BellCurve {
    /// Exponent m of the border terms: larger = steeper fall at the bounds.
    pub m: u32,
    /// Exponent n (2n on the distance from the middle): larger = flatter top.
    pub n: u32,
}

impl BellCurve {
    /// m = n = 5 (thesis 4.5.3).
    pub const THESIS: Self = Self { m: 5, n: 5 };
    /// Largest m and n accepted (`powi` takes an i32; beyond this the curve
    /// is a box to within rounding anyway).
    pub const MAX_EXPONENT: u32 = 1000;

    /// m, n >= 1 (with m = 0 f does not vanish at the bounds, with n = 0
    /// f(x_mid) = exp(-1)), and small enough for `powi`.
    pub fn validate(&self) -> Result<(), PbvsError> {
        for (field, value) in [("bell curve m", self.m), ("bell curve n", self.n)] {
            if !(1..=Self::MAX_EXPONENT).contains(&value) {
                return Err(PbvsError::InvalidGain {
                    field,
                    value: f64::from(value),
                    expected: "an integer in [1, 1000]",
                });
            }
        }
        Ok(())
    }

    /// f at the normalised t = (x - x_mid) / half-width: in (0, 1] for
    /// t in (-1, 1), 0 elsewhere and for NaN.
    pub fn at_normalised(&self, t: f64) -> f64 {
        if t.is_nan() || t <= -1.0 || t >= 1.0 {
            return 0.0;
        }
        let numerator = t.powi(2 * self.n as i32);
        // (1 + t)(1 - t) rather than 1 - t^2: accurate next to the bounds.
        let denominator = ((1.0 + t) * (1.0 - t)).powi(self.m as i32);
        if denominator <= 0.0 {
            return 0.0;
        }
        (-numerator / denominator).exp()
    }

    /// f(x) of eq. 4.21 over (x_min, x_max), through the normalised form.
    pub fn at(&self, x: f64, x_min: f64, x_max: f64) -> f64 {
        let half_width = 0.5 * (x_max - x_min);
        if !(half_width > 0.0 && half_width.is_finite()) {
            return 0.0;
        }
        self.at_normalised((x - 0.5 * (x_min + x_max)) / half_width)
    }
}

/// D = diag(1, f_u, f_u f_v, f_u f_v, f_u f_v, f_u f_v) of eq. 4.20.
pub fn d_adaptive(f_u: f64, f_v: f64) -> Vector6<f64> {
    let both = f_u * f_v;
    Vector6::new(1.0, f_u, both, both, both, both)
}

/// Which image positions the bell curve is applied to (see the module
/// documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FovPoint {
    /// (u, v) of the object's centre, the centroid of the measured features
    /// (eq. 4.20 as printed).
    #[default]
    Centre,
    /// f_u = min_i f(u_i), f_v = min_i f(v_i) over the measured features
    /// ("the violating image point", 4.5.3).
    EveryFeature,
}

/// The adaptive gains: bell curve and the pixel ranges it spans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveGains {
    /// Off: D = I (the constant-gain law, eq. 4.18).
    pub enabled: bool,
    pub curve: BellCurve,
    /// Where (u, v) comes from.
    pub point: FovPoint,
    /// (u_min, u_max) of eq. 4.21, px: the image width or a region of interest.
    pub u_range_px: [f64; 2],
    /// (v_min, v_max), px.
    pub v_range_px: [f64; 2],
}

impl AdaptiveGains {
    /// On, over the whole sensor: u in [0, width], v in [0, height] px (the
    /// camera model's visible range is [0, width) x [0, height)), at the
    /// object's centre.
    pub fn for_image(camera: &CameraIntrinsics, curve: BellCurve) -> Self {
        Self {
            enabled: true,
            curve,
            point: FovPoint::Centre,
            u_range_px: [0.0, f64::from(camera.width_px)],
            v_range_px: [0.0, f64::from(camera.height_px)],
        }
    }

    /// The same gains switched off (D = I).
    pub fn off(self) -> Self {
        Self {
            enabled: false,
            ..self
        }
    }

    pub fn validate(&self) -> Result<(), PbvsError> {
        self.curve.validate()?;
        for (field, [lo, hi]) in [
            ("adaptive u_range_px", self.u_range_px),
            ("adaptive v_range_px", self.v_range_px),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(PbvsError::InvalidGain {
                    field,
                    value: hi - lo,
                    expected: "finite bounds with min < max",
                });
            }
        }
        Ok(())
    }

    /// (f_u(u), f_v(v)) at a pixel: (1, 1) when off, 0 outside the ranges
    /// or for a non-finite pixel.
    pub fn factors_at(&self, uv_px: [f64; 2]) -> [f64; 2] {
        if !self.enabled {
            return [1.0, 1.0];
        }
        let [u_min, u_max] = self.u_range_px;
        let [v_min, v_max] = self.v_range_px;
        [
            self.curve.at(uv_px[0], u_min, u_max),
            self.curve.at(uv_px[1], v_min, v_max),
        ]
    }

    /// (f_u, f_v) for the measured features (one per model point, `None`
    /// if lost) by [`Self::point`]: (1, 1) when off, (0, 0) with no finite
    /// feature.
    pub fn factors(&self, measured_px: &[Option<[f64; 2]>]) -> [f64; 2] {
        if !self.enabled {
            return [1.0, 1.0];
        }
        let seen: Vec<[f64; 2]> = measured_px
            .iter()
            .flatten()
            .filter(|uv| uv.iter().all(|c| c.is_finite()))
            .copied()
            .collect();
        match self.point {
            FovPoint::Centre => image_centroid(&seen).map_or([0.0, 0.0], |c| self.factors_at(c)),
            FovPoint::EveryFeature if seen.is_empty() => [0.0, 0.0],
            FovPoint::EveryFeature => seen.iter().fold([1.0, 1.0], |[fu, fv], uv| {
                let [a, b] = self.factors_at(*uv);
                [fu.min(a), fv.min(b)]
            }),
        }
    }

    /// The diagonal of D_adaptive (eq. 4.20) for the measured features; all
    /// ones when off.
    pub fn diagonal(&self, measured_px: &[Option<[f64; 2]>]) -> Vector6<f64> {
        let [f_u, f_v] = self.factors(measured_px);
        d_adaptive(f_u, f_v)
    }
}

/// The centroid of some pixels, `None` for none.
pub fn image_centroid(pixels: &[[f64; 2]]) -> Option<[f64; 2]> {
    if pixels.is_empty() {
        return None;
    }
    let n = pixels.len() as f64;
    let (su, sv) = pixels
        .iter()
        .fold((0.0, 0.0), |(su, sv), [u, v]| (su + u, sv + v));
    Some([su / n, sv / n])
}

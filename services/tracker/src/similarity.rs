//! 2-D similarity transforms (scale, rotation about the optical axis,
//! translation): how the rough model's projected pattern differs from the
//! image to first order when the object pose is centimetres and tens of
//! degrees off (thesis 6.9: rough Rz(90) against a true ~Rz(135)).

/// uv' = scale R(rotation) uv + translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    pub scale: f64,
    pub rotation_rad: f64,
    pub translation_px: [f64; 2],
}

impl Similarity {
    pub const IDENTITY: Similarity = Similarity {
        scale: 1.0,
        rotation_rad: 0.0,
        translation_px: [0.0, 0.0],
    };

    /// Scale and rotation about the origin, then the translation that takes
    /// the mean of `from` onto the mean of `to` (the mean offset between the
    /// two point sets is removed).
    pub fn aligning_means(
        scale: f64,
        rotation_rad: f64,
        from: &[[f64; 2]],
        to: &[[f64; 2]],
    ) -> Similarity {
        let linear = Similarity {
            scale,
            rotation_rad,
            translation_px: [0.0, 0.0],
        };
        let (a, b) = (linear.apply(mean(from)), mean(to));
        Similarity {
            translation_px: [b[0] - a[0], b[1] - a[1]],
            ..linear
        }
    }

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.rotation_rad.sin_cos();
        let [tx, ty] = self.translation_px;
        [
            self.scale * (c * p[0] - s * p[1]) + tx,
            self.scale * (s * p[0] + c * p[1]) + ty,
        ]
    }

    /// Least-squares fit of `to[i] ~ T(from[i])` without reflection (closed
    /// form in 2-D). One pair gives a translation; none gives `None`; pairs
    /// that all coincide also give a translation.
    pub fn fit(from: &[[f64; 2]], to: &[[f64; 2]]) -> Option<Similarity> {
        let n = from.len().min(to.len());
        if n == 0 {
            return None;
        }
        let (from, to) = (&from[..n], &to[..n]);
        let (mf, mt) = (mean(from), mean(to));
        let (mut a, mut b, mut spread) = (0.0, 0.0, 0.0);
        for (p, q) in from.iter().zip(to) {
            let (x, y) = (p[0] - mf[0], p[1] - mf[1]);
            let (u, v) = (q[0] - mt[0], q[1] - mt[1]);
            a += x * u + y * v;
            b += x * v - y * u;
            spread += x * x + y * y;
        }
        let (scale, rotation_rad) = if spread > 1e-9 && a.hypot(b) > 1e-12 {
            (a.hypot(b) / spread, b.atan2(a))
        } else {
            (1.0, 0.0)
        };
        Some(Similarity::aligning_means(
            scale,
            rotation_rad,
            &[mf],
            &[mt],
        ))
    }
}

/// Mean point; the origin for an empty set.
pub(crate) fn mean(points: &[[f64; 2]]) -> [f64; 2] {
    if points.is_empty() {
        return [0.0, 0.0];
    }
    let n = points.len() as f64;
    let (su, sv) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
    [su / n, sv / n]
}

/// RMS distance of the points from their mean, px.
pub(crate) fn spread(points: &[[f64; 2]]) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let m = mean(points);
    let s: f64 = points
        .iter()
        .map(|p| (p[0] - m[0]).powi(2) + (p[1] - m[1]).powi(2))
        .sum();
    (s / points.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_known_transform() {
        let truth = Similarity {
            scale: 1.3,
            rotation_rad: 0.8,
            translation_px: [40.0, -12.0],
        };
        let from = [[0.0, 0.0], [100.0, 0.0], [30.0, 80.0], [-20.0, 50.0]];
        let to: Vec<_> = from.iter().map(|&p| truth.apply(p)).collect();
        let t = Similarity::fit(&from, &to).expect("fit");
        assert!((t.scale - 1.3).abs() < 1e-12 && (t.rotation_rad - 0.8).abs() < 1e-12);
        assert!((t.translation_px[0] - 40.0).abs() < 1e-9, "{t:?}");
    }

    #[test]
    fn a_mirror_image_is_not_fitted_by_a_reflection() {
        let from = [[0.0, 0.0], [100.0, 0.0], [0.0, 50.0]];
        let to = [[0.0, 0.0], [100.0, 0.0], [0.0, -50.0]];
        let t = Similarity::fit(&from, &to).expect("fit");
        let worst = from
            .iter()
            .zip(&to)
            .map(|(p, q)| {
                let r = t.apply(*p);
                (r[0] - q[0]).hypot(r[1] - q[1])
            })
            .fold(0.0, f64::max);
        assert!(worst > 10.0, "{worst}");
    }

    #[test]
    fn one_pair_gives_a_translation() {
        let t = Similarity::fit(&[[1.0, 2.0]], &[[4.0, 6.0]]).expect("fit");
        assert_eq!(t.apply([1.0, 2.0]), [4.0, 6.0]);
        assert_eq!(t.scale, 1.0);
        assert!(Similarity::fit(&[], &[]).is_none());
    }
}

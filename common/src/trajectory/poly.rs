//! Real polynomials of degree <= 5 on an interval: evaluation, derivative and
//! isolation of every sign-changing real root.
//!
//! Why this method (and not a grid or a companion matrix): the extrema of a
//! quintic segment are needed exactly, because the safety layer rejects a
//! command on them. Root isolation by recursion on the derivative is exact in
//! structure: the real roots of `p'` split the interval into pieces on which
//! `p` is monotone, so each piece holds at most one root of `p`, detected by
//! a sign change and refined by safeguarded Newton. No grid can step over a
//! pair of close roots, and no eigenvalue solver (not in std) is needed. A
//! root of even multiplicity (no sign change) may be missed, which is
//! harmless for extrema: it is an inflection of the integral, not an extremum.

/// Highest degree handled (a quintic).
pub const MAX_DEGREE: usize = 5;

/// Roots of a degree-`d` polynomial found by [`Poly::roots_in`] number at most
/// `2d - 1` (one per monotone piece plus the right end), 9 for `d = 5`; two
/// more slots let a caller append candidate points.
const ROOT_CAPACITY: usize = 12;

/// `c[0] + c[1] x + ... + c[5] x^5`; unused high coefficients are zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly {
    /// Coefficients in ascending powers.
    pub c: [f64; MAX_DEGREE + 1],
}

/// A short, sorted list of roots, stored inline (no heap in the 1 kHz loop).
#[derive(Debug, Clone, Copy)]
pub struct Roots {
    buf: [f64; ROOT_CAPACITY],
    len: usize,
}

impl Roots {
    fn new() -> Self {
        Self {
            buf: [0.0; ROOT_CAPACITY],
            len: 0,
        }
    }

    /// Appends `x` unless it repeats the last entry (a root found as the
    /// right end of one piece and the left end of the next). Public so a
    /// caller can add candidate points; the order is then the caller's.
    pub fn push(&mut self, x: f64) {
        if self.len > 0 && self.buf[self.len - 1] == x {
            return;
        }
        // The capacity bound above makes overflow impossible for degree <= 5.
        if self.len < ROOT_CAPACITY {
            self.buf[self.len] = x;
            self.len += 1;
        }
    }

    /// The roots, ascending as found by [`Poly::roots_in`].
    pub fn as_slice(&self) -> &[f64] {
        &self.buf[..self.len]
    }
}

impl Poly {
    /// A polynomial from ascending coefficients.
    pub fn new(c: [f64; MAX_DEGREE + 1]) -> Self {
        Self { c }
    }

    /// Index of the highest non-zero coefficient (0 for a constant).
    pub fn degree(&self) -> usize {
        self.c.iter().rposition(|&ci| ci != 0.0).unwrap_or(0)
    }

    /// Value at `x` (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
    }

    /// The derivative polynomial.
    pub fn derivative(&self) -> Self {
        let mut d = [0.0; MAX_DEGREE + 1];
        for (k, dk) in d.iter_mut().enumerate().take(MAX_DEGREE) {
            *dk = self.c[k + 1] * (k + 1) as f64;
        }
        Self { c: d }
    }

    /// Every real root in `[lo, hi]` at which the polynomial changes sign or
    /// is exactly zero at a piece boundary, ascending.
    pub fn roots_in(&self, lo: f64, hi: f64) -> Roots {
        let mut out = Roots::new();
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return out;
        }
        match self.degree() {
            // A constant has no isolated roots (an identically zero one has
            // no extremum either).
            0 => {}
            1 => {
                let x = -self.c[0] / self.c[1];
                if x >= lo && x <= hi {
                    out.push(x);
                }
            }
            _ => {
                let d = self.derivative();
                let crit = d.roots_in(lo, hi);
                let mut a = lo;
                let mut fa = self.eval(a);
                if fa == 0.0 {
                    out.push(a);
                }
                for &b in crit.as_slice().iter().chain(std::iter::once(&hi)) {
                    if b <= a {
                        continue;
                    }
                    let fb = self.eval(b);
                    if fb == 0.0 {
                        out.push(b);
                    } else if fa != 0.0 && (fa < 0.0) != (fb < 0.0) {
                        out.push(self.refine(&d, a, b, fa));
                    }
                    a = b;
                    fa = fb;
                }
            }
        }
        out
    }

    /// Root in `(a, b)` given a sign change, `fa = p(a)`. Safeguarded Newton
    /// (Numerical Recipes' `rtsafe`): a Newton step is taken only when it
    /// stays inside the bracket and shrinks fast enough, else bisection, so
    /// convergence is guaranteed and usually quadratic.
    fn refine(&self, d: &Self, a: f64, b: f64, fa: f64) -> f64 {
        // Orient so that p(lo_x) < 0 < p(hi_x).
        let (mut neg, mut pos) = if fa < 0.0 { (a, b) } else { (b, a) };
        let mut x = 0.5 * (a + b);
        let mut dx_old = (b - a).abs();
        let mut dx = dx_old;
        for _ in 0..200 {
            let f = self.eval(x);
            if f == 0.0 {
                return x;
            }
            if f < 0.0 {
                neg = x;
            } else {
                pos = x;
            }
            let df = d.eval(x);
            let newton_ok = df != 0.0 && {
                let xn = x - f / df;
                (xn - neg) * (xn - pos) < 0.0 && (2.0 * f).abs() <= (dx_old * df).abs()
            };
            dx_old = dx;
            if newton_ok {
                dx = f / df;
                x -= dx;
            } else {
                dx = 0.5 * (pos - neg);
                x = neg + dx;
            }
            let tol = 4.0 * f64::EPSILON * (1.0 + x.abs());
            if dx.abs() <= tol || (pos - neg).abs() <= tol {
                return x;
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Polynomial with the given roots times `scale`, ascending coefficients.
    fn from_roots(roots: &[f64], scale: f64) -> Poly {
        let mut c = [0.0; MAX_DEGREE + 1];
        c[0] = scale;
        for (n, &r) in roots.iter().enumerate() {
            // Multiply by (x - r).
            for k in (0..=n + 1).rev() {
                let lower = if k > 0 { c[k - 1] } else { 0.0 };
                c[k] = lower - r * c[k];
            }
        }
        Poly::new(c)
    }

    #[test]
    fn finds_all_simple_roots_of_a_quintic() {
        let want = [0.05, 0.2, 0.21, 0.6, 0.95];
        let p = from_roots(&want, -3.0);
        let got = p.roots_in(0.0, 1.0);
        assert_eq!(got.as_slice().len(), 5, "{:?}", got.as_slice());
        for (g, w) in got.as_slice().iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{g} vs {w}");
        }
    }

    #[test]
    fn ignores_roots_outside_and_handles_low_degree() {
        let p = from_roots(&[-0.5, 0.3, 1.7], 1.0);
        let r = p.roots_in(0.0, 1.0);
        assert_eq!(r.as_slice().len(), 1);
        assert!((r.as_slice()[0] - 0.3).abs() < 1e-13);
        assert!(
            Poly::new([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
                .roots_in(0.0, 1.0)
                .as_slice()
                .is_empty()
        );
        let lin = Poly::new([-0.25, 1.0, 0.0, 0.0, 0.0, 0.0]).roots_in(0.0, 1.0);
        assert_eq!(lin.as_slice(), &[0.25]);
    }

    #[test]
    fn root_at_the_interval_end_is_reported_once() {
        let p = from_roots(&[0.0, 0.5, 1.0], 2.0);
        let r = p.roots_in(0.0, 1.0);
        assert_eq!(r.as_slice().len(), 3, "{:?}", r.as_slice());
    }
}

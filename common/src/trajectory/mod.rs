//! Quintic polynomial segments for six joints (docs/DESIGN.md §7 (joint server), thesis 6.9.1).
//!
//! A segment joins a start state (q0, qd0, qdd0) to an end state
//! (q1, qd1, qdd1) over a duration `T`. A new setpoint starts a new segment
//! from the current *reference* state, so the reference stays continuous to
//! the second derivative however often setpoints arrive.
//!
//! Numerics: each joint is stored in normalised time `s = t / T` as
//! `q(s) = q0 + P(s)` with `P(s) = b1 s + ... + b5 s^5`, `b_k = c_k T^k`.
//! The `b_k` are of the size of the motion (rad), whatever `T` is, so the
//! polynomial is well conditioned; `qd = P'(s) / T`, `qdd = P''(s) / T^2`.
//! A second expansion around the end serves the second half (see `Axis`).

mod command;
pub mod poly;
mod rest_to_rest;
pub mod stopping;

pub use command::{
    CommandLimits, SegmentCommand, VELOCITY_HEADROOM, blend_target_rad, stop_command,
    velocity_command,
};
pub use rest_to_rest::rest_to_rest_command;

use crate::msg::JOINTS;
use poly::Poly;

/// Reference state of the six joints at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointRef {
    /// Positions, rad.
    pub q: [f64; JOINTS],
    /// Velocities, rad/s.
    pub qd: [f64; JOINTS],
    /// Accelerations, rad/s^2.
    pub qdd: [f64; JOINTS],
}

impl JointRef {
    /// At rest at `q_rad`.
    pub fn at_rest(q_rad: [f64; JOINTS]) -> Self {
        Self {
            q: q_rad,
            qd: [0.0; JOINTS],
            qdd: [0.0; JOINTS],
        }
    }

    /// Where a controller that stops should command the arm: the point a
    /// quintic from this state reaches at rest after `duration_s` with no
    /// reversal, q + qd T/2 + qdd T^2/12 (the minimum-jerk stopping point).
    /// A controller sends it once (velocity 0) and then stops commanding.
    pub fn stopping_point_rad(&self, duration_s: f64) -> [f64; JOINTS] {
        let t = duration_s.max(0.0);
        core::array::from_fn(|j| self.q[j] + self.qd[j] * t / 2.0 + self.qdd[j] * t * t / 12.0)
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.q
            .iter()
            .chain(&self.qd)
            .chain(&self.qdd)
            .all(|x| x.is_finite())
    }
}

/// Exact extrema of a segment over `[0, T]`, per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extrema {
    /// Lowest position reached, rad.
    pub q_min_rad: [f64; JOINTS],
    /// Highest position reached, rad.
    pub q_max_rad: [f64; JOINTS],
    /// Largest |velocity|, rad/s.
    pub qd_abs_max_rad_s: [f64; JOINTS],
    /// Largest |acceleration|, rad/s^2.
    pub qdd_abs_max_rad_s2: [f64; JOINTS],
}

/// One half of a joint's segment: `P(s)` with `P(0) = 0` around one end,
/// and its derivatives, kept to avoid recomputing them per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Half {
    p: Poly,
    dp: Poly,
    ddp: Poly,
    dddp: Poly,
}

impl Half {
    /// Hermite quintic in `s in [0, 1]` from state `a` (at s = 0) to state
    /// `b` (at s = 1), relative to `a.0`; states are (q, qd, qdd) in the
    /// time unit in which the duration is `t`.
    fn new(a: (f64, f64, f64), b: (f64, f64, f64), t: f64) -> Self {
        let h = b.0 - a.0;
        let (v0, v1) = (a.1 * t, b.1 * t);
        let (a0, a1) = (a.2 * t * t, b.2 * t * t);
        // Standard quintic boundary-value solution, written in s = t / T.
        let b3 = 10.0 * h - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
        let b4 = -15.0 * h + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
        let b5 = 6.0 * h - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
        let p = Poly::new([0.0, v0, 0.5 * a0, b3, b4, b5]);
        let dp = p.derivative();
        let ddp = dp.derivative();
        Self {
            p,
            dp,
            ddp,
            dddp: ddp.derivative(),
        }
    }
}

/// One joint's segment in normalised time, expanded twice: around `s = 0`
/// (used for `s <= 1/2`) and, in reversed time `u = 1 - s`, around `s = 1`
/// (used for `s > 1/2`). The low-order coefficients of each expansion are
/// the boundary values at its end, so both ends are reproduced to rounding
/// of the boundary values themselves, not of the whole polynomial (which,
/// for a 30 ms segment, would cost 1e-11 rad/s^2 at the far end).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    fwd: Half,
    bwd: Half,
    /// Exact boundary values (q, qd, qdd): extrema use them instead of
    /// evaluating the polynomial, so an endpoint on a limit is exactly on it.
    start: (f64, f64, f64),
    end: (f64, f64, f64),
}

impl Axis {
    fn new(start: (f64, f64, f64), end: (f64, f64, f64), duration_s: f64) -> Self {
        let reversed = |x: (f64, f64, f64)| (x.0, -x.1, x.2);
        Self {
            fwd: Half::new(start, end, duration_s),
            bwd: Half::new(reversed(end), reversed(start), duration_s),
            start,
            end,
        }
    }

    /// (q, qd, qdd) at normalised time `s in [0, 1]`.
    fn sample(&self, s: f64, t: f64) -> (f64, f64, f64) {
        if s <= 0.5 {
            let h = &self.fwd;
            (
                self.start.0 + h.p.eval(s),
                h.dp.eval(s) / t,
                h.ddp.eval(s) / (t * t),
            )
        } else {
            let (h, u) = (&self.bwd, 1.0 - s);
            (
                self.end.0 + h.p.eval(u),
                -h.dp.eval(u) / t,
                h.ddp.eval(u) / (t * t),
            )
        }
    }

    /// `(q_min, q_max, |qd|max, |qdd|max)` over `s in [0, 1]`: the extremum
    /// of each quantity lies at an end or at a root of its derivative. Each
    /// half is searched with its own expansion on its own side of `1/2`,
    /// with `1/2` itself as a candidate so that a root there, which rounding
    /// may hide from both halves, cannot be missed.
    fn extrema(&self, t: f64) -> (f64, f64, f64, f64) {
        let (mut q_lo, mut q_hi) = (self.start.0.min(self.end.0), self.start.0.max(self.end.0));
        let (mut qd, mut qdd) = (
            self.start.1.abs().max(self.end.1.abs()),
            self.start.2.abs().max(self.end.2.abs()),
        );
        for (h, q_origin) in [(&self.fwd, self.start.0), (&self.bwd, self.end.0)] {
            let with_mid = |roots: poly::Roots| {
                let mut v = roots;
                v.push(0.5);
                v
            };
            for &u in with_mid(h.dp.roots_in(0.0, 0.5)).as_slice() {
                let q = q_origin + h.p.eval(u);
                q_lo = q_lo.min(q);
                q_hi = q_hi.max(q);
            }
            for &u in with_mid(h.ddp.roots_in(0.0, 0.5)).as_slice() {
                qd = qd.max((h.dp.eval(u) / t).abs());
            }
            for &u in with_mid(h.dddp.roots_in(0.0, 0.5)).as_slice() {
                qdd = qdd.max((h.ddp.eval(u) / (t * t)).abs());
            }
        }
        (q_lo, q_hi, qd, qdd)
    }
}

/// A quintic segment for all six joints over a common duration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    axes: [Axis; JOINTS],
    duration_s: f64,
}

impl Quintic {
    /// Segment from `start` to (`q_end_rad`, `qd_end_rad_s`, zero
    /// acceleration) over `duration_s`. `None` unless every input is finite
    /// and `duration_s > 0`.
    pub fn new(
        start: &JointRef,
        q_end_rad: &[f64; JOINTS],
        qd_end_rad_s: &[f64; JOINTS],
        duration_s: f64,
    ) -> Option<Self> {
        let end = JointRef {
            q: *q_end_rad,
            qd: *qd_end_rad_s,
            qdd: [0.0; JOINTS],
        };
        Self::between(start, &end, duration_s)
    }

    /// Segment between two full states (the end acceleration may be
    /// non-zero). `None` unless every input is finite and `duration_s > 0`.
    pub fn between(start: &JointRef, end: &JointRef, duration_s: f64) -> Option<Self> {
        if !(start.is_finite() && end.is_finite() && duration_s.is_finite() && duration_s > 0.0) {
            return None;
        }
        let axes = std::array::from_fn(|j| {
            Axis::new(
                (start.q[j], start.qd[j], start.qdd[j]),
                (end.q[j], end.qd[j], end.qdd[j]),
                duration_s,
            )
        });
        Some(Self { axes, duration_s })
    }

    /// Duration `T`, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The exact start state.
    pub fn start(&self) -> JointRef {
        self.boundary(|a| a.start)
    }

    /// The exact end state (what the segment reaches at `T`).
    pub fn end(&self) -> JointRef {
        self.boundary(|a| a.end)
    }

    fn boundary(&self, pick: impl Fn(&Axis) -> (f64, f64, f64)) -> JointRef {
        let mut r = JointRef::default();
        for (j, a) in self.axes.iter().enumerate() {
            (r.q[j], r.qd[j], r.qdd[j]) = pick(a);
        }
        r
    }

    /// Reference at `t_s` after the segment start. `t_s` is clamped to
    /// `[0, T]`: past the end a segment does not know what follows (coasting
    /// at the end velocity, holding), which is the caller's business
    /// (see `Interpolator`), so it never extrapolates the polynomial.
    pub fn sample(&self, t_s: f64) -> JointRef {
        let t = self.duration_s;
        let s = (t_s / t).clamp(0.0, 1.0);
        let mut r = JointRef::default();
        for (j, a) in self.axes.iter().enumerate() {
            (r.q[j], r.qd[j], r.qdd[j]) = a.sample(s, t);
        }
        r
    }

    /// Exact extrema over `[0, T]`: min/max position from the real roots of
    /// `qd` (quartic), max |velocity| from the roots of `qdd` (cubic), max
    /// |acceleration| from the roots of the jerk (quadratic), plus the
    /// exact boundary values; roots by derivative-recursive isolation (see
    /// `poly`).
    pub fn extrema(&self) -> Extrema {
        let mut e = Extrema {
            q_min_rad: [0.0; JOINTS],
            q_max_rad: [0.0; JOINTS],
            qd_abs_max_rad_s: [0.0; JOINTS],
            qdd_abs_max_rad_s2: [0.0; JOINTS],
        };
        for (j, a) in self.axes.iter().enumerate() {
            (
                e.q_min_rad[j],
                e.q_max_rad[j],
                e.qd_abs_max_rad_s[j],
                e.qdd_abs_max_rad_s2[j],
            ) = a.extrema(self.duration_s);
        }
        e
    }
}

#[cfg(test)]
mod tests;

//! Tests of `quintic`: boundary conditions, exact extrema, C2 replacement.

use super::{Extrema, JointRef, Quintic};
use crate::msg::JOINTS;

/// Tiny deterministic generator (64-bit LCG, Knuth's constants) so the
/// tests need no `rand`.
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn joints(&mut self, lo: f64, hi: f64) -> [f64; JOINTS] {
        std::array::from_fn(|_| self.uniform(lo, hi))
    }
}

/// A segment of the joint server's magnitudes: 30-500 ms, velocities
/// up to the CRS A465's 3 rad/s, start accelerations up to 20 rad/s^2,
/// travel up to 3 rad/s x T (so accelerations stay O(100) rad/s^2 and
/// the 1e-12 tolerances are meaningful in absolute terms).
fn random_segment(rng: &mut Lcg) -> Quintic {
    let start = JointRef {
        q: rng.joints(-2.0, 2.0),
        qd: rng.joints(-3.0, 3.0),
        qdd: rng.joints(-20.0, 20.0),
    };
    let t = rng.uniform(0.03, 0.5);
    let travel = rng.joints(-3.0 * t, 3.0 * t);
    let q_end: [f64; JOINTS] = std::array::from_fn(|j| start.q[j] + travel[j]);
    Quintic::new(&start, &q_end, &rng.joints(-3.0, 3.0), t).expect("finite test inputs")
}

fn close(a: &[f64; JOINTS], b: &[f64; JOINTS], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn boundary_conditions_hold_at_both_ends() {
    let mut rng = Lcg(1);
    for _ in 0..200 {
        let seg = random_segment(&mut rng);
        let (s0, s1) = (seg.sample(0.0), seg.sample(seg.duration_s()));
        let (w0, w1) = (seg.start(), seg.end());
        assert!(close(&s0.q, &w0.q, 1e-12) && close(&s1.q, &w1.q, 1e-12));
        assert!(close(&s0.qd, &w0.qd, 1e-12) && close(&s1.qd, &w1.qd, 1e-12));
        assert!(close(&s0.qdd, &w0.qdd, 1e-12), "{:?} {:?}", s0.qdd, w0.qdd);
        assert!(close(&s1.qdd, &[0.0; JOINTS], 1e-12), "{:?}", s1.qdd);
    }
}

#[test]
fn rejects_bad_duration_and_non_finite_input() {
    let r = JointRef::at_rest([0.0; JOINTS]);
    assert!(Quintic::new(&r, &[1.0; JOINTS], &[0.0; JOINTS], 0.0).is_none());
    assert!(Quintic::new(&r, &[1.0; JOINTS], &[0.0; JOINTS], f64::NAN).is_none());
    let mut bad = [1.0; JOINTS];
    bad[3] = f64::INFINITY;
    assert!(Quintic::new(&r, &bad, &[0.0; JOINTS], 0.1).is_none());
}

#[test]
fn extrema_match_dense_sampling() {
    let mut rng = Lcg(7);
    for _ in 0..100 {
        let seg = random_segment(&mut rng);
        let ext = seg.extrema();
        let n = 20_000;
        let mut dense = Extrema {
            q_min_rad: [f64::INFINITY; JOINTS],
            q_max_rad: [f64::NEG_INFINITY; JOINTS],
            qd_abs_max_rad_s: [0.0; JOINTS],
            qdd_abs_max_rad_s2: [0.0; JOINTS],
        };
        for i in 0..=n {
            let r = seg.sample(seg.duration_s() * i as f64 / n as f64);
            for j in 0..JOINTS {
                dense.q_min_rad[j] = dense.q_min_rad[j].min(r.q[j]);
                dense.q_max_rad[j] = dense.q_max_rad[j].max(r.q[j]);
                dense.qd_abs_max_rad_s[j] = dense.qd_abs_max_rad_s[j].max(r.qd[j].abs());
                dense.qdd_abs_max_rad_s2[j] = dense.qdd_abs_max_rad_s2[j].max(r.qdd[j].abs());
            }
        }
        // The exact extremum bounds every sample (up to rounding) and a
        // sample lies within the grid's second-order error of it.
        let tol = |scale: f64| 1e-9 * (1.0 + scale);
        for j in 0..JOINTS {
            let pairs = [
                (-ext.q_min_rad[j], -dense.q_min_rad[j]),
                (ext.q_max_rad[j], dense.q_max_rad[j]),
                (ext.qd_abs_max_rad_s[j], dense.qd_abs_max_rad_s[j]),
                (ext.qdd_abs_max_rad_s2[j], dense.qdd_abs_max_rad_s2[j]),
            ];
            for (exact, sampled) in pairs {
                assert!(exact >= sampled - tol(exact.abs()), "{exact} < {sampled}");
                assert!(
                    exact - sampled <= 1e-6 * (1.0 + exact.abs()),
                    "{exact} >> {sampled}"
                );
            }
        }
    }
}

#[test]
fn replacement_mid_segment_is_c2_continuous() {
    let mut rng = Lcg(42);
    for _ in 0..100 {
        let a = random_segment(&mut rng);
        let t_switch = 0.37 * a.duration_s();
        let at_switch = a.sample(t_switch);
        let q_end: [f64; JOINTS] = std::array::from_fn(|j| at_switch.q[j] + 0.1);
        let b = Quintic::new(&at_switch, &q_end, &rng.joints(-3.0, 3.0), 0.1).expect("finite");
        let b0 = b.sample(0.0);
        assert!(close(&at_switch.q, &b0.q, 1e-12));
        assert!(close(&at_switch.qd, &b0.qd, 1e-12));
        assert!(close(&at_switch.qdd, &b0.qdd, 1e-12));
    }
}

#[test]
fn rest_to_rest_peaks_match_the_textbook_values() {
    // Rest-to-rest quintic over distance h: peak qd = 15h/(8T),
    // peak qdd = 10 h / (sqrt(3) T^2).
    let h = 0.8;
    let t = 0.4;
    let seg = Quintic::new(
        &JointRef::at_rest([0.0; JOINTS]),
        &[h; JOINTS],
        &[0.0; JOINTS],
        t,
    )
    .expect("finite");
    let e = seg.extrema();
    assert!((e.qd_abs_max_rad_s[0] - 15.0 * h / (8.0 * t)).abs() < 1e-12);
    assert!((e.qdd_abs_max_rad_s2[0] - 10.0 * h / (3f64.sqrt() * t * t)).abs() < 1e-10);
    assert_eq!((e.q_min_rad[0], e.q_max_rad[0]), (0.0, h));
}

#[test]
fn the_stopping_point_is_reached_without_reversing() {
    let start = JointRef {
        q: [0.1, -0.2, 0.3, 0.0, 0.5, -0.6],
        qd: [0.15, -0.1, 0.0, 0.05, -0.2, 0.01],
        qdd: [0.0; JOINTS],
    };
    let t = 0.1;
    let stop = JointRef::at_rest(start.stopping_point_rad(t));
    let seg = Quintic::between(&start, &stop, t).expect("segment");
    for i in 0..=100 {
        let s = seg.sample(t * f64::from(i) / 100.0);
        for j in 0..JOINTS {
            // Never moves against its initial direction, never speeds up.
            assert!(s.qd[j] * start.qd[j] >= -1e-12, "joint {j} reverses");
            assert!(
                s.qd[j].abs() <= start.qd[j].abs() + 1e-12,
                "joint {j} speeds up"
            );
        }
    }
}

//! The bell curve of eq. 4.21 (normalised; m = n = 5) and D_adaptive of eq.
//! 4.20: 1 at the image centre, 0 at the border, symmetric, monotone,
//! continuous; D's hierarchy; off means D = I.

use nalgebra::Vector6;

use super::support::camera;
use crate::{AdaptiveGains, BellCurve, FovPoint, d_adaptive};

const CURVES: [BellCurve; 4] = [
    BellCurve::THESIS,
    BellCurve { m: 1, n: 1 },
    BellCurve { m: 3, n: 8 },
    BellCurve { m: 1000, n: 1000 },
];

/// The printed eq. 4.21 on raw pixels.
fn printed(x: f64, lo: f64, hi: f64, m: i32, n: i32) -> f64 {
    let mid = 0.5 * (lo + hi);
    (-(x - mid).powi(2 * n) / ((x - lo).powi(m) * (hi - x).powi(m))).exp()
}

#[test]
fn the_curve_is_one_at_the_centre_and_vanishes_at_the_border() {
    for (lo, hi) in [(0.0, 1024.0), (0.0, 768.0), (100.0, 300.0)] {
        let mid = 0.5 * (lo + hi);
        for curve in CURVES {
            assert_eq!(curve.at(mid, lo, hi), 1.0, "{curve:?}");
            assert_eq!(curve.at(lo, lo, hi), 0.0);
            assert_eq!(curve.at(hi, lo, hi), 0.0);
            for x in [
                lo - 1.0,
                hi + 1.0,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ] {
                assert_eq!(curve.at(x, lo, hi), 0.0, "{curve:?} at {x}");
            }
        }
        // m = n = 5: -> 0 at the border, a pixel inside is already ~0.
        let f = |x| BellCurve::THESIS.at(x, lo, hi);
        assert!(f(lo + 1e-3) < 1e-12 && f(hi - 1e-3) < 1e-12);
        assert!(f(lo + 1.0) < 1e-12 && f(hi - 1.0) < 1e-12);
    }
}

#[test]
fn the_curve_is_symmetric_monotone_and_continuous() {
    let (lo, hi) = (0.0, 1024.0);
    for curve in CURVES {
        let steps = 20_480;
        let mut previous = curve.at(lo, lo, hi);
        let mut max_jump: f64 = 0.0;
        for i in 1..=steps {
            let x = lo + (hi - lo) * i as f64 / steps as f64;
            let f = curve.at(x, lo, hi);
            assert!((0.0..=1.0).contains(&f), "{curve:?} f({x}) = {f}");
            assert!(
                (f - curve.at(hi + lo - x, lo, hi)).abs() < 1e-12,
                "{curve:?} at {x}"
            );
            // Monotone on each half (to the rounding of one ulp of 1).
            if x <= 512.0 {
                assert!(f >= previous - 1e-15, "{curve:?} falls at {x}");
            } else {
                assert!(f <= previous + 1e-15, "{curve:?} rises at {x}");
            }
            max_jump = max_jump.max((f - previous).abs());
            previous = f;
        }
        // Continuous: no jump on a 0.05 px grid (the box-like m = n = 1000
        // is continuous too, but steeper than that grid resolves).
        assert!(curve.m == 1000 || max_jump < 0.01, "{curve:?}: {max_jump}");
    }
}

#[test]
fn the_normalised_curve_is_the_printed_one_for_m_equal_n() {
    for (lo, hi) in [(0.0, 1024.0), (0.0, 768.0), (100.0, 300.0)] {
        for i in 1..200 {
            let x = lo + (hi - lo) * i as f64 / 200.0;
            let ours = BellCurve::THESIS.at(x, lo, hi);
            assert!((ours - printed(x, lo, hi, 5, 5)).abs() < 1e-12, "{x}");
        }
    }
    // The shape of m = n = 5 in the normalised coordinate t in [-1, 1]:
    // flat to |t| = 0.5, half at |t| ~ 0.69, gone by |t| = 0.8.
    let f = |t: f64| BellCurve::THESIS.at_normalised(t);
    assert!(f(0.5) > 0.99 && f(-0.5) > 0.99);
    assert!(f(0.69) > 0.5 && f(0.70) < 0.5);
    assert!(f(0.8) < 1e-6);
}

#[test]
fn invalid_curves_and_ranges_are_refused() {
    for (m, n) in [(0, 5), (5, 0), (1001, 5), (5, 1001)] {
        assert!(BellCurve { m, n }.validate().is_err(), "m {m} n {n}");
    }
    assert!(BellCurve::THESIS.validate().is_ok());
    let good = AdaptiveGains::for_image(&camera(), BellCurve::THESIS);
    assert!(good.validate().is_ok());
    for range in [
        [10.0, 10.0],
        [20.0, 10.0],
        [f64::NAN, 10.0],
        [0.0, f64::INFINITY],
    ] {
        let mut bad = good;
        bad.u_range_px = range;
        assert!(bad.validate().is_err(), "{range:?}");
        let mut bad = good;
        bad.v_range_px = range;
        assert!(bad.validate().is_err(), "{range:?}");
    }
    // Invalid even while off: switching them on later must not surprise.
    let mut off = good.off();
    off.curve.m = 0;
    assert!(off.validate().is_err());
}

#[test]
fn d_freezes_approach_and_rotation_and_keeps_the_translation_that_recentres() {
    // Eq. 4.20 as printed: [x, y, z, rotation] x [1, f_u, f_u f_v, f_u f_v].
    assert_eq!(
        d_adaptive(0.5, 0.25),
        Vector6::new(1.0, 0.5, 0.125, 0.125, 0.125, 0.125)
    );
    let mut on = AdaptiveGains::for_image(&camera(), BellCurve::THESIS);
    on.point = FovPoint::Centre;
    let at = |uv: [f64; 2]| on.diagonal(&[Some(uv)]);
    // At the image centre nothing is attenuated.
    assert_eq!(at([512.0, 384.0]), Vector6::repeat(1.0));
    // Near the left border only x translation is left (it moves u).
    let d = at([20.0, 384.0]);
    assert_eq!(d[0], 1.0);
    assert!(d.rows(1, 5).amax() < 1e-9, "{d}");
    // Near the bottom border x and y act, z and rotation freeze.
    let d = at([512.0, 750.0]);
    assert_eq!((d[0], d[1]), (1.0, 1.0));
    assert!(d.rows(2, 4).amax() < 1e-9, "{d}");
    // Nothing seen counts as outside.
    assert_eq!(
        on.diagonal(&[None, None]),
        Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    );
    assert_eq!(on.diagonal(&[]), Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0));
}

#[test]
fn the_centre_is_the_centroid_and_every_feature_takes_the_worst() {
    let mut gains = AdaptiveGains::for_image(&camera(), BellCurve::THESIS);
    // A feature in the penalty region near the right border, two central
    // ones, a lost one and a non-finite one (both ignored).
    let features = [
        Some([900.0, 384.0]),
        Some([400.0, 384.0]),
        Some([350.0, 384.0]),
        None,
        Some([f64::NAN, 10.0]),
    ];
    gains.point = FovPoint::Centre;
    let centre = gains.factors_at([550.0, 384.0]);
    assert_eq!(gains.factors(&features), centre);
    assert!(centre[0] > 0.99);
    gains.point = FovPoint::EveryFeature;
    let worst = gains.factors_at([900.0, 384.0]);
    assert_eq!(gains.factors(&features), worst);
    assert!(worst[0] < 0.5 && worst[1] == 1.0, "{worst:?}");
}

#[test]
fn switched_off_d_is_the_identity_whatever_it_sees() {
    let gains = AdaptiveGains::for_image(&camera(), BellCurve::THESIS).off();
    for point in [FovPoint::Centre, FovPoint::EveryFeature] {
        let g = AdaptiveGains { point, ..gains };
        for features in [
            vec![Some([512.0, 384.0])],
            vec![Some([3.0, 700.0]), Some([-50.0, 2.0])],
            vec![None],
            vec![],
        ] {
            assert_eq!(g.diagonal(&features), Vector6::repeat(1.0), "{features:?}");
        }
    }
}

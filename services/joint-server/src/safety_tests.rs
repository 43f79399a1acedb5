//! Tests of `safety`: one per rejection kind, plus the accepted case.

use crate::JOINTS;
use crate::safety::*;
use common::trajectory::JointRef;

fn limits() -> Limits {
    Limits::crs_a465(1.0, 20.0)
}

/// Mid-range, at rest.
fn home() -> JointRef {
    JointRef::at_rest([0.0, 1.5, -1.5, 0.0, 0.0, 0.0])
}

fn with(base: [f64; JOINTS], j: usize, v: f64) -> [f64; JOINTS] {
    let mut out = base;
    out[j] = v;
    out
}

fn check(q: [f64; JOINTS], qd: [f64; JOINTS], t: f64) -> Result<(), Rejection> {
    validate_command(&home(), &q, &qd, t, &limits()).map(|_| ())
}

const Q: [f64; JOINTS] = [0.1, 1.45, -1.4, 0.05, -0.1, 0.2];
const Z: [f64; JOINTS] = [0.0; JOINTS];

#[test]
fn a_feasible_command_passes() {
    let seg = validate_command(&home(), &Q, &Z, 0.5, &limits()).expect("feasible");
    assert_eq!(seg.end().q, Q);
    assert_eq!(seg.start(), home());
}

#[test]
fn each_kind_is_rejected_with_its_reason() {
    let nan = check(with(Q, 2, f64::NAN), Z, 0.1);
    assert_eq!(
        nan,
        Err(Rejection::NotFinite {
            field: "q_target",
            joint: Some(2)
        })
    );
    let inf = check(Q, with(Z, 4, f64::INFINITY), 0.1);
    assert_eq!(
        inf,
        Err(Rejection::NotFinite {
            field: "qd_target",
            joint: Some(4)
        })
    );
    let dur = check(Q, Z, f64::NAN);
    assert_eq!(
        dur,
        Err(Rejection::NotFinite {
            field: "duration_s",
            joint: None
        })
    );
    assert!(matches!(
        check(Q, Z, 0.001),
        Err(Rejection::BadDuration { .. })
    ));
    assert!(matches!(
        check(Q, Z, 5.0),
        Err(Rejection::BadDuration { .. })
    ));
    assert!(matches!(
        check(with(Q, 1, -0.01), Z, 0.5),
        Err(Rejection::TargetOutOfLimits { joint: 1, .. })
    ));
    assert!(matches!(
        check(Q, with(Z, 0, -3.2), 0.5),
        Err(Rejection::TargetVelocityOutOfLimits { joint: 0, .. })
    ));
    // Rest to rest over h in T: peak qd = 15 h / (8 T), peak qdd =
    // 10 h / (sqrt 3 T^2). h = 0.05, T = 0.05: 1.9 rad/s, 115 rad/s^2.
    let fast = check(with(home().q, 0, 0.05), Z, 0.05);
    assert!(matches!(
        fast,
        Err(Rejection::AccelerationInfeasible { joint: 0, .. })
    ));
    // h = 0.1: 3.75 rad/s > 3.14 (with the acceleration limit lifted).
    let mut lim = limits();
    lim.qdd_max_rad_s2 = [1e3; JOINTS];
    let fast = validate_command(&home(), &with(home().q, 0, 0.1), &Z, 0.05, &lim);
    assert!(
        matches!(fast, Err(Rejection::VelocityInfeasible { joint: 0, .. })),
        "{fast:?}"
    );
}

#[test]
fn overshoot_between_endpoints_is_caught() {
    // Joint q3 (max 0.4189) starts near its limit moving up fast and is sent
    // back down: the quintic overshoots the limit before returning.
    let mut start = home();
    start.q[2] = 0.35;
    start.qd[2] = 3.0;
    let q = with(home().q, 2, 0.30);
    let r = validate_command(&start, &q, &Z, 0.3, &limits());
    match r {
        Err(Rejection::PathOutOfLimits {
            joint: 2,
            extremum_rad,
            max_rad,
            ..
        }) => {
            assert!(extremum_rad > max_rad);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn ending_too_fast_toward_a_limit_cannot_stop() {
    // q1 ends 0.05 rad below its upper limit at 2 rad/s; the coast stop
    // needs 0.75 v^2 / a = 0.15 rad.
    let mut start = home();
    start.q[0] = 2.6;
    start.qd[0] = 2.0;
    let q = with(home().q, 0, 2.9345);
    let qd = with(Z, 0, 2.0);
    let r = validate_command(&start, &q, &qd, 0.17, &limits());
    assert!(
        matches!(r, Err(Rejection::CannotStop { joint: 0, .. })),
        "{r:?}"
    );
    // Ending near the limit but moving away from it is fine.
    let start = JointRef::at_rest(with(home().q, 0, 2.6));
    let away = validate_command(
        &start,
        &with(home().q, 0, 2.8),
        &with(Z, 0, -0.5),
        1.0,
        &limits(),
    );
    assert!(away.is_ok(), "{away:?}");
}

#[test]
fn freshness_allows_small_skew_only() {
    let now = 10_000_000_000;
    assert!(check_fresh(now, now - 100_000_000, 0.25).is_ok());
    assert!(check_fresh(now, now + 1_000_000, 0.25).is_ok());
    let old = check_fresh(now, now - 300_000_000, 0.25);
    assert!(matches!(old, Err(Rejection::Stale { age_s, .. }) if (age_s - 0.3).abs() < 1e-12));
    let future = check_fresh(now, now + 1_000_000_000, 0.25);
    assert!(matches!(future, Err(Rejection::Stale { age_s, .. }) if age_s < 0.0));
    assert!(check_fresh(now, 0, 0.25).is_err());
}

#[test]
fn reasons_print_one_line_and_flags_are_distinct() {
    let all = [
        Rejection::NotFinite {
            field: "q_target",
            joint: Some(0),
        },
        Rejection::BadDuration {
            value_s: 0.0,
            min_s: 0.005,
            max_s: 2.0,
        },
        Rejection::TargetOutOfLimits {
            joint: 1,
            q_rad: -0.1,
            min_rad: 0.0,
            max_rad: 3.0,
        },
        Rejection::TargetVelocityOutOfLimits {
            joint: 2,
            qd_rad_s: 4.0,
            limit_rad_s: 3.0,
        },
        Rejection::PathOutOfLimits {
            joint: 2,
            extremum_rad: 0.5,
            min_rad: -3.5605,
            max_rad: 0.4189,
        },
        Rejection::VelocityInfeasible {
            joint: 3,
            peak_rad_s: 4.0,
            limit_rad_s: 2.99,
        },
        Rejection::AccelerationInfeasible {
            joint: 4,
            peak_rad_s2: 40.0,
            limit_rad_s2: 20.0,
        },
        Rejection::Stale {
            age_s: 0.3,
            max_age_s: 0.25,
        },
        Rejection::CannotStop {
            joint: 5,
            stop_rad: 3.3,
            bound_rad: 3.0 - common::trajectory::stopping::BRAKE_MARGIN_RAD,
            limit_rad: 3.0,
        },
    ];
    // The message shows the bound actually applied, not only the limit.
    let cannot_stop = all.last().map(ToString::to_string).unwrap_or_default();
    assert!(
        cannot_stop.contains("past its braking bound 2.999999000 rad"),
        "{cannot_stop}"
    );
    let mut seen = 0u32;
    for (i, r) in all.iter().enumerate() {
        let line = r.to_string();
        assert!(
            line.starts_with("rejected: ") && !line.contains('\n'),
            "{line}"
        );
        assert_eq!(r.code(), i as u32 + 1);
        assert_eq!(seen & r.flag_bit(), 0);
        seen |= r.flag_bit();
    }
    assert!(all[2].to_string().contains("joint q2"), "{}", all[2]);
    assert!(all[2].to_string().contains("[0, 3]"), "{}", all[2]);
}

#[test]
fn inconsistent_limits_are_named() {
    let mut lim = limits();
    assert!(lim.validate().is_ok());
    lim.qd_max_rad_s[3] = 0.0;
    let e = lim.validate().expect_err("zero velocity limit");
    assert_eq!(e.joint, Some(3));
    assert!(e.to_string().contains("q4"));
    let mut lim = limits();
    lim.min_duration_s = 3.0;
    assert!(lim.validate().is_err());
}

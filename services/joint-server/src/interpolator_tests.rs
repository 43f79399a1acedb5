//! Tests of the `interpolator` state machine on a 1 ms grid.

use crate::JOINTS;
use crate::interpolator::*;
use crate::safety::{Limits, Rejection};
use common::trajectory::{JointRef, Quintic};

const MS: u64 = 1_000_000;
const T0: u64 = 5_000 * MS;
const HOME: [f64; JOINTS] = [0.0, 1.5, -1.5, 0.0, 0.0, 0.0];
const ACC: f64 = 20.0;

fn limits() -> Limits {
    Limits::crs_a465(1.0, ACC)
}

fn new_interp(q: [f64; JOINTS]) -> Interpolator {
    Interpolator::new(q, limits()).expect("valid start")
}

fn add(a: [f64; JOINTS], b: [f64; JOINTS]) -> [f64; JOINTS] {
    std::array::from_fn(|j| a[j] + b[j])
}

fn max_diff(a: &[f64; JOINTS], b: &[f64; JOINTS]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn assert_c2(a: &JointRef, b: &JointRef, tol: f64) {
    assert!(max_diff(&a.q, &b.q) <= tol, "q {a:?} vs {b:?}");
    assert!(max_diff(&a.qd, &b.qd) <= tol, "qd {a:?} vs {b:?}");
    assert!(max_diff(&a.qdd, &b.qdd) <= tol, "qdd {a:?} vs {b:?}");
}

/// Every grid sample within the limits, and velocity changing by no more
/// than the acceleration limit allows per step (no jumps).
fn assert_within_limits(trace: &[JointRef], lim: &Limits) {
    let dt = 1e-3;
    for (k, r) in trace.iter().enumerate() {
        for j in 0..JOINTS {
            assert!(
                r.q[j] >= lim.q_min_rad[j] && r.q[j] <= lim.q_max_rad[j],
                "k {k} q {r:?}"
            );
            assert!(
                r.qd[j].abs() <= lim.qd_max_rad_s[j] + 1e-9,
                "k {k} qd {r:?}"
            );
            assert!(
                r.qdd[j].abs() <= lim.qdd_max_rad_s2[j] + 1e-9,
                "k {k} qdd {r:?}"
            );
        }
        if k > 0 {
            let p = &trace[k - 1];
            for j in 0..JOINTS {
                assert!(
                    (r.qd[j] - p.qd[j]).abs() <= lim.qdd_max_rad_s2[j] * dt + 1e-9,
                    "k {k}"
                );
            }
        }
        if k > 1 {
            let (p, pp) = (&trace[k - 1], &trace[k - 2]);
            for j in 0..JOINTS {
                let fd = (r.q[j] - 2.0 * p.q[j] + pp.q[j]) / (dt * dt);
                assert!(
                    fd.abs() <= lim.qdd_max_rad_s2[j] + 1e-3,
                    "k {k} fd accel {fd}"
                );
            }
        }
    }
}

#[test]
fn holds_at_start() {
    let mut ip = new_interp(HOME);
    for k in 0..100 {
        assert_eq!(ip.step(T0 + k * MS), JointRef::at_rest(HOME));
    }
    assert_eq!(ip.state(), State::Holding);
    assert_eq!((ip.accepted_count(), ip.rejected_count()), (0, 0));
    assert!(!ip.watchdog_fired());
}

#[test]
fn follows_a_command_exactly_then_holds() {
    let mut ip = new_interp(HOME);
    let target = add(HOME, [0.3, -0.2, 0.25, 0.1, -0.1, 0.4]);
    let zero = [0.0; JOINTS];
    ip.accept(T0, T0, &target, &zero, 0.5).expect("feasible");
    let want = Quintic::new(&JointRef::at_rest(HOME), &target, &zero, 0.5).expect("finite");
    for k in 0..500 {
        let r = ip.step(T0 + k * MS);
        assert_c2(&r, &want.sample(k as f64 * 1e-3), 1e-12);
        assert_eq!(ip.state(), State::Segment);
    }
    assert_eq!(ip.step(T0 + 500 * MS), JointRef::at_rest(target));
    assert_eq!(ip.state(), State::Holding);
    assert_eq!(ip.accepted_count(), 1);
}

/// A 10 Hz "controller": every 100 ms (first at 37 ms) a command toward a
/// moving goal with an end velocity, 150 ms segments, so each replaces the
/// previous one mid-segment.
fn streaming_run(
    ip: &mut Interpolator,
    bad: impl Fn(u64) -> Option<[f64; JOINTS]>,
) -> Vec<JointRef> {
    let mut trace = Vec::new();
    for k in 0..=600u64 {
        let now = T0 + k * MS;
        if k % 100 == 37 || k == 0 {
            let before = ip.step(now);
            let phase = k as f64 * 1e-3;
            let v: [f64; JOINTS] = std::array::from_fn(|j| 0.4 * (phase * 3.0 + j as f64).sin());
            let target: [f64; JOINTS] = std::array::from_fn(|j| before.q[j] + 0.1 * v[j]);
            ip.accept(now, now, &target, &v, 0.15)
                .expect("feasible stream");
            assert_c2(&before, &ip.step(now), 1e-12);
        }
        if let Some(q) = bad(k) {
            let r = ip.accept(now, now, &q, &[0.0; JOINTS], 0.15);
            assert!(r.is_err());
        }
        trace.push(ip.step(now));
    }
    trace
}

#[test]
fn replacement_mid_segment_keeps_c2() {
    let mut ip = new_interp(HOME);
    let trace = streaming_run(&mut ip, |_| None);
    assert_within_limits(&trace, &limits());
    assert_eq!(ip.accepted_count(), 7);
}

#[test]
fn bad_commands_are_rejected_and_the_reference_continues() {
    let mut good = new_interp(HOME);
    let reference = streaming_run(&mut good, |_| None);
    let mut nan = HOME;
    nan[3] = f64::NAN;
    let mut out = HOME;
    out[1] = -0.2;
    let mut ip = new_interp(HOME);
    let trace = streaming_run(&mut ip, |k| match k {
        50 => Some(nan),
        120 => Some(out),
        _ => None,
    });
    assert_eq!(trace, reference, "a rejected command changed the reference");
    assert_eq!(ip.rejected_count(), 2);
    assert!(matches!(
        ip.last_rejection(),
        Some(Rejection::TargetOutOfLimits { joint: 1, .. })
    ));

    // Stale, bad duration and overspeed on a fresh interpolator.
    let mut ip = new_interp(HOME);
    let now = T0;
    let stale = ip.accept(now, now - 500 * MS, &HOME, &[0.0; JOINTS], 0.1);
    assert!(matches!(stale, Err(Rejection::Stale { .. })));
    let dur = ip.accept(now, now, &HOME, &[0.0; JOINTS], 0.0);
    assert!(matches!(dur, Err(Rejection::BadDuration { .. })));
    let fast = ip.accept(now, now, &add(HOME, [1.0; JOINTS]), &[0.0; JOINTS], 0.05);
    assert!(matches!(fast, Err(Rejection::VelocityInfeasible { .. })));
    assert_eq!(ip.step(now + 10 * MS), JointRef::at_rest(HOME));
    assert_eq!((ip.accepted_count(), ip.rejected_count()), (0, 3));
}

#[test]
fn coasts_then_watchdog_brakes_to_rest() {
    let mut ip = new_interp(HOME);
    let v = [0.3, -0.2, 0.25, 0.0, 0.1, -0.3];
    let target = add(HOME, v.map(|x| 0.1 * x));
    ip.accept(T0, T0, &target, &v, 0.2).expect("feasible");
    let mut trace = Vec::new();
    let mut states = Vec::new();
    for k in 0..=1000u64 {
        trace.push(ip.step(T0 + k * MS));
        states.push(ip.state());
    }
    assert_within_limits(&trace, &limits());
    // Transitions fall between ticks up to rounding (3 x 0.2 s is
    // 0.6000000000000001 s), so check one tick either side.
    assert_eq!(states[199], State::Segment);
    assert_eq!(states[201], State::Coasting);
    assert_eq!(states[599], State::Coasting);
    assert_eq!(states[601], State::Braking, "watchdog at 3 x 0.2 s");
    // Coast stop: T = 1.5 * 0.3 / 20 = 22.5 ms.
    assert_eq!(states[622], State::Braking);
    assert_eq!(states[623], State::Holding);
    for k in 201..trace.len() {
        for j in 0..JOINTS {
            assert!(
                trace[k].qd[j].abs() <= trace[k - 1].qd[j].abs() + 1e-12,
                "velocity grew"
            );
        }
    }
    let last = trace[trace.len() - 1];
    assert!(
        last.qd.iter().chain(&last.qdd).all(|x| x.abs() < 1e-9),
        "{last:?}"
    );
    // Where it stopped: coast 0.4 s, then v T / 2.
    for j in 0..JOINTS {
        let want = target[j] + v[j] * (0.4 + 0.0225 / 2.0);
        assert!(
            (last.q[j] - want).abs() < 1e-9,
            "joint {j}: {} vs {want}",
            last.q[j]
        );
    }
    assert!(ip.watchdog_fired());
    assert_eq!(ip.watchdog_trips(), 1);
    assert_eq!(ip.last_brake_reason(), Some(BrakeReason::Watchdog));
}

#[test]
fn brakes_early_when_coasting_toward_a_limit() {
    let mut start = HOME;
    start[0] = 2.0;
    let mut ip = new_interp(start);
    let mut target = start;
    target[0] = 2.5;
    let mut v = [0.0; JOINTS];
    v[0] = 1.0;
    ip.accept(T0, T0, &target, &v, 1.0).expect("feasible");
    let mut trace = Vec::new();
    for k in 0..=3000u64 {
        trace.push(ip.step(T0 + k * MS));
    }
    let lim = limits();
    assert_within_limits(&trace, &lim);
    assert_eq!(ip.state(), State::Holding);
    assert_eq!(ip.limit_brakes(), 1);
    assert!(
        !ip.watchdog_fired(),
        "the limit, 1.5 s before the watchdog, must brake first"
    );
    assert_eq!(ip.last_brake_reason(), Some(BrakeReason::JointLimit));
    let q_end = trace[trace.len() - 1].q[0];
    // Stops on the braking margin: as late as the limit allows.
    assert!(
        q_end <= lim.q_max_rad[0] && q_end > lim.q_max_rad[0] - 1e-5,
        "{q_end}"
    );
}

#[test]
fn requested_stop_mid_segment_is_smooth_and_in_limits() {
    let mut ip = new_interp(HOME);
    let target = add(HOME, [1.0, -0.8, 0.9, 1.2, -1.0, 1.5]);
    ip.accept(T0, T0, &target, &[0.0; JOINTS], 1.0)
        .expect("feasible");
    let mut trace = Vec::new();
    for k in 0..=1500u64 {
        let now = T0 + k * MS;
        if k == 400 {
            let before = ip.step(now);
            assert!(ip.request_stop(now));
            assert_eq!(ip.state(), State::Braking);
            assert_c2(&before, &ip.step(now), 1e-12);
        }
        trace.push(ip.step(now));
    }
    assert_within_limits(&trace, &limits());
    assert_eq!(ip.state(), State::Holding);
    assert_eq!(ip.last_brake_reason(), Some(BrakeReason::Requested));
    let last = trace[trace.len() - 1];
    assert!(last.qd.iter().all(|x| x.abs() < 1e-9));
}

#[test]
fn a_command_during_a_brake_resumes_smoothly() {
    let mut ip = new_interp(HOME);
    let v = [0.5; JOINTS];
    ip.accept(T0, T0, &add(HOME, [0.075; JOINTS]), &v, 0.15)
        .expect("feasible");
    // Watchdog at 450 ms; the stop takes 37.5 ms. Resume at 460 ms.
    let mut trace = Vec::new();
    for k in 0..=800u64 {
        let now = T0 + k * MS;
        if k == 460 {
            assert_eq!(ip.state(), State::Braking);
            let before = ip.step(now);
            ip.accept(now, now, &before.q, &[0.0; JOINTS], 0.2)
                .expect("feasible");
            assert_c2(&before, &ip.step(now), 1e-12);
            assert!(!ip.watchdog_fired());
        }
        trace.push(ip.step(now));
    }
    assert_within_limits(&trace, &limits());
    assert_eq!(ip.watchdog_trips(), 1);
    assert_eq!(ip.state(), State::Holding);
}

#[test]
fn time_never_runs_backwards_and_bad_starts_are_refused() {
    let mut ip = new_interp(HOME);
    let target = add(HOME, [0.2; JOINTS]);
    ip.accept(T0, T0, &target, &[0.0; JOINTS], 0.5)
        .expect("feasible");
    let late = ip.step(T0 + 300 * MS);
    assert_eq!(ip.step(T0 + 100 * MS), late);
    let mut bad = HOME;
    bad[5] = f64::NAN;
    assert!(matches!(
        Interpolator::new(bad, limits()),
        Err(InitError::NotFinite { joint: 5 })
    ));
    let mut lim = limits();
    lim.q_min_rad[0] = 5.0;
    assert!(matches!(
        Interpolator::new(HOME, lim),
        Err(InitError::Limits(_))
    ));
}

#[test]
fn a_stop_requested_just_before_a_limit_stays_inside() {
    // A segment ending at rest exactly on the q1 limit. Near its end every
    // minimum-jerk stop of at least MIN_STOP_S overshoots the limit by
    // micro-radians unless it reverses; the search must find one that stays
    // inside (strictly, no slack).
    let lim = limits();
    let mut start = HOME;
    start[0] = 2.0;
    let mut target = start;
    target[0] = lim.q_max_rad[0];
    for k_stop in [900, 950, 990, 992, 995, 998] {
        let mut ip = new_interp(start);
        ip.accept(T0, T0, &target, &[0.0; JOINTS], 1.0)
            .expect("feasible");
        let mut trace = Vec::new();
        for k in 0..=1100u64 {
            let now = T0 + k * MS;
            if k == k_stop {
                assert!(ip.request_stop(now), "k {k}");
            }
            trace.push(ip.step(now));
        }
        assert_within_limits(&trace, &lim);
        assert_eq!(ip.state(), State::Holding);
    }
}

#[test]
fn an_infeasible_stop_request_defers_to_the_validated_segment() {
    // A mid-segment state (found by a random search) fast toward the q1
    // limit from which no minimum-jerk stop stays inside: the segment,
    // validated to stay inside, continues and its coast stop follows.
    let lim = limits();
    let mut from = JointRef::at_rest(HOME);
    (from.q[0], from.qd[0], from.qdd[0]) =
        (2.6794891616999483, 2.943512387161427, -1.7305033667065786);
    let mut target = HOME;
    target[0] = 2.974042781086128;
    let mut v = [0.0; JOINTS];
    v[0] = -0.024844516123759597;
    let seg = crate::safety::validate_command(&from, &target, &v, 0.3032749113126845, &lim)
        .expect("validated");
    assert!(crate::braking::plan_stop(&from, &lim).is_none());
    let mut ip = new_interp(HOME);
    ip.force_segment(T0, seg);
    let mut trace = Vec::new();
    for k in 0..=600u64 {
        let now = T0 + k * MS;
        if k < 3 {
            assert!(!ip.request_stop(now), "k {k}");
            assert_eq!(ip.state(), State::Segment);
        }
        trace.push(ip.step(now));
    }
    assert_within_limits(&trace, &lim);
    assert_eq!(ip.state(), State::Holding);
    assert_eq!(ip.last_brake_reason(), Some(BrakeReason::Requested));
    assert!(!ip.watchdog_fired());
}

use super::*;

const MS: u64 = 1_000_000;

/// 3 s of servoing along a bent joint path at 0.1 rad/s (joint 0), then
/// 0.05 rad/s (joint 1), sampled at 30 Hz.
fn servoed_history(window_s: f64) -> JointHistory {
    let mut h = JointHistory::new(window_s);
    for k in 0..=90_u64 {
        let t = k as f64 / 30.0;
        let q = if t <= 2.0 {
            [0.1 * t, 0.0, 0.0, 0.0, 0.0, 0.0]
        } else {
            [0.2, 0.05 * (t - 2.0), 0.0, 0.0, 0.0, 0.0]
        };
        h.push(10_000 * MS + k * 100 * MS / 3, &q);
    }
    h
}

fn distance_to_segment(p: &JointVector, a: &JointVector, b: &JointVector) -> f64 {
    let ab: Vec<f64> = (0..6).map(|r| b[r] - a[r]).collect();
    let len2: f64 = ab.iter().map(|x| x * x).sum();
    let f = if len2 == 0.0 {
        0.0
    } else {
        ((0..6).map(|r| (p[r] - a[r]) * ab[r]).sum::<f64>() / len2).clamp(0.0, 1.0)
    };
    (0..6)
        .map(|r| (p[r] - a[r] - f * ab[r]).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn the_path_is_the_history_backwards_at_the_reduced_speed() {
    let history = servoed_history(10.0);
    let qd = [0.025; 6];
    let dt = 0.1;
    let start = [0.2, 0.06, 0.0, 0.0, 0.0, 0.0];
    let path = SearchPath::retrace(&history, &start, &qd, dt, 100.0).expect("valid");
    let s = path.samples();
    assert_eq!(s[0], start);
    assert_eq!(
        *s.last().expect("samples"),
        [0.0; 6],
        "ends at the oldest state"
    );
    // Joint path length: 0.01 (to the newest) + 0.05 + 0.2 rad, all at 0.025 rad/s.
    let expected_s = (0.01 + 0.05 + 0.2) / 0.025;
    assert!(
        (path.duration_s() - expected_s).abs() <= dt + 1e-9,
        "{} s vs {expected_s} s",
        path.duration_s()
    );
    // Every step within the reduced speed, and backwards: joint 1 falls
    // first, then joint 0; nothing ever moves forward along the history.
    for w in s.windows(2) {
        for r in 0..6 {
            assert!(
                (w[1][r] - w[0][r]).abs() <= qd[r] * dt * (1.0 + 1e-9),
                "{w:?}"
            );
        }
        assert!(
            w[1][0] <= w[0][0] + 1e-15 && w[1][1] <= w[0][1] + 1e-15,
            "{w:?}"
        );
    }
    // Every sample lies on the recorded polyline (or the leg to it).
    let mut vertices = vec![start];
    vertices.extend(history.samples.iter().rev().map(|(_, q)| *q));
    for p in s {
        let d = vertices
            .windows(2)
            .map(|v| distance_to_segment(p, &v[0], &v[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-12, "{p:?} off the path by {d}");
    }
    // The history age grows to the 3 s recorded.
    assert!((path.history_age_s(path.duration_s()) - 3.0).abs() < 1e-9);
    assert!(path.history_age_s(0.0) == 0.0);
    assert!(path.is_done(path.duration_s()) && !path.is_done(path.duration_s() - dt));
}

#[test]
fn the_budget_and_the_window_bound_the_path() {
    let qd = [0.025; 6];
    let start = [0.2, 0.05, 0.0, 0.0, 0.0, 0.0];
    let history = servoed_history(10.0);
    let path = SearchPath::retrace(&history, &start, &qd, 0.1, 1.0).expect("valid");
    assert_eq!(path.samples().len(), 11, "1 s at dt 0.1 s: 10 steps");
    assert!((path.duration_s() - 1.0).abs() < 1e-12);
    // 1 s at 0.025 rad/s is 0.025 rad back along joint 1.
    let end = path.at(5.0);
    assert!((end[1] - 0.025).abs() < 1e-12 && end[0] == 0.2, "{end:?}");
    // A 1 s window keeps 1 s of history: the last 30 samples of joint 1.
    let short = servoed_history(1.0);
    assert_eq!(short.len(), 31);
    let path = SearchPath::retrace(&short, &start, &qd, 0.1, 100.0).expect("valid");
    let oldest = path.samples().last().expect("samples");
    assert!(
        (oldest[1] - 0.0).abs() < 1e-12 && oldest[0] == 0.2,
        "{oldest:?}"
    );
    assert!((path.history_age_s(1e9) - 1.0).abs() < 1e-9);
    // No history: nowhere to go.
    let empty = JointHistory::new(5.0);
    let path = SearchPath::retrace(&empty, &start, &qd, 0.1, 5.0).expect("valid");
    assert!(path.is_done(0.0) && path.samples() == [start]);
    assert!(SearchPath::retrace(&empty, &start, &[0.0; 6], 0.1, 5.0).is_none());
    assert!(SearchPath::retrace(&empty, &start, &qd, 0.0, 5.0).is_none());
}

#[test]
fn the_history_ignores_bad_and_out_of_order_samples() {
    let mut h = JointHistory::new(1.0);
    h.push(2_000 * MS, &[0.1; 6]);
    h.push(1_000 * MS, &[0.2; 6]);
    h.push(2_100 * MS, &[f64::NAN; 6]);
    assert_eq!(h.len(), 1);
    h.push(3_100 * MS, &[0.3; 6]);
    assert_eq!(h.len(), 1, "the first sample fell out of the 1 s window");
    h.clear();
    assert!(h.is_empty());
}

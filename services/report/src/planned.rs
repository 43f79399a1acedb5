//! The joint motion of a `planning/path` message, densely sampled. The
//! controller executes each segment as a rest-to-rest quintic along the
//! straight joint line, so the report redraws that curve over time (not a
//! straight polyline between the waypoints), in joint space and, through the
//! model kinematics, as the camera path the controller expected.

use common::config::Scenario;
use common::msg::{Joints, PlannedPath};
use common::record::Record;
use common::robot::ArmModel;
use nalgebra::Isometry3;

/// Samples per segment: smooth at plot resolution, cheap for the kinematics.
pub const SAMPLES_PER_SEGMENT: usize = 50;

/// s(u) = 10 u^3 - 15 u^4 + 6 u^5 on [0, 1]: zero velocity and acceleration
/// at both ends, the profile the joint server runs for each segment.
pub fn quintic(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// Used segment durations, s: the leading ones that are finite and not
/// negative. A corrupt duration ends the plot of the path there, since no
/// later segment can be placed in time.
fn durations(path: &PlannedPath) -> Vec<f64> {
    let segments = path.waypoints_rad().len().saturating_sub(1);
    path.segment_duration_s[..segments.min(path.segment_duration_s.len())]
        .iter()
        .copied()
        .take_while(|d| d.is_finite() && *d >= 0.0)
        .collect()
}

/// When each drawn waypoint is reached, s after `header.stamp_ns`: the
/// segments run back to back (the few 10 ms the controller may lose between
/// two are not recorded, and invisible at the plots' scale).
pub fn waypoint_times(path: &PlannedPath) -> Vec<f64> {
    if path.waypoints_rad().is_empty() {
        return Vec::new();
    }
    let mut t = 0.0;
    let mut out = vec![0.0];
    for d in durations(path) {
        t += d;
        out.push(t);
    }
    out
}

/// `(t, q)` of the planned joint trajectory, `t` in s after
/// `header.stamp_ns`: [`SAMPLES_PER_SEGMENT`] + 1 samples per segment
/// (shared ends once), so every waypoint is a sample at its segment end. A
/// path of one waypoint is that point; an empty one is empty.
pub fn planned_trajectory(path: &PlannedPath) -> Vec<(f64, Joints)> {
    let w = path.waypoints_rad();
    let Some(first) = w.first() else {
        return Vec::new();
    };
    let mut out = vec![(0.0, *first)];
    let mut t0 = 0.0;
    for (i, d) in durations(path).into_iter().enumerate() {
        let (a, b) = (w[i], w[i + 1]);
        for k in 1..=SAMPLES_PER_SEGMENT {
            let u = k as f64 / SAMPLES_PER_SEGMENT as f64;
            let s = quintic(u);
            let q = std::array::from_fn(|j| a[j] + (b[j] - a[j]) * s);
            out.push((t0 + d * u, q));
        }
        t0 += d;
    }
    out
}

/// Camera positions in the base frame (bTc translation, m) of joint
/// configurations through the MODEL arm and eTc: what the controller believed
/// the camera would do, next to the true path from `sim/truth`.
pub fn camera_positions(arm: &ArmModel, e_t_c: &Isometry3<f64>, qs: &[Joints]) -> Vec<[f64; 3]> {
    qs.iter()
        .map(|q| {
            let p = arm.camera_pose(q, e_t_c).translation.vector;
            [p.x, p.y, p.z]
        })
        .collect()
}

/// One recorded plan, placed on the run's time axis (s since the first
/// frame), ready to draw.
pub struct PlannedMotion {
    pub path: PlannedPath,
    /// Run time of the first segment command.
    pub t_start_s: f64,
    /// `(run time, q)` of the sampled trajectory ([`planned_trajectory`]).
    pub trajectory: Vec<(f64, Joints)>,
    /// `(run time, q)` of the waypoints reached (start and goal included).
    pub waypoints: Vec<(f64, Joints)>,
    /// Model camera positions of `trajectory` and of `waypoints`, m; empty
    /// without a scenario (no model eTc to go through).
    pub camera_m: Vec<[f64; 3]>,
    pub camera_waypoints_m: Vec<[f64; 3]>,
}

impl PlannedMotion {
    /// Run time the last waypoint is reached.
    pub fn t_end_s(&self) -> f64 {
        self.waypoints.last().map(|w| w.0).unwrap_or(self.t_start_s)
    }
}

/// Every `planning/path` of `record` in order; `t` maps a monotonic stamp to
/// run time. Problems (no scenario, a bad eTc) only drop the camera path and
/// are added to `notes`.
pub fn load_planned(
    record: &Record,
    scenario: Option<&Scenario>,
    t: impl Fn(u64) -> f64,
    notes: &mut Vec<String>,
) -> Vec<PlannedMotion> {
    let paths: Vec<(u64, PlannedPath)> = record.planned_paths().map(|(ns, p)| (ns, *p)).collect();
    if paths.is_empty() {
        return Vec::new();
    }
    // The model the controller planned with: the nominal A465 geometry (the
    // scenario holds no DH table) and the hand-measured eTc.
    let e_t_c = match scenario.map(|s| s.model.e_t_c.to_isometry()) {
        Some(Ok(iso)) => Some(iso),
        Some(Err(e)) => {
            notes.push(format!("planned camera path not drawn: model.e_t_c: {e}"));
            None
        }
        None => {
            notes.push("planned camera path not drawn: no scenario".into());
            None
        }
    };
    let arm = ArmModel::crs_a465();
    paths
        .into_iter()
        .map(|(recv_ns, path)| {
            // An unset stamp falls back to when the recorder got the message.
            let stamp = if path.header.stamp_ns == 0 {
                recv_ns
            } else {
                path.header.stamp_ns
            };
            let t_start_s = t(stamp);
            let at = |(dt, q): (f64, Joints)| (t_start_s + dt, q);
            let trajectory: Vec<_> = planned_trajectory(&path).into_iter().map(at).collect();
            let waypoints: Vec<_> = waypoint_times(&path)
                .into_iter()
                .zip(path.waypoints_rad().iter().copied())
                .map(at)
                .collect();
            let fk = |qs: &[(f64, Joints)]| match &e_t_c {
                Some(e) => camera_positions(&arm, e, &qs.iter().map(|s| s.1).collect::<Vec<_>>()),
                None => Vec::new(),
            };
            PlannedMotion {
                camera_m: fk(&trajectory),
                camera_waypoints_m: fk(&waypoints),
                path,
                t_start_s,
                trajectory,
                waypoints,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(waypoints: &[Joints], durations: &[f64]) -> PlannedPath {
        let mut p = PlannedPath {
            waypoints: waypoints.len() as u32,
            ..Default::default()
        };
        p.path_rad[..waypoints.len()].copy_from_slice(waypoints);
        p.segment_duration_s[..durations.len()].copy_from_slice(durations);
        p
    }

    #[test]
    fn quintic_is_rest_to_rest() {
        assert_eq!(quintic(0.0), 0.0);
        assert!((quintic(1.0) - 1.0).abs() < 1e-12);
        assert!((quintic(0.5) - 0.5).abs() < 1e-12);
        // Flat ends: a small step in u moves s by O(u^3).
        assert!(quintic(0.01) < 1e-5 && 1.0 - quintic(0.99) < 1e-5);
    }

    #[test]
    fn trajectory_passes_through_waypoints_at_segment_ends() {
        let w = [
            [0.0; 6],
            [1.0, -1.0, 0.5, 0.0, 2.0, -0.5],
            [1.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        ];
        let p = path(&w, &[2.0, 0.5]);
        let traj = planned_trajectory(&p);
        assert_eq!(traj.len(), 2 * SAMPLES_PER_SEGMENT + 1);
        let times = waypoint_times(&p);
        assert_eq!(times, vec![0.0, 2.0, 2.5]);
        for (i, t) in times.iter().enumerate() {
            let (ts, q) = traj[i * SAMPLES_PER_SEGMENT];
            assert!((ts - t).abs() < 1e-12, "waypoint {i}: t {ts} != {t}");
            for (j, (got, want)) in q.iter().zip(&w[i]).enumerate() {
                assert!((got - want).abs() < 1e-12, "waypoint {i} joint {j}");
            }
        }
        // Time increases; the midpoint of segment 0 is halfway along the line.
        assert!(traj.windows(2).all(|s| s[1].0 > s[0].0));
        let (tm, qm) = traj[SAMPLES_PER_SEGMENT / 2];
        assert!((tm - 1.0).abs() < 1e-12);
        assert!((qm[4] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn corrupt_duration_ends_the_path_and_empty_paths_are_empty() {
        let w = [[0.0; 6], [1.0; 6], [2.0; 6]];
        let p = path(&w, &[1.0, f64::NAN]);
        assert_eq!(waypoint_times(&p), vec![0.0, 1.0]);
        assert_eq!(planned_trajectory(&p).len(), SAMPLES_PER_SEGMENT + 1);
        let mut p = path(&w, &[1.0, 1.0]);
        p.waypoints = 1000; // more than the array: clamped, not a panic
        assert_eq!(waypoint_times(&p).len(), 3);
        assert!(planned_trajectory(&PlannedPath::default()).is_empty());
        assert!(waypoint_times(&PlannedPath::default()).is_empty());
    }
}

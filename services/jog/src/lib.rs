//! `jog`: plays a scripted list of joint targets as a smooth rest-to-rest
//! motion, the way a controller would: as a stream of short JointCommands.
//! This module is the pure part: planning and sampling the motion.

use common::config::Waypoint;
use common::msg::Joints;
use common::trajectory::{JointRef, Quintic};

/// Limits the plan must respect (the joint server would reject it otherwise).
#[derive(Debug, Clone)]
pub struct PlanLimits {
    pub q_min_rad: Joints,
    pub q_max_rad: Joints,
    /// Velocity limits in force (already scaled), rad/s.
    pub qd_max_rad_s: Joints,
    pub qdd_max_rad_s2: Joints,
}

/// Why a script cannot be played.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("waypoint {waypoint}: duration {duration_s} s, expected > 0")]
    BadDuration { waypoint: usize, duration_s: f64 },
    #[error("waypoint {waypoint}: q{} = {q_rad} rad is outside [{min_rad}, {max_rad}]", joint + 1)]
    OutOfLimits {
        waypoint: usize,
        joint: usize,
        q_rad: f64,
        min_rad: f64,
        max_rad: f64,
    },
    #[error("waypoint {waypoint}: q{} would move at {peak_rad_s:.4} rad/s, above its limit {limit_rad_s:.4} rad/s: give it at least {min_duration_s:.2} s", joint + 1)]
    TooFast {
        waypoint: usize,
        joint: usize,
        peak_rad_s: f64,
        limit_rad_s: f64,
        min_duration_s: f64,
    },
    #[error("waypoint {waypoint}: q{} would accelerate at {peak_rad_s2:.3} rad/s^2, above its limit {limit_rad_s2:.3} rad/s^2: give it at least {min_duration_s:.2} s", joint + 1)]
    TooAbrupt {
        waypoint: usize,
        joint: usize,
        peak_rad_s2: f64,
        limit_rad_s2: f64,
        min_duration_s: f64,
    },
    #[error("the script has no waypoints")]
    Empty,
}

struct Move {
    quintic: Quintic,
    start_s: f64,
}

/// A rest-to-rest quintic per waypoint, each followed by its dwell.
pub struct Plan {
    moves: Vec<Move>,
    duration_s: f64,
}

impl Plan {
    /// Plans from `start_q_rad` through `waypoints`, checking every move's
    /// exact peak velocity and acceleration against `limits`.
    pub fn new(
        start_q_rad: Joints,
        waypoints: &[Waypoint],
        limits: &PlanLimits,
    ) -> Result<Plan, PlanError> {
        if waypoints.is_empty() {
            return Err(PlanError::Empty);
        }
        let mut moves = Vec::with_capacity(waypoints.len());
        let mut from = JointRef::at_rest(start_q_rad);
        let mut t = 0.0;
        for (i, w) in waypoints.iter().enumerate() {
            for j in 0..w.q_rad.len() {
                let q = w.q_rad[j];
                if !(q >= limits.q_min_rad[j] && q <= limits.q_max_rad[j]) {
                    return Err(PlanError::OutOfLimits {
                        waypoint: i,
                        joint: j,
                        q_rad: q,
                        min_rad: limits.q_min_rad[j],
                        max_rad: limits.q_max_rad[j],
                    });
                }
            }
            let quintic = Quintic::new(&from, &w.q_rad, &[0.0; 6], w.duration_s).ok_or(
                PlanError::BadDuration {
                    waypoint: i,
                    duration_s: w.duration_s,
                },
            )?;
            let e = quintic.extrema();
            for j in 0..6 {
                let (v, vmax) = (e.qd_abs_max_rad_s[j], limits.qd_max_rad_s[j]);
                if v > vmax {
                    // Peak velocity scales with 1/T for a rest-to-rest quintic.
                    let min_duration_s = w.duration_s * v / vmax;
                    return Err(PlanError::TooFast {
                        waypoint: i,
                        joint: j,
                        peak_rad_s: v,
                        limit_rad_s: vmax,
                        min_duration_s,
                    });
                }
                let (a, amax) = (e.qdd_abs_max_rad_s2[j], limits.qdd_max_rad_s2[j]);
                if a > amax {
                    // ... and peak acceleration with 1/T^2.
                    let min_duration_s = w.duration_s * (a / amax).sqrt();
                    return Err(PlanError::TooAbrupt {
                        waypoint: i,
                        joint: j,
                        peak_rad_s2: a,
                        limit_rad_s2: amax,
                        min_duration_s,
                    });
                }
            }
            moves.push(Move {
                quintic,
                start_s: t,
            });
            t += w.duration_s + w.dwell_s;
            from = JointRef::at_rest(w.q_rad);
        }
        Ok(Plan {
            moves,
            duration_s: t,
        })
    }

    /// Time from the plan start to the end of the last dwell, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Where the motion ends, rad.
    pub fn final_q_rad(&self) -> Joints {
        self.moves
            .last()
            .map(|m| m.quintic.end().q)
            .unwrap_or_default()
    }

    /// The planned reference at `t_s` after the start (at rest before the
    /// start and after the end).
    pub fn sample(&self, t_s: f64) -> JointRef {
        let Some(first) = self.moves.first() else {
            return JointRef::default();
        };
        if t_s <= 0.0 {
            return first.quintic.start();
        }
        let index = self
            .moves
            .partition_point(|m| m.start_s <= t_s)
            .saturating_sub(1);
        let m = &self.moves[index];
        let local = t_s - m.start_s;
        if local >= m.quintic.duration_s() {
            JointRef::at_rest(m.quintic.end().q)
        } else {
            m.quintic.sample(local)
        }
    }

    /// Start times and targets of the moves, for one-command-per-waypoint play.
    pub fn segments(&self) -> impl Iterator<Item = (f64, Joints, f64)> + '_ {
        self.moves
            .iter()
            .map(|m| (m.start_s, m.quintic.end().q, m.quintic.duration_s()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> PlanLimits {
        PlanLimits {
            q_min_rad: [-3.0, 0.0, -3.5, -3.1, -1.8, -3.1],
            q_max_rad: [3.0, 3.1, 0.4, 3.1, 1.8, 3.1],
            qd_max_rad_s: [0.157; 6],
            qdd_max_rad_s2: [5.0; 6],
        }
    }

    fn wp(q: Joints, duration_s: f64, dwell_s: f64) -> Waypoint {
        Waypoint {
            q_rad: q,
            duration_s,
            dwell_s,
        }
    }

    #[test]
    fn plan_passes_through_every_waypoint_at_rest() {
        let start = [0.0, 1.0, -1.0, 0.0, 0.5, 0.0];
        let a = [0.1, 1.1, -1.1, 0.1, 0.4, 0.2];
        let b = [0.0, 0.9, -0.9, -0.1, 0.6, 0.0];
        let plan = Plan::new(start, &[wp(a, 3.0, 1.0), wp(b, 4.0, 0.0)], &limits()).expect("plan");
        assert_eq!(plan.duration_s(), 8.0);
        assert_eq!(plan.sample(0.0).q, start);
        for (t, q) in [(3.0, a), (3.5, a), (4.0, a), (8.0, b), (20.0, b)] {
            let r = plan.sample(t);
            for (j, target) in q.iter().enumerate() {
                assert!(
                    (r.q[j] - target).abs() < 1e-12 && r.qd[j].abs() < 1e-12,
                    "t={t} j={j} {r:?}"
                );
            }
        }
        assert_eq!(plan.final_q_rad(), b);
        // Mid-move the motion is under way.
        assert!(plan.sample(1.5).qd[0] > 0.0);
    }

    #[test]
    fn too_fast_moves_are_refused_with_the_duration_that_would_do() {
        let start = [0.0, 1.0, -1.0, 0.0, 0.5, 0.0];
        let mut far = start;
        far[1] += 0.5;
        let err = Plan::new(start, &[wp(far, 2.0, 0.0)], &limits())
            .err()
            .expect("too fast");
        let PlanError::TooFast {
            joint,
            min_duration_s,
            ..
        } = err
        else {
            panic!("{err}")
        };
        assert_eq!(joint, 1);
        // 15/8 * 0.5 / 0.157 = 5.97 s for a rest-to-rest quintic.
        assert!(
            (min_duration_s - 1.875 * 0.5 / 0.157).abs() < 1e-6,
            "{min_duration_s}"
        );
        assert!(Plan::new(start, &[wp(far, min_duration_s * 1.001, 0.0)], &limits()).is_ok());
    }

    #[test]
    fn targets_outside_the_limits_and_empty_scripts_are_refused() {
        let start = [0.0, 1.0, -1.0, 0.0, 0.5, 0.0];
        let mut bad = start;
        bad[4] = 2.0;
        assert!(matches!(
            Plan::new(start, &[wp(bad, 30.0, 0.0)], &limits()),
            Err(PlanError::OutOfLimits { joint: 4, .. })
        ));
        assert!(matches!(
            Plan::new(start, &[], &limits()),
            Err(PlanError::Empty)
        ));
        assert!(matches!(
            Plan::new(start, &[wp(start, 0.0, 0.0)], &limits()),
            Err(PlanError::BadDuration { .. })
        ));
    }
}

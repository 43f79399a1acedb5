//! A law that knows no joint limits (IBVS, PBVS, 2.5-D) can drive a joint
//! into one and keep pushing: the command shaping stops the joint there,
//! the error stops falling, and without this watch the run would only end
//! at the stall timeout with "no progress". The thesis's IBVS on a 180 deg
//! rotation about the optical axis (Fig. 3.2) is the classic case: the
//! camera retreats until a joint limit is reached.

use common::msg::{JOINTS, Joints};

/// Watches whether the law's velocity would carry a joint past its limit
/// within one period, and for how long that has lasted.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimitWatch {
    hold_ns: u64,
    since_ns: Option<u64>,
}

/// A joint the law drives into its limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinnedJoint {
    /// Joint index, 0-based.
    pub joint: usize,
    /// True at the upper limit.
    pub upper: bool,
    pub limit_rad: f64,
}

impl PinnedJoint {
    /// "q3 past its upper limit 2.300 rad".
    pub fn describe(&self) -> String {
        format!(
            "q{} past its {} limit {:.3} rad",
            self.joint + 1,
            if self.upper { "upper" } else { "lower" },
            self.limit_rad
        )
    }
}

/// The first joint that `qd` would carry from `q` past a limit within `dt_s`.
pub fn pinned_joint(
    q_rad: &Joints,
    qd_rad_s: &Joints,
    dt_s: f64,
    q_min_rad: &Joints,
    q_max_rad: &Joints,
) -> Option<PinnedJoint> {
    (0..JOINTS).find_map(|j| {
        let next = q_rad[j] + qd_rad_s[j] * dt_s;
        if next > q_max_rad[j] {
            Some(PinnedJoint {
                joint: j,
                upper: true,
                limit_rad: q_max_rad[j],
            })
        } else if next < q_min_rad[j] {
            Some(PinnedJoint {
                joint: j,
                upper: false,
                limit_rad: q_min_rad[j],
            })
        } else {
            None
        }
    })
}

impl JointLimitWatch {
    pub fn new(hold_s: f64) -> Self {
        JointLimitWatch {
            hold_ns: (hold_s.max(0.0) * 1e9) as u64,
            since_ns: None,
        }
    }

    /// Feeds this step's finding at `now_ns`; `Some(seconds pinned)` once
    /// a joint has been driven into a limit for the whole hold time.
    pub fn update(&mut self, pinned: Option<&PinnedJoint>, now_ns: u64) -> Option<f64> {
        if pinned.is_none() {
            self.since_ns = None;
            return None;
        }
        let since = *self.since_ns.get_or_insert(now_ns);
        let held = now_ns.saturating_sub(since);
        (held >= self.hold_ns).then_some(held as f64 * 1e-9)
    }

    /// Forget a pin (after a hold at rest: the law starts afresh).
    pub fn reset(&mut self) {
        self.since_ns = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: Joints = [-1.0; JOINTS];
    const MAX: Joints = [1.0; JOINTS];

    #[test]
    fn a_joint_is_pinned_when_the_next_period_crosses_its_limit() {
        let mut q = [0.0; JOINTS];
        q[2] = 0.95;
        let mut qd = [0.0; JOINTS];
        qd[2] = 1.0;
        let p = pinned_joint(&q, &qd, 0.1, &MIN, &MAX).expect("pinned");
        assert_eq!((p.joint, p.upper, p.limit_rad), (2, true, 1.0));
        assert!(p.describe().contains("q3 past its upper limit"));
        // Moving away from the limit, or short of it, is not pinned.
        qd[2] = -1.0;
        assert_eq!(pinned_joint(&q, &qd, 0.1, &MIN, &MAX), None);
        qd[2] = 0.4;
        assert_eq!(pinned_joint(&q, &qd, 0.1, &MIN, &MAX), None);
        // Exactly at the limit is inside.
        q[4] = -0.9;
        qd[2] = 0.0;
        qd[4] = -1.0;
        assert_eq!(pinned_joint(&q, &qd, 0.1, &MIN, &MAX), None);
        qd[4] = -1.01;
        assert!(pinned_joint(&q, &qd, 0.1, &MIN, &MAX).is_some_and(|p| !p.upper));
    }

    #[test]
    fn the_watch_fires_after_the_hold_and_a_release_restarts_it() {
        const S: u64 = 1_000_000_000;
        let pin = PinnedJoint {
            joint: 0,
            upper: false,
            limit_rad: -1.0,
        };
        let mut w = JointLimitWatch::new(1.0);
        assert_eq!(w.update(Some(&pin), 0), None);
        assert_eq!(w.update(Some(&pin), S / 2), None);
        assert_eq!(w.update(None, S / 2 + 1), None);
        assert_eq!(w.update(Some(&pin), S), None);
        assert_eq!(w.update(Some(&pin), 2 * S - 1), None);
        assert_eq!(w.update(Some(&pin), 2 * S), Some(1.0));
        w.reset();
        assert_eq!(w.update(Some(&pin), 3 * S), None);
    }
}

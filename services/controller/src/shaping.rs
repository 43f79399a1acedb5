//! The law's velocity made a segment the joint server accepts.

use common::msg::Joints;
use common::trajectory::{CommandLimits, JointRef, SegmentCommand, velocity_command};

/// Scales the whole qd by one factor s in (0, 1] so that |qd_j| <= limit_j
/// for every joint; returns (s qd, s). Keeps the direction of the law.
pub fn scale_to_limits(qd: &Joints, limit: &Joints) -> (Joints, f64) {
    let s = qd
        .iter()
        .zip(limit)
        .filter(|(v, _)| v.abs() > 0.0)
        .map(|(v, l)| l / v.abs())
        .fold(1.0_f64, f64::min);
    (qd.map(|v| v * s), s)
}

/// A shaped command and how far the law's velocity was over its share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shaped {
    pub segment: SegmentCommand,
    /// max_j |qd_j| / (fraction x limit_j) of the law's velocity: above 1
    /// it was scaled down by this factor (uniformly, direction kept).
    pub over: f64,
}

/// Scales `qd_law_rad_s` uniformly into `fraction` of the velocity limits,
/// then blends toward it from `reference` within the segment limits
/// (`common::trajectory::velocity_command`, whose own velocity share stays
/// above `fraction`: a blend toward a velocity at the share itself would
/// overshoot it and not fit). `None` for non-finite input.
pub fn shape_velocity(
    reference: &JointRef,
    qd_law_rad_s: &Joints,
    dt_s: f64,
    fraction: f64,
    limits: &CommandLimits,
) -> Option<Shaped> {
    let over = qd_law_rad_s
        .iter()
        .zip(&limits.qd_max_rad_s)
        .map(|(v, l)| v.abs() / (fraction * l))
        .fold(0.0, f64::max);
    if !over.is_finite() {
        return None;
    }
    let limit: Joints = core::array::from_fn(|j| fraction * limits.qd_max_rad_s[j]);
    let (qd, _) = scale_to_limits(qd_law_rad_s, &limit);
    let segment = velocity_command(reference, &qd, dt_s, limits)?;
    Some(Shaped { segment, over })
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::trajectory::VELOCITY_HEADROOM;

    fn limits() -> CommandLimits {
        CommandLimits {
            q_min_rad: [-3.0; 6],
            q_max_rad: [3.0; 6],
            qd_max_rad_s: [0.157, 0.157, 0.157, 0.1495, 0.151, 0.1495],
            qdd_max_rad_s2: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
            velocity_share: VELOCITY_HEADROOM,
            accel_share: 0.5,
        }
    }

    #[test]
    fn a_saturated_law_moves_every_period_at_its_share() {
        // A law far over the limits (the IBVS start): every period's
        // segment must fit and move; braking every other period halves the
        // speed, which is what a share equal to the segment check did.
        let l = limits();
        let qd_law = [-0.4, -0.3, -1.0, 0.1, 0.9, -5.0];
        let mut reference = JointRef::at_rest([0.0; 6]);
        for k in 0..40 {
            let s = shape_velocity(&reference, &qd_law, 0.1, 0.9, &l).expect("finite");
            assert!(s.over > 1.0);
            assert!(s.segment.fits, "period {k}: {s:?}");
            let speed = s.segment.qd_target_rad_s[5].abs();
            if k >= 3 {
                assert!(
                    (speed - 0.9 * l.qd_max_rad_s[5]).abs() < 1e-9,
                    "period {k}: joint 6 at {speed} rad/s, not 90 % of its limit"
                );
            }
            reference = JointRef {
                q: s.segment.q_target_rad,
                qd: s.segment.qd_target_rad_s,
                qdd: [0.0; 6],
            };
        }
    }

    #[test]
    fn a_law_within_its_share_is_not_scaled_and_nan_is_refused() {
        let l = limits();
        let small = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0];
        let s = shape_velocity(&JointRef::at_rest([0.0; 6]), &small, 0.1, 0.9, &l).expect("ok");
        assert!(s.over < 1.0);
        let nan = [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(shape_velocity(&JointRef::at_rest([0.0; 6]), &nan, 0.1, 0.9, &l).is_none());
    }
}

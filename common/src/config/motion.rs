//! How the true object moves during a run (sim side, `[truth.object_motion]`).
//!
//! The motion is a list of segments of constant object twist in the base
//! frame, in the convention of the observer's state (`PoseEstimate::
//! object_twist_base`, `services/observer/src/motion.rs`):
//!
//! - `velocity_m_s` is the velocity of the OBJECT-FRAME ORIGIN, so the origin
//!   moves on a straight line, b p_o(t) = b p_o(t0) + v (t - t0);
//! - `angular_velocity_rad_s` is the angular velocity in the base frame, and
//!   the object turns about its own origin, bRo(t) = exp([w]x (t - t0)) bRo(t0).
//!
//! With this convention the observer's estimate can be compared with the
//! truth's twist component by component. `sim::motion` integrates it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;

/// Latest time any scheduled truth event (motion segment, fault window) may
/// start or last, s: one day, far beyond any run; it only keeps the numbers
/// sane (a value in ms or ns by mistake is caught).
pub const MAX_SCHEDULE_TIME_S: f64 = 86_400.0;
/// Largest object speed per axis, m/s: well above any conveyor, low enough
/// to catch mm/s typed as m/s.
pub const MAX_OBJECT_SPEED_M_S: f64 = 10.0;
/// Largest object angular rate per axis, rad/s (about 8 revolutions a second).
pub const MAX_OBJECT_ANGULAR_RATE_RAD_S: f64 = 50.0;

/// `[truth.object_motion]`: piecewise-constant object twist in the base
/// frame. Absent: the object stays at `truth.object_pose` for the whole run.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectMotion {
    /// Segments of constant twist, in time order and not overlapping (one may
    /// start exactly where the previous one ends). Between segments, before
    /// the first and after the last, the object rests where it is.
    pub segments: Vec<MotionSegment>,
}

/// One interval of constant object twist, `[start_s, start_s + duration_s)`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSegment {
    /// Start, s since the start of the run (the launcher's run clock), >= 0.
    pub start_s: f64,
    /// Length, s, > 0.
    pub duration_s: f64,
    /// Velocity of the object-frame origin in the base frame, m/s.
    pub velocity_m_s: [f64; 3],
    /// Angular velocity of the object in the base frame, rad/s; the object
    /// turns about its own origin (not about the base origin).
    pub angular_velocity_rad_s: [f64; 3],
}

impl MotionSegment {
    /// End of the segment (exclusive), s since the run start.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// True if the segment moves the object at all.
    pub fn is_moving(&self) -> bool {
        self.velocity_m_s
            .iter()
            .chain(self.angular_velocity_rad_s.iter())
            .any(|v| *v != 0.0)
    }
}

impl ObjectMotion {
    /// Range checks and ordering; `key` is the table's dotted path.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        let mut previous_end_s: Option<f64> = None;
        for (i, s) in self.segments.iter().enumerate() {
            let k = format!("{key}.segments[{i}]");
            c.interval(&k, s.start_s, s.duration_s)?;
            for (axis, v) in s.velocity_m_s.iter().enumerate() {
                c.range(
                    &format!("{k}.velocity_m_s[{axis}]"),
                    *v,
                    -MAX_OBJECT_SPEED_M_S,
                    MAX_OBJECT_SPEED_M_S,
                    false,
                )?;
            }
            for (axis, w) in s.angular_velocity_rad_s.iter().enumerate() {
                c.range(
                    &format!("{k}.angular_velocity_rad_s[{axis}]"),
                    *w,
                    -MAX_OBJECT_ANGULAR_RATE_RAD_S,
                    MAX_OBJECT_ANGULAR_RATE_RAD_S,
                    false,
                )?;
            }
            // The integration composes segments in list order; an overlap
            // would make the twist at one instant ambiguous.
            if let Some(end_s) = previous_end_s
                && s.start_s < end_s
            {
                c.fail(
                    &format!("{k}.start_s"),
                    format!(
                        "{} s is before the end of {key}.segments[{}] at {end_s} s, expected \
                         segments in time order that do not overlap",
                        s.start_s,
                        i - 1
                    ),
                )?;
            }
            previous_end_s = Some(s.end_s());
        }
        Ok(())
    }
}

//! Why the joint server refused a command (docs/DESIGN.md §7 (joint server)): one variant per
//! kind, a one-line `Display` naming the joint, the value and the allowed
//! range, a numeric code for the JointState message and a flag bit.

use std::fmt;

/// Why a command was refused. Joints are indices 0..6 (printed as q1..q6,
/// the thesis's names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    /// A field is NaN or infinite (`joint` is `None` for scalars).
    NotFinite {
        field: &'static str,
        joint: Option<usize>,
    },
    /// Segment duration outside `[min_s, max_s]`.
    BadDuration {
        value_s: f64,
        min_s: f64,
        max_s: f64,
    },
    /// Target position outside the joint limits.
    TargetOutOfLimits {
        joint: usize,
        q_rad: f64,
        min_rad: f64,
        max_rad: f64,
    },
    /// |target velocity| above the velocity limit.
    TargetVelocityOutOfLimits {
        joint: usize,
        qd_rad_s: f64,
        limit_rad_s: f64,
    },
    /// The quintic overshoots a joint limit between the endpoints.
    PathOutOfLimits {
        joint: usize,
        extremum_rad: f64,
        min_rad: f64,
        max_rad: f64,
    },
    /// The quintic's peak |velocity| exceeds the limit.
    VelocityInfeasible {
        joint: usize,
        peak_rad_s: f64,
        limit_rad_s: f64,
    },
    /// The quintic's peak |acceleration| exceeds the limit.
    AccelerationInfeasible {
        joint: usize,
        peak_rad_s2: f64,
        limit_rad_s2: f64,
    },
    /// The segment ends moving toward a limit too fast to stop before it at
    /// the acceleration limit: the stop would end at `stop_rad`, past
    /// `bound_rad` (the joint limit `limit_rad` less the brake margin).
    CannotStop {
        joint: usize,
        stop_rad: f64,
        bound_rad: f64,
        limit_rad: f64,
    },
    /// The command's stamp is `age_s` old (negative: in the future).
    Stale { age_s: f64, max_age_s: f64 },
    /// Another publisher commands the arm; it is released after
    /// `released_in_s` more without its commands (`commander`).
    ForeignSource { released_in_s: f64 },
}

impl Rejection {
    /// Numeric code, matching `common::msg::rejection` (1..10).
    pub fn code(&self) -> u32 {
        match self {
            Self::NotFinite { .. } => 1,
            Self::BadDuration { .. } => 2,
            Self::TargetOutOfLimits { .. } => 3,
            Self::TargetVelocityOutOfLimits { .. } => 4,
            Self::PathOutOfLimits { .. } => 5,
            Self::VelocityInfeasible { .. } => 6,
            Self::AccelerationInfeasible { .. } => 7,
            Self::Stale { .. } => 8,
            Self::CannotStop { .. } => 9,
            Self::ForeignSource { .. } => 10,
        }
    }

    /// One bit per kind, `1 << code()`, for a status-flag word that
    /// accumulates the kinds seen.
    pub fn flag_bit(&self) -> u32 {
        1 << self.code()
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NotFinite {
                field,
                joint: Some(j),
            } => {
                write!(f, "rejected: {field} of joint q{} is not finite", j + 1)
            }
            Self::NotFinite { field, joint: None } => write!(f, "rejected: {field} is not finite"),
            Self::BadDuration {
                value_s,
                min_s,
                max_s,
            } => write!(
                f,
                "rejected: segment duration {value_s} s outside [{min_s}, {max_s}] s"
            ),
            Self::TargetOutOfLimits {
                joint,
                q_rad,
                min_rad,
                max_rad,
            } => write!(
                f,
                "rejected: target of joint q{} = {q_rad:.6} rad outside [{min_rad}, {max_rad}] rad",
                joint + 1
            ),
            Self::TargetVelocityOutOfLimits {
                joint,
                qd_rad_s,
                limit_rad_s,
            } => write!(
                f,
                "rejected: target velocity of joint q{} = {qd_rad_s:.6} rad/s outside \
                 [-{limit_rad_s}, {limit_rad_s}] rad/s",
                joint + 1
            ),
            Self::PathOutOfLimits {
                joint,
                extremum_rad,
                min_rad,
                max_rad,
            } => write!(
                f,
                "rejected: segment of joint q{} reaches {extremum_rad:.6} rad, outside \
                 [{min_rad}, {max_rad}] rad",
                joint + 1
            ),
            Self::VelocityInfeasible {
                joint,
                peak_rad_s,
                limit_rad_s,
            } => write!(
                f,
                "rejected: segment of joint q{} peaks at {peak_rad_s:.6} rad/s, limit \
                 {limit_rad_s} rad/s",
                joint + 1
            ),
            Self::AccelerationInfeasible {
                joint,
                peak_rad_s2,
                limit_rad_s2,
            } => write!(
                f,
                "rejected: segment of joint q{} peaks at {peak_rad_s2:.6} rad/s^2, limit \
                 {limit_rad_s2} rad/s^2",
                joint + 1
            ),
            Self::CannotStop {
                joint,
                stop_rad,
                bound_rad,
                limit_rad,
            } => write!(
                f,
                "rejected: joint q{} would end too fast to stop: a stop reaches {stop_rad:.9} \
                 rad, past its braking bound {bound_rad:.9} rad (limit {limit_rad} rad, brake \
                 margin {:e} rad)",
                joint + 1,
                common::trajectory::stopping::BRAKE_MARGIN_RAD
            ),
            Self::Stale { age_s, max_age_s } if age_s < 0.0 => write!(
                f,
                "rejected: command stamp {:.6} s in the future (clock mismatch), allowed \
                 skew {max_age_s} s",
                -age_s
            ),
            Self::Stale { age_s, max_age_s } => write!(
                f,
                "rejected: command is {age_s:.6} s old, maximum age {max_age_s} s"
            ),
            Self::ForeignSource { released_in_s } => write!(
                f,
                "rejected: another publisher commands the arm (one commander at a time); it is \
                 released after {released_in_s:.3} s more without its commands"
            ),
        }
    }
}

impl std::error::Error for Rejection {}

//! What the simulated world does to one frame besides the camera pose: where
//! the (possibly moving) object is at the exposure, and which injected
//! faults hit the frame (`[truth.object_motion]`, `[truth.faults]`,
//! docs/DESIGN.md §6). Pure: the run clock's time comes in.

use common::config::{FaultConfig, ObjectMotion};
use nalgebra::Isometry3;
use sim::faults::FaultSchedule;
use sim::motion::pose_at;

/// The world's timed events, evaluated per frame.
#[derive(Debug, Clone)]
pub struct WorldEvents {
    b_t_o_start: Isometry3<f64>,
    motion: Option<ObjectMotion>,
    faults: FaultSchedule,
    frame_rate_hz: f64,
}

/// One frame's plan.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePlan {
    /// Seconds since the run start at the exposure.
    pub t_s: f64,
    /// The frame's number since the run start: the same for a restarted
    /// camera, so its random drops repeat.
    pub frame_index: u64,
    /// The true object pose at the exposure, bTo.
    pub b_t_o: Isometry3<f64>,
    /// The frame is not published.
    pub dropped: bool,
    /// Per feature: not drawn.
    pub hidden: Vec<bool>,
    /// Extra exposure-to-publish delay, ns.
    pub delay_ns: u64,
}

impl FramePlan {
    /// Features hidden in this frame.
    pub fn hidden_count(&self) -> usize {
        self.hidden.iter().filter(|h| **h).count()
    }

    /// Whether any fault was injected (a `sim/faults` message is due).
    pub fn has_fault(&self) -> bool {
        self.dropped || self.delay_ns > 0 || self.hidden_count() > 0
    }
}

impl WorldEvents {
    pub fn new(
        b_t_o_start: Isometry3<f64>,
        motion: Option<&ObjectMotion>,
        faults: &FaultConfig,
        feature_count: usize,
        frame_rate_hz: f64,
    ) -> Self {
        WorldEvents {
            b_t_o_start,
            motion: motion.cloned(),
            faults: FaultSchedule::new(faults, feature_count),
            frame_rate_hz,
        }
    }

    /// The plan of the frame exposed at `exposure_ns` in a run that
    /// started at `run_start_ns` (an exposure before the start counts as 0).
    pub fn frame(&self, exposure_ns: u64, run_start_ns: u64, feature_count: usize) -> FramePlan {
        let t_s = exposure_ns.saturating_sub(run_start_ns) as f64 * 1e-9;
        let frame_index = (t_s * self.frame_rate_hz).round() as u64;
        let mut hidden = vec![false; feature_count];
        self.faults.fill_hidden_features(t_s, &mut hidden);
        FramePlan {
            t_s,
            frame_index,
            b_t_o: pose_at(&self.b_t_o_start, self.motion.as_ref(), t_s),
            dropped: self.faults.frame_dropped(frame_index, t_s),
            hidden,
            delay_ns: self.faults.publish_delay_ns(t_s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::config::{DelaySpike, FaultWindow, MotionSegment, Occlusion};

    fn events() -> WorldEvents {
        let motion = ObjectMotion {
            segments: vec![MotionSegment {
                start_s: 1.0,
                duration_s: 2.0,
                velocity_m_s: [0.02, 0.0, 0.0],
                angular_velocity_rad_s: [0.0; 3],
            }],
        };
        let faults = FaultConfig {
            frame_drop_windows: vec![FaultWindow {
                start_s: 4.0,
                duration_s: 0.5,
            }],
            occlusions: vec![Occlusion {
                start_s: 5.0,
                duration_s: 1.0,
                features: vec![1, 3],
            }],
            delay_spikes: vec![DelaySpike {
                start_s: 6.0,
                duration_s: 0.2,
                delay_ms: 80.0,
            }],
            ..FaultConfig::default()
        };
        WorldEvents::new(Isometry3::identity(), Some(&motion), &faults, 4, 30.0)
    }

    const START_NS: u64 = 1_000_000_000_000;

    fn at(t_s: f64) -> FramePlan {
        events().frame(START_NS + (t_s * 1e9) as u64, START_NS, 4)
    }

    #[test]
    fn the_object_follows_the_run_clock() {
        assert_eq!(at(0.5).b_t_o, Isometry3::identity());
        let x = |t| at(t).b_t_o.translation.x;
        assert!((x(2.0) - 0.02).abs() < 1e-9, "{}", x(2.0));
        assert!((x(10.0) - 0.04).abs() < 1e-9, "still after the segment");
        assert_eq!(at(2.0).frame_index, 60);
    }

    #[test]
    fn faults_fall_in_their_windows_only() {
        let quiet = at(3.0);
        assert!(!quiet.has_fault(), "{quiet:?}");
        assert!(at(4.2).dropped && !at(4.6).dropped);
        let occluded = at(5.5);
        assert_eq!(occluded.hidden, vec![false, true, false, true]);
        assert_eq!(occluded.hidden_count(), 2);
        assert!(occluded.has_fault() && !occluded.dropped);
        assert_eq!(at(6.1).delay_ns, 80_000_000);
        assert_eq!(at(6.3).delay_ns, 0);
    }

    #[test]
    fn an_exposure_before_the_run_start_counts_as_the_start() {
        let p = events().frame(START_NS - 5, START_NS, 4);
        assert_eq!((p.t_s, p.frame_index), (0.0, 0));
    }
}

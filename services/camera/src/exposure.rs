//! The measured joint state at a camera exposure instant.
//!
//! The joint server publishes q and qd at 1 kHz; a frame is exposed between
//! two of those samples. The camera stamps its frame with the joint state
//! interpolated to the exposure, so that the observer can take the camera's
//! self-motion from the same instant as the image (thesis ch. 4).
//!
//! Interpolation is cubic Hermite on (q, qd) at the two bracketing samples:
//! it uses the measured velocities, is exact for motion cubic in time (the
//! joint server's quintic segments are locally cubic to O(h^4) over 1 ms),
//! and its qd is continuous. Linear interpolation would be exact only for
//! constant velocity and give a qd that jumps at every sample.

use std::collections::VecDeque;

use common::msg::{JointState, Joints};

/// Joint states kept: 256 ms at 1 kHz, more than a frame period plus the
/// render time, so any exposure still being waited for is covered.
pub const HISTORY_SAMPLES: usize = 256;
/// Largest gap between two samples that is still interpolated, ns: 20 lost
/// 1 kHz messages. Across a longer gap (a stalled or restarted joint server)
/// the motion in between is unknown and `at` returns `None`.
pub const MAX_GAP_NS: u64 = 20_000_000;

/// One measured joint state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample {
    /// CLOCK_MONOTONIC time of the measurement, ns.
    pub stamp_ns: u64,
    pub q_rad: Joints,
    pub qd_rad_s: Joints,
}

impl From<&JointState> for JointSample {
    fn from(state: &JointState) -> Self {
        JointSample {
            stamp_ns: state.header.stamp_ns,
            q_rad: state.q_rad,
            qd_rad_s: state.qd_rad_s,
        }
    }
}

/// The last [`HISTORY_SAMPLES`] joint states, in stamp order.
#[derive(Debug, Clone)]
pub struct ExposureInterpolator {
    samples: VecDeque<JointSample>,
    rejected: u64,
}

impl Default for ExposureInterpolator {
    fn default() -> Self {
        Self::new()
    }
}

impl ExposureInterpolator {
    pub fn new() -> Self {
        ExposureInterpolator {
            samples: VecDeque::with_capacity(HISTORY_SAMPLES),
            rejected: 0,
        }
    }

    /// Adds a measurement, dropping the oldest when full. A sample not newer
    /// than the newest one (duplicate, reordered) or with a non-finite value
    /// is not stored and is counted in [`Self::rejected`].
    pub fn push(&mut self, stamp_ns: u64, q_rad: Joints, qd_rad_s: Joints) {
        let newer = self.samples.back().is_none_or(|s| stamp_ns > s.stamp_ns);
        let finite = q_rad.iter().chain(&qd_rad_s).all(|v| v.is_finite());
        if !(newer && finite) {
            self.rejected += 1;
            return;
        }
        if self.samples.len() == HISTORY_SAMPLES {
            self.samples.pop_front();
        }
        self.samples.push_back(JointSample {
            stamp_ns,
            q_rad,
            qd_rad_s,
        });
    }

    /// [`Self::push`] of a received joint-state message.
    pub fn push_state(&mut self, state: &JointState) {
        let s = JointSample::from(state);
        self.push(s.stamp_ns, s.q_rad, s.qd_rad_s);
    }

    /// Samples refused so far (not newer than the newest, or not finite).
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    pub fn oldest_stamp_ns(&self) -> Option<u64> {
        self.samples.front().map(|s| s.stamp_ns)
    }

    pub fn newest_stamp_ns(&self) -> Option<u64> {
        self.samples.back().map(|s| s.stamp_ns)
    }

    /// (q rad, qd rad/s) at `exposure_ns`; `None` outside the buffered span
    /// (after the newest sample: wait for the next one; before the oldest:
    /// too late) or inside a gap longer than [`MAX_GAP_NS`].
    pub fn at(&self, exposure_ns: u64) -> Option<(Joints, Joints)> {
        // Samples at or before the exposure.
        let before = self.samples.partition_point(|s| s.stamp_ns <= exposure_ns);
        let a = self.samples.get(before.checked_sub(1)?)?;
        if a.stamp_ns == exposure_ns {
            return Some((a.q_rad, a.qd_rad_s));
        }
        let b = self.samples.get(before)?;
        let gap_ns = b.stamp_ns - a.stamp_ns;
        if gap_ns > MAX_GAP_NS {
            return None;
        }
        Some(hermite(
            a,
            b,
            (exposure_ns - a.stamp_ns) as f64 / gap_ns as f64,
        ))
    }
}

/// Cubic Hermite between samples a and b at s = (t - t_a) / h in [0, 1):
/// q(s) = h00 q_a + h10 h qd_a + h01 q_b + h11 h qd_b, and its time derivative.
fn hermite(a: &JointSample, b: &JointSample, s: f64) -> (Joints, Joints) {
    let h_s = (b.stamp_ns - a.stamp_ns) as f64 * 1e-9;
    let (s2, s3) = (s * s, s * s * s);
    let (h00, h10, h01, h11) = (
        2.0 * s3 - 3.0 * s2 + 1.0,
        s3 - 2.0 * s2 + s,
        -2.0 * s3 + 3.0 * s2,
        s3 - s2,
    );
    // d/ds of the basis; d/dt = (d/ds) / h.
    let (d00, d10, d01, d11) = (
        6.0 * s2 - 6.0 * s,
        3.0 * s2 - 4.0 * s + 1.0,
        -6.0 * s2 + 6.0 * s,
        3.0 * s2 - 2.0 * s,
    );
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    for j in 0..q.len() {
        let (qa, qb) = (a.q_rad[j], b.q_rad[j]);
        let (va, vb) = (a.qd_rad_s[j] * h_s, b.qd_rad_s[j] * h_s);
        q[j] = h00 * qa + h10 * va + h01 * qb + h11 * vb;
        qd[j] = (d00 * qa + d10 * va + d01 * qb + d11 * vb) / h_s;
    }
    (q, qd)
}

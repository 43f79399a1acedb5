//! The runtime's inputs: everything that arrived since the previous step.

use common::bus::BusError;
use common::msg::PoseEstimate;

use super::Runtime;
use crate::inputs::usable_pixels;
use crate::law::Frame;

impl Runtime<'_> {
    /// Takes everything that arrived since the previous step.
    pub(super) fn receive(&mut self, now: u64, min_features: usize) -> Result<(), BusError> {
        let (rejections, warning) = (&mut self.rejections, &mut self.warning);
        let mut latest_joint = None;
        self.ports.joint_state.drain(|js| {
            if let Some(line) = rejections.note(js) {
                *warning = line;
            }
            latest_joint = Some(*js);
        })?;
        if let Some(js) = latest_joint {
            self.joint = Some((js, now));
        }
        let desired = &self.s.desired_px;
        let mut latest_frame = None;
        self.ports.features.drain(|f| {
            if let Some(measured_px) = usable_pixels(f, desired, min_features) {
                let origin_ns = f.header.origin_ns;
                latest_frame = Some(Frame {
                    measured_px,
                    q_exposure_rad: f.q_at_exposure_rad,
                    origin_ns,
                    received_ns: now,
                    stamp_ns: if origin_ns > 0 { origin_ns } else { now },
                    fresh: true,
                });
            }
        })?;
        if latest_frame.is_some() {
            self.frame = latest_frame;
        }
        let finite = |p: &PoseEstimate| {
            let t = p.b_t_o.to_isometry().to_homogeneous();
            t.iter().all(|x| x.is_finite())
        };
        let mut estimate = None;
        self.ports.pose.drain(|p| {
            if p.valid != 0 && finite(p) {
                estimate = Some(*p);
            }
        })?;
        if estimate.is_some() {
            self.pose = estimate;
        }
        Ok(())
    }
}

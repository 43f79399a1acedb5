//! Reading the inputs of a control step: usable features, the joint
//! server's reference, and its rejections.

use common::msg::{Features, JointState, MAX_FEATURES, joint_status, rejection};
use common::trajectory::JointRef;

/// Logs joint-server rejections once per change: a new reason, or the first
/// rejection after accepted commands. Counts, not the `COMMAND_REJECTED`
/// bit, so that a rejection flagged in one 1 kHz state is not missed.
#[derive(Default)]
pub struct RejectionLog {
    seen: Option<(u64, u64)>,
    /// Code of the rejection run in progress, if any.
    code: Option<u32>,
}

impl RejectionLog {
    /// Returns the warning line when a new kind of rejection shows up.
    pub fn note(&mut self, js: &JointState) -> Option<String> {
        let counts = (js.commands_accepted, js.commands_rejected);
        let (accepted_before, rejected_before) = self.seen.unwrap_or(counts);
        self.seen = Some(counts);
        if counts.0 > accepted_before && counts.1 == rejected_before && self.code.is_some() {
            tracing::info!("joint server accepts commands again");
            self.code = None;
        }
        if counts.1 <= rejected_before && js.status_flags & joint_status::COMMAND_REJECTED == 0 {
            return None;
        }
        if self.code == Some(js.last_rejection) {
            return None;
        }
        self.code = Some(js.last_rejection);
        let text = format!(
            "joint server rejected a command: {} (code {}, {} rejected so far)",
            rejection::name(js.last_rejection),
            js.last_rejection,
            js.commands_rejected
        );
        tracing::warn!("{text}");
        Some(text)
    }
}

/// The joint server's reference (where its next quintic starts).
pub fn reference_of(js: &JointState) -> JointRef {
    JointRef {
        q: js.q_ref_rad,
        qd: js.qd_ref_rad_s,
        qdd: js.qdd_ref_rad_s2,
    }
}

/// Measured pixels per model point if at least `min` valid features have a
/// reference; `None` otherwise (the frame does not count as vision).
pub fn usable_pixels(
    f: &Features,
    desired_px: &[Option<[f64; 2]>],
    min: usize,
) -> Option<Vec<Option<[f64; 2]>>> {
    let mut pixels = vec![None; desired_px.len()];
    let mut count = 0;
    for item in f.items.iter().take((f.count as usize).min(MAX_FEATURES)) {
        let index = item.model_index as usize;
        let finite = item.u_px.is_finite() && item.v_px.is_finite();
        if item.valid != 0 && finite && desired_px.get(index).is_some_and(|d| d.is_some()) {
            count += usize::from(pixels[index].is_none());
            pixels[index] = Some([item.u_px, item.v_px]);
        }
    }
    (count >= min).then_some(pixels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::msg::Feature;

    fn state(accepted: u64, rejected: u64, code: u32) -> JointState {
        JointState {
            commands_accepted: accepted,
            commands_rejected: rejected,
            last_rejection: code,
            ..Default::default()
        }
    }

    #[test]
    fn rejections_are_reported_once_per_change() {
        let mut log = RejectionLog::default();
        // Rejections before this process started are not ours to report.
        assert!(log.note(&state(5, 2, rejection::STALE)).is_none());
        let line = log.note(&state(5, 3, rejection::VELOCITY_INFEASIBLE));
        assert!(line.is_some_and(|l| l.contains("velocity limits")));
        assert!(
            log.note(&state(5, 4, rejection::VELOCITY_INFEASIBLE))
                .is_none()
        );
        assert!(log.note(&state(5, 5, rejection::CANNOT_STOP)).is_some());
        assert!(log.note(&state(6, 5, rejection::CANNOT_STOP)).is_none());
        // The same reason again after an accepted command is a new episode.
        assert!(log.note(&state(6, 6, rejection::CANNOT_STOP)).is_some());
    }

    #[test]
    fn frames_need_enough_valid_features_with_a_reference() {
        let desired = vec![Some([1.0, 2.0]), None, Some([3.0, 4.0]), Some([5.0, 6.0])];
        let mut f = Features {
            count: 4,
            ..Default::default()
        };
        let feature = |model_index, valid, u_px| Feature {
            model_index,
            valid,
            u_px,
            v_px: 10.0,
        };
        f.items[0] = feature(0, 1, 100.0);
        f.items[1] = feature(1, 1, 100.0); // no reference
        f.items[2] = feature(2, 0, 100.0); // lost
        f.items[3] = feature(3, 1, f64::NAN);
        assert!(usable_pixels(&f, &desired, 2).is_none());
        f.items[3] = feature(3, 1, 200.0);
        let pixels = usable_pixels(&f, &desired, 2).expect("two usable");
        assert_eq!(
            pixels,
            vec![Some([100.0, 10.0]), None, None, Some([200.0, 10.0])]
        );
        f.items[4] = feature(9, 1, 1.0); // beyond count: ignored
        assert_eq!(usable_pixels(&f, &desired, 3), None);
    }
}

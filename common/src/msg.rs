//! The message contract between the cavs processes (docs/DESIGN.md §4 (messages)).
//!
//! Every payload is `#[repr(C)]`, fixed size, heap free and carries a [`Header`].
//! Each type has an explicit, stable iceoryx2 type name `cavs::<Name>` so that
//! the Python and C++ bindings can open our services with a struct of the same
//! layout. Angles are radians, lengths metres, times CLOCK_MONOTONIC
//! nanoseconds unless a field name says otherwise. Poses are `xyz` (the child
//! origin in the parent frame) plus z-y-x angles, R = Rz(phi) Ry(alpha) Rx(psi)
//! (docs/DESIGN.md §5 (frames)).

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

mod control;
mod features;
mod planning;
pub use control::*;
pub use planning::*;

/// Number of robot joints.
pub const JOINTS: usize = 6;
/// Largest number of image features a [`Features`] message carries.
pub const MAX_FEATURES: usize = 32;
/// Width of an [`ImageFrame`] in pixels (Sony XC-HR70, thesis Table 6.1).
pub const IMAGE_WIDTH_PX: usize = 1024;
/// Height of an [`ImageFrame`] in pixels.
pub const IMAGE_HEIGHT_PX: usize = 768;
/// Largest number of planned configurations in a [`CollisionRequest`].
pub const MAX_PLAN_STEPS: usize = 16;
/// Bytes of a fixed-size text field (process names, error lines).
pub const TEXT_BYTES: usize = 160;

/// A joint-space vector, one entry per joint.
pub type Joints = [f64; JOINTS];

/// Present at the start of every payload.
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    ZeroCopySend,
    Serialize,
    Deserialize,
    PlacementDefault,
)]
#[type_name("cavs::Header")]
#[repr(C)]
pub struct Header {
    /// CLOCK_MONOTONIC time the message was sent, ns.
    pub stamp_ns: u64,
    /// Per-publisher sequence number, starting at 1; a gap means a lost message.
    pub seq: u64,
    /// Exposure time of the camera frame this message derives from, ns; 0 if none.
    pub origin_ns: u64,
    /// When the producer received the input this message was computed from
    /// (CLOCK_MONOTONIC, ns; 0 if none): with `stamp_ns` it splits a hop into
    /// transport (previous stamp -> input_ns) and work (input_ns -> stamp).
    pub input_ns: u64,
}

/// A rigid pose: `xyz_m` is the child frame's origin in the parent frame,
/// `zyx_rad` = (phi, alpha, psi) with R = Rz(phi) Ry(alpha) Rx(psi).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, PlacementDefault,
)]
#[type_name("cavs::Pose")]
#[repr(C)]
pub struct Pose {
    pub xyz_m: [f64; 3],
    pub zyx_rad: [f64; 3],
}

impl Pose {
    /// The message form of a rigid transform.
    pub fn from_isometry(t: &nalgebra::Isometry3<f64>) -> Pose {
        let v = t.translation.vector;
        Pose {
            xyz_m: [v.x, v.y, v.z],
            zyx_rad: crate::geometry::zyx_from_rotation(t.rotation),
        }
    }

    /// The rigid transform this message pose denotes.
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::from(nalgebra::Vector3::from(self.xyz_m)),
            crate::geometry::rotation_from_zyx(self.zyx_rad),
        )
    }
}

/// Bits of [`JointState::status_flags`].
pub mod joint_status {
    /// The most recent command was rejected (see `last_rejection`).
    pub const COMMAND_REJECTED: u32 = 1 << 0;
    /// The watchdog fired: no command for 3 segment durations, braking or braked.
    pub const WATCHDOG: u32 = 1 << 1;
    /// The reference is braking to rest (watchdog or limit ahead).
    pub const BRAKING: u32 = 1 << 2;
    /// The reference is at rest.
    pub const AT_REST: u32 = 1 << 3;
    /// The loop missed at least one deadline since the previous message.
    pub const OVERRUN: u32 = 1 << 4;
    /// The process runs with real-time scheduling (SCHED_FIFO).
    pub const REALTIME: u32 = 1 << 5;
}

/// Codes of [`JointState::last_rejection`]: why the joint server refused a command.
pub mod rejection {
    pub const NONE: u32 = 0;
    pub const NOT_FINITE: u32 = 1;
    pub const BAD_DURATION: u32 = 2;
    pub const TARGET_OUT_OF_LIMITS: u32 = 3;
    pub const TARGET_VELOCITY_OUT_OF_LIMITS: u32 = 4;
    pub const PATH_OUT_OF_LIMITS: u32 = 5;
    pub const VELOCITY_INFEASIBLE: u32 = 6;
    pub const ACCELERATION_INFEASIBLE: u32 = 7;
    pub const STALE: u32 = 8;
    /// The segment would end moving toward a limit too fast to brake before it.
    pub const CANNOT_STOP: u32 = 9;
    /// Another publisher commands the arm (one commander at a time).
    pub const FOREIGN_SOURCE: u32 = 10;

    /// Stable snake-case key of a rejection code (summary and campaign files).
    pub fn key(code: u32) -> &'static str {
        match code {
            NONE => "none",
            NOT_FINITE => "not_finite",
            BAD_DURATION => "bad_duration",
            TARGET_OUT_OF_LIMITS => "target_out_of_limits",
            TARGET_VELOCITY_OUT_OF_LIMITS => "target_velocity_out_of_limits",
            PATH_OUT_OF_LIMITS => "path_out_of_limits",
            VELOCITY_INFEASIBLE => "velocity_infeasible",
            ACCELERATION_INFEASIBLE => "acceleration_infeasible",
            STALE => "stale",
            CANNOT_STOP => "cannot_stop",
            FOREIGN_SOURCE => "foreign_source",
            _ => "unknown",
        }
    }

    /// Human-readable name of a rejection code.
    pub fn name(code: u32) -> &'static str {
        match code {
            NONE => "none",
            NOT_FINITE => "not finite",
            BAD_DURATION => "bad segment duration",
            TARGET_OUT_OF_LIMITS => "target outside the joint limits",
            TARGET_VELOCITY_OUT_OF_LIMITS => "target velocity outside the velocity limits",
            PATH_OUT_OF_LIMITS => "segment leaves the joint limits",
            VELOCITY_INFEASIBLE => "segment exceeds the velocity limits",
            ACCELERATION_INFEASIBLE => "segment exceeds the acceleration limits",
            STALE => "stale command",
            CANNOT_STOP => "segment ends too fast to brake before a joint limit",
            FOREIGN_SOURCE => "another publisher commands the arm",
            _ => "unknown",
        }
    }
}

/// `{ns}/robot/joint_state`, 1 kHz, joint-server -> all.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::JointState")]
#[repr(C)]
pub struct JointState {
    pub header: Header,
    /// Measured joint positions, rad.
    pub q_rad: Joints,
    /// Measured joint velocities, rad/s.
    pub qd_rad_s: Joints,
    /// Interpolated reference the PID tracks, rad.
    pub q_ref_rad: Joints,
    /// Reference velocity, rad/s.
    pub qd_ref_rad_s: Joints,
    /// Reference acceleration, rad/s^2.
    pub qdd_ref_rad_s2: Joints,
    /// Actuator torque applied this cycle, N m (simulated drives).
    pub torque_nm: Joints,
    /// [`joint_status`] bits.
    pub status_flags: u32,
    /// [`rejection`] code of the most recent rejected command.
    pub last_rejection: u32,
    /// `header.seq` of the most recently accepted [`JointCommand`], 0 if none.
    pub last_command_seq: u64,
    /// Commands accepted since start.
    pub commands_accepted: u64,
    /// Commands rejected since start.
    pub commands_rejected: u64,
    /// Wake-up lateness of this cycle against its absolute deadline, ns.
    pub loop_lateness_ns: u64,
    /// Cycles whose deadline had already passed by more than one period, since start.
    pub overruns: u64,
}

/// `{ns}/robot/joint_command`, 10-30 Hz, controller -> joint-server.
///
/// Starts a quintic from the current reference (q, qd, qdd) that reaches
/// (`q_target_rad`, `qd_target_rad_s`, 0) after `duration_s` (docs/DESIGN.md §7 (joint server)).
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::JointCommand")]
#[repr(C)]
pub struct JointCommand {
    pub header: Header,
    pub q_target_rad: Joints,
    pub qd_target_rad_s: Joints,
    /// Segment duration, s.
    pub duration_s: f64,
}

/// `{ns}/camera/image`, 30 Hz, camera -> tracker. Mono 8 bit, row-major,
/// stride = `width_px`. `header.origin_ns` is the exposure time.
#[derive(Debug, Clone, Copy, ZeroCopySend, PlacementDefault)]
#[type_name("cavs::ImageFrame")]
#[repr(C)]
pub struct ImageFrame {
    pub header: Header,
    pub width_px: u32,
    pub height_px: u32,
    /// Measured joint positions interpolated to the exposure time, rad.
    pub q_at_exposure_rad: Joints,
    /// Measured joint velocities at the exposure time, rad/s.
    pub qd_at_exposure_rad_s: Joints,
    pub pixels: [u8; IMAGE_WIDTH_PX * IMAGE_HEIGHT_PX],
}

/// One tracked image feature.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, PlacementDefault,
)]
#[type_name("cavs::Feature")]
#[repr(C)]
pub struct Feature {
    /// Index of the object model point this feature is (thesis Table 6.4 order).
    pub model_index: u32,
    /// 1 if tracked in this frame, 0 if lost.
    pub valid: u32,
    pub u_px: f64,
    pub v_px: f64,
}

/// `{ns}/vision/features`, 30 Hz, tracker -> observer, controller.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::Features")]
#[repr(C)]
pub struct Features {
    pub header: Header,
    /// `header.seq` of the [`ImageFrame`] these come from.
    pub frame_seq: u64,
    /// Measured joint positions at the exposure (from the frame), rad: the
    /// measurement and the camera pose it was taken from travel together.
    pub q_at_exposure_rad: Joints,
    /// Measured joint velocities at the exposure, rad/s.
    pub qd_at_exposure_rad_s: Joints,
    /// Number of used entries of `items`.
    pub count: u32,
    pub _pad: u32,
    pub items: [Feature; MAX_FEATURES],
}

/// `{ns}/vision/pose`, 30 Hz, observer -> controller (EKF, thesis ch. 4).
#[derive(Debug, Clone, Copy, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::PoseEstimate")]
#[repr(C)]
pub struct PoseEstimate {
    pub header: Header,
    /// Object pose in the camera frame, cTo.
    pub c_t_o: Pose,
    /// Object twist in the base frame: (v m/s, omega rad/s).
    pub object_twist_base: [f64; 6],
    /// 12x12 state covariance, row-major, state order (xyz, zyx, v, omega).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 144],
    /// Object pose in the base frame through the measured joint state, bTo.
    pub b_t_o: Pose,
    /// Features used in the update.
    pub features_used: u32,
    /// 1 once the filter is initialised and consistent.
    pub valid: u32,
}

/// Request on `{ns}/safety/collision`: is the planned motion collision free
/// (`kind` = `PLAN`), or how much of a box centred on q_k is (`BOX`)?
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::CollisionRequest")]
#[repr(C)]
pub struct CollisionRequest {
    pub header: Header,
    pub q_current_rad: Joints,
    /// Number of used entries of `plan_rad` (`PLAN`; 0 for `BOX`).
    pub steps: u32,
    /// [`collision_request_kind`] code.
    pub kind: u32,
    pub plan_rad: [Joints; MAX_PLAN_STEPS],
    /// `BOX`: the half widths h of the box [q_k - h, q_k + h] asked for, rad.
    pub box_half_rad: Joints,
}

/// Codes of [`CollisionRequest::kind`].
pub mod collision_request_kind {
    /// Check the plan q_k -> q(1|k) -> ... (eq. 6.43, bisection 6.62).
    pub const PLAN: u32 = 0;
    /// Certify the box [q_k - s h, q_k + s h] with the largest s <= 1 the
    /// distance at q_k allows: `FREE` when s = 1, `BOUNDED` when s < 1.
    pub const BOX: u32 = 1;
}

/// Codes of [`CollisionResponse::verdict`].
pub mod collision_verdict {
    /// The whole planned sequence is certified free.
    pub const FREE: u32 = 0;
    /// Not certified; `box_*` is a collision-free box around the current q.
    pub const BOUNDED: u32 = 1;
    /// The current configuration is in collision (or touching): do not move.
    pub const COLLISION: u32 = 2;
}

/// Response on `{ns}/safety/collision`.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::CollisionResponse")]
#[repr(C)]
pub struct CollisionResponse {
    pub header: Header,
    /// `header.seq` of the request answered.
    pub request_seq: u64,
    /// [`collision_verdict`] code.
    pub verdict: u32,
    /// Number of plan steps certified free.
    pub certified_steps: u32,
    /// Collision-free joint box, rad (DCC bisection, thesis 6.62).
    pub box_min_rad: Joints,
    pub box_max_rad: Joints,
    /// Minimum distance robot-obstacles at the current q, m.
    pub clearance_m: f64,
}

/// Codes of [`Status::state`].
pub mod process_state {
    pub const STARTING: u32 = 0;
    pub const RUNNING: u32 = 1;
    pub const DEGRADED: u32 = 2;
    pub const STOPPING: u32 = 3;
    pub const FAILED: u32 = 4;
    pub const FINISHED: u32 = 5;
}

/// `{ns}/status/<process>`, 1-10 Hz, every process.
#[derive(Debug, Clone, Copy, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::Status")]
#[repr(C)]
pub struct Status {
    pub header: Header,
    /// NUL-padded process name.
    #[serde(with = "BigArray")]
    pub process: [u8; TEXT_BYTES],
    /// [`process_state`] code.
    pub state: u32,
    pub _pad: u32,
    /// Loop iterations since start.
    pub cycles: u64,
    /// Nominal loop period, ns (0 for event-driven loops).
    pub period_ns: u64,
    /// Deadlines missed since start.
    pub overruns: u64,
    /// Wake-up lateness (or input latency) over the last window, ns.
    pub lateness_p50_ns: u64,
    pub lateness_p99_ns: u64,
    pub lateness_max_ns: u64,
    /// Time spent working per iteration over the last window, ns.
    pub work_p50_ns: u64,
    pub work_p99_ns: u64,
    /// Errors since start.
    pub errors: u64,
    /// NUL-padded most recent error line.
    #[serde(with = "BigArray")]
    pub last_error: [u8; TEXT_BYTES],
}

/// `{ns}/sim/truth`, 100 Hz, sim side only: never read by controllers.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::SimTruth")]
#[repr(C)]
pub struct SimTruth {
    pub header: Header,
    /// Measured joint state the truth was computed from, rad.
    pub q_rad: Joints,
    /// True camera pose in the base frame, bTc.
    pub b_t_c: Pose,
    /// True object pose in the base frame, bTo.
    pub b_t_o: Pose,
    /// True minimum distance robot-obstacles, m (0: contact or penetration),
    /// by the independent oracle `sim::clearance`.
    pub clearance_m: f64,
}

/// `{ns}/sim/faults`, sim side only: one message per camera frame with an
/// injected fault ([truth.faults]); `header.origin_ns` is the exposure time.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize, Deserialize, PlacementDefault)]
#[type_name("cavs::InjectedFault")]
#[repr(C)]
pub struct InjectedFault {
    pub header: Header,
    /// The frame's index since the run start (exposure time x frame rate).
    pub frame_index: u64,
    /// 1: the frame was dropped (never published on camera/image).
    pub dropped: u32,
    /// Features not drawn in this frame (occlusion windows).
    pub hidden_features: u32,
    /// Extra exposure-to-publish delay of this frame, ns (delay spikes).
    pub delay_ns: u64,
}

/// Writes `text` into a NUL-padded fixed field, cutting at a char boundary.
pub fn write_text(field: &mut [u8; TEXT_BYTES], text: &str) {
    let mut end = text.len().min(TEXT_BYTES - 1);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    field.fill(0);
    field[..end].copy_from_slice(&text.as_bytes()[..end]);
}

/// Reads a NUL-padded fixed field written by [`write_text`].
pub fn read_text(field: &[u8; TEXT_BYTES]) -> String {
    let end = field.iter().position(|&b| b == 0).unwrap_or(TEXT_BYTES);
    String::from_utf8_lossy(&field[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_fields_round_trip_and_cut_at_char_boundaries() {
        let mut field = [0u8; TEXT_BYTES];
        write_text(&mut field, "joint-server");
        assert_eq!(read_text(&field), "joint-server");
        let long = "é".repeat(TEXT_BYTES);
        write_text(&mut field, &long);
        let back = read_text(&field);
        assert!(back.len() < TEXT_BYTES && back.chars().all(|c| c == 'é'));
    }

    #[test]
    fn poses_round_trip_through_the_message_form() {
        let t = crate::geometry::pose_from_spec([0.1, -0.2, 0.3], "Rz(30) Ry(-20) Rx(10)")
            .expect("pose");
        let back = Pose::from_isometry(&t).to_isometry();
        assert!((back.translation.vector - t.translation.vector).norm() < 1e-15);
        assert!(back.rotation.angle_to(&t.rotation) < 1e-12);
    }

    #[test]
    fn payload_sizes_are_fixed_and_frame_holds_a_full_image() {
        assert!(size_of::<ImageFrame>() >= IMAGE_WIDTH_PX * IMAGE_HEIGHT_PX);
        assert_eq!(size_of::<Header>(), 32);
        assert_eq!(size_of::<Feature>(), 24);
        assert_eq!(size_of::<PoseEstimate>() % 8, 0);
        // No padding: the layout a C struct of the same fields has.
        assert_eq!(size_of::<InjectedFault>(), 32 + 8 + 4 + 4 + 8);
    }
}

//! The scenario file's structure (docs/DESIGN.md §6 (truth and model)). Every table rejects unknown
//! keys; ranges are checked in `validate.rs`.

use serde::{Deserialize, Serialize};

use super::{
    CollisionConfig, FaultConfig, MpcConfig, ObjectMotion, ObserverConfig, RenderConfig,
    TrackerConfig,
};
use crate::camera::CameraIntrinsics;
use crate::msg::Joints;

/// A scenario file: what is true about the world, and what the controller
/// side believes about it.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub scenario: ScenarioInfo,
    pub robot: RobotConfig,
    pub joint_server: JointServerConfig,
    /// Read only by `sim` and the sim-side processes.
    pub truth: Truth,
    /// What the controller side believes (never the truth).
    pub model: Model,
    /// The task, shown to the robot as a reference image (teach-by-showing).
    pub teach: Teach,
    /// The scripted motion `jog` plays by default.
    #[serde(default)]
    pub demo: Demo,
}

/// Where the camera must end up: the teach step renders the reference image
/// from this pose relative to the TRUE object (sim side only).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Teach {
    /// Desired camera pose in the object frame, oTc.
    pub camera_in_object: PoseSpec,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioInfo {
    pub name: String,
    #[serde(default)]
    pub description: String,
}

/// Limits both sides agree on (thesis Tables 6.2, 6.3).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Joint-position limits, rad (Table 6.2).
    pub q_min_rad: Joints,
    pub q_max_rad: Joints,
    /// Full joint-velocity limits, rad/s (Table 6.3), before `velocity_scale`.
    pub qd_max_rad_s: Joints,
    /// Fraction of `qd_max_rad_s` allowed in this scenario (the experiment: 0.05).
    pub velocity_scale: f64,
    /// Joint-acceleration limits, rad/s^2 (not in the thesis; a tuning value).
    pub qdd_max_rad_s2: Joints,
    /// Configuration at the start of a run, rad.
    pub q_start_rad: Joints,
}

impl RobotConfig {
    /// Velocity limits in force: `qd_max_rad_s * velocity_scale`.
    pub fn scaled_qd_max_rad_s(&self) -> Joints {
        self.qd_max_rad_s.map(|v| v * self.velocity_scale)
    }
}

/// The 1 kHz real-time side (thesis 6.9.1).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointServerConfig {
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// Brake to rest when no command arrived for this many segment durations.
    pub watchdog_segments: f64,
    /// Commands whose stamp is older than this are rejected as stale, s.
    pub command_max_age_s: f64,
    /// Accepted segment durations, s.
    pub min_segment_s: f64,
    pub max_segment_s: f64,
    /// SCHED_FIFO priority to ask for (1-99), 0 to not try. Never required.
    pub realtime_priority: i32,
    /// Optional: the CPU the joint server's loop is pinned to; the launcher
    /// then starts every other process on the remaining CPUs, so nothing else
    /// wakes on the loop's core (README "Joint loop"). Absent: no pinning.
    #[serde(default)]
    pub cpu_affinity: Option<usize>,
    /// Per-joint PID gains of the drive controller: N m/rad, N m/(rad s), N m s/rad.
    pub kp: Joints,
    pub ki: Joints,
    pub kd: Joints,
}

/// A pose in thesis notation: T = Txyz(xyz_m) R1 R2 ... with the rotations of
/// `rot_deg` ("Rz(90) Rx(-12.5)") about current axes (docs/DESIGN.md §5 (frames)).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    pub xyz_m: [f64; 3],
    #[serde(default)]
    pub rot_deg: String,
}

/// The true world, seen only by the simulation.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Truth {
    /// True camera pose in the flange frame, eTc.
    pub e_t_c: PoseSpec,
    /// True object pose in the base frame, bTo.
    pub object_pose: PoseSpec,
    /// True object feature points in the object frame, m.
    pub object_points_m: Vec<[f64; 3]>,
    pub camera: CameraIntrinsics,
    pub drives: Drives,
    #[serde(default)]
    pub render: RenderConfig,
    /// The real robot and obstacle geometry, for the TRUE clearance in
    /// `sim/truth`. Absent: the obstacles are where the model believes
    /// (`[model.collision]`), as in the thesis, where they were measured.
    #[serde(default)]
    pub collision: Option<CollisionConfig>,
    /// How the object moves during the run (`[truth.object_motion]`,
    /// piecewise-constant twist in the base frame). Absent: it stays at
    /// `object_pose`.
    #[serde(default)]
    pub object_motion: Option<ObjectMotion>,
    /// Camera faults: frame drops, occlusions, delay spikes
    /// (`[truth.faults]`). Absent: none.
    #[serde(default)]
    pub faults: FaultConfig,
}

/// The simulated joint drives: joint-side inertia and friction per joint.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Drives {
    /// Motor plus reflected link inertia, kg m^2.
    pub inertia_kgm2: Joints,
    pub viscous_nms_per_rad: Joints,
    pub coulomb_nm: Joints,
    /// Actuator torque saturation, N m.
    pub torque_limit_nm: Joints,
}

/// The controller side's beliefs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// Hand-measured camera pose in the flange frame (thesis 6.9.1).
    pub e_t_c: PoseSpec,
    /// Rough ("ball-park") object pose in the base frame.
    pub object_pose: PoseSpec,
    /// Object model points in the object frame, m (Table 6.4).
    pub object_points_m: Vec<[f64; 3]>,
    /// Manual intrinsics (Table 6.1).
    pub camera: CameraIntrinsics,
    pub dls: DlsConfig,
    #[serde(default)]
    pub tracker: TrackerConfig,
    #[serde(default)]
    pub observer: ObserverConfig,
    /// Robot and obstacle geometry the collision service believes.
    #[serde(default)]
    pub collision: CollisionConfig,
    #[serde(default)]
    pub mpc: MpcConfig,
}

/// Damped least-squares inverse, thesis Appendix C (C.3).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DlsConfig {
    pub kappa_max: f64,
    /// Size of the singular region in terms of sigma_6.
    pub eps: f64,
}

/// A list of joint targets played in order.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Demo {
    #[serde(default)]
    pub waypoints: Vec<Waypoint>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    pub q_rad: Joints,
    /// Time to reach the target from the previous one, s.
    pub duration_s: f64,
    /// Time to stay at the target afterwards, s.
    #[serde(default)]
    pub dwell_s: f64,
}

//! Range and consistency checks of a parsed scenario; the first failure is
//! reported with its key and the allowed range.

use std::path::Path;

use super::motion::MAX_SCHEDULE_TIME_S;
use super::{ConfigError, PoseSpec, Scenario};
use crate::camera::CameraIntrinsics;
use crate::msg::{IMAGE_HEIGHT_PX, IMAGE_WIDTH_PX, Joints, MAX_FEATURES};

/// Range checks that name the key and the allowed range; shared by the
/// per-service config sections.
pub(crate) struct Checker<'a> {
    file: &'a Path,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(file: &'a Path) -> Self {
        Checker { file }
    }

    pub(crate) fn fail(&self, key: &str, message: String) -> Result<(), ConfigError> {
        Err(ConfigError::new(self.file, key, message))
    }

    /// `lo < value <= hi` (open below) or `lo <= value <= hi`.
    pub(crate) fn range(
        &self,
        key: &str,
        value: f64,
        lo: f64,
        hi: f64,
        open_low: bool,
    ) -> Result<(), ConfigError> {
        let ok =
            value.is_finite() && if open_low { value > lo } else { value >= lo } && value <= hi;
        if ok {
            return Ok(());
        }
        let low = if open_low { "(" } else { "[" };
        self.fail(
            key,
            format!("{value} is out of range, expected a number in {low}{lo}, {hi}]"),
        )
    }

    /// A scheduled window: `{key}.start_s` in [0, MAX_SCHEDULE_TIME_S] and
    /// `{key}.duration_s` in (0, MAX_SCHEDULE_TIME_S].
    pub(crate) fn interval(
        &self,
        key: &str,
        start_s: f64,
        duration_s: f64,
    ) -> Result<(), ConfigError> {
        self.range(
            &format!("{key}.start_s"),
            start_s,
            0.0,
            MAX_SCHEDULE_TIME_S,
            false,
        )?;
        self.range(
            &format!("{key}.duration_s"),
            duration_s,
            0.0,
            MAX_SCHEDULE_TIME_S,
            true,
        )
    }

    pub(crate) fn each(
        &self,
        key: &str,
        values: &Joints,
        lo: f64,
        hi: f64,
        open_low: bool,
    ) -> Result<(), ConfigError> {
        for (j, v) in values.iter().enumerate() {
            self.range(&format!("{key}[{j}]"), *v, lo, hi, open_low)?;
        }
        Ok(())
    }

    pub(crate) fn pose(&self, key: &str, pose: &PoseSpec) -> Result<(), ConfigError> {
        for (i, v) in pose.xyz_m.iter().enumerate() {
            self.range(&format!("{key}.xyz_m[{i}]"), *v, -10.0, 10.0, false)?;
        }
        match pose.to_isometry() {
            Ok(_) => Ok(()),
            Err(e) => self.fail(&format!("{key}.rot_deg"), e),
        }
    }

    pub(crate) fn camera(&self, key: &str, c: &CameraIntrinsics) -> Result<(), ConfigError> {
        self.range(&format!("{key}.focal_m"), c.focal_m, 0.0, 1.0, true)?;
        self.range(&format!("{key}.ku_px_per_m"), c.ku_px_per_m, 0.0, 1e9, true)?;
        self.range(&format!("{key}.kv_px_per_m"), c.kv_px_per_m, 0.0, 1e9, true)?;
        let deg = std::f64::consts::PI / 180.0;
        self.range(
            &format!("{key}.skew_rad"),
            c.skew_rad,
            45.0 * deg,
            135.0 * deg,
            false,
        )?;
        if c.width_px == 0 || c.width_px as usize > IMAGE_WIDTH_PX {
            self.fail(
                &format!("{key}.width_px"),
                format!(
                    "{} is out of range, expected 1..={IMAGE_WIDTH_PX}",
                    c.width_px
                ),
            )?;
        }
        if c.height_px == 0 || c.height_px as usize > IMAGE_HEIGHT_PX {
            self.fail(
                &format!("{key}.height_px"),
                format!(
                    "{} is out of range, expected 1..={IMAGE_HEIGHT_PX}",
                    c.height_px
                ),
            )?;
        }
        self.range(
            &format!("{key}.u0_px"),
            c.u0_px,
            0.0,
            c.width_px as f64,
            false,
        )?;
        self.range(
            &format!("{key}.v0_px"),
            c.v0_px,
            0.0,
            c.height_px as f64,
            false,
        )
    }

    pub(crate) fn points(&self, key: &str, points: &[[f64; 3]]) -> Result<(), ConfigError> {
        if points.len() < 4 || points.len() > MAX_FEATURES {
            return self.fail(
                key,
                format!("{} points, expected 4..={MAX_FEATURES}", points.len()),
            );
        }
        for (i, p) in points.iter().enumerate() {
            for (k, v) in p.iter().enumerate() {
                self.range(&format!("{key}[{i}][{k}]"), *v, -1.0, 1.0, false)?;
            }
        }
        Ok(())
    }

    pub(crate) fn within_limits(
        &self,
        key: &str,
        q: &Joints,
        lo: &Joints,
        hi: &Joints,
    ) -> Result<(), ConfigError> {
        for j in 0..q.len() {
            if !(q[j] >= lo[j] && q[j] <= hi[j]) {
                return self.fail(
                    &format!("{key}[{j}]"),
                    format!("{} rad is outside the joint limits, expected [{}, {}] (robot.q_min_rad/q_max_rad)", q[j], lo[j], hi[j]),
                );
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// Checks ranges and consistency; the first failure names its key.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        let r = &self.robot;
        if self.scenario.name.trim().is_empty() {
            c.fail("scenario.name", "empty, expected a name".into())?;
        }
        c.each(
            "robot.q_min_rad",
            &r.q_min_rad,
            -2.0 * std::f64::consts::TAU,
            2.0 * std::f64::consts::TAU,
            false,
        )?;
        c.each(
            "robot.q_max_rad",
            &r.q_max_rad,
            -2.0 * std::f64::consts::TAU,
            2.0 * std::f64::consts::TAU,
            false,
        )?;
        for j in 0..r.q_min_rad.len() {
            if r.q_min_rad[j] >= r.q_max_rad[j] {
                c.fail(
                    &format!("robot.q_max_rad[{j}]"),
                    format!(
                        "{} is not above robot.q_min_rad[{j}] = {}",
                        r.q_max_rad[j], r.q_min_rad[j]
                    ),
                )?;
            }
        }
        c.each("robot.qd_max_rad_s", &r.qd_max_rad_s, 0.0, 20.0, true)?;
        c.range("robot.velocity_scale", r.velocity_scale, 0.0, 1.0, true)?;
        c.each("robot.qdd_max_rad_s2", &r.qdd_max_rad_s2, 0.0, 200.0, true)?;
        c.within_limits(
            "robot.q_start_rad",
            &r.q_start_rad,
            &r.q_min_rad,
            &r.q_max_rad,
        )?;

        let js = &self.joint_server;
        c.range("joint_server.rate_hz", js.rate_hz, 1.0, 10_000.0, false)?;
        c.range(
            "joint_server.watchdog_segments",
            js.watchdog_segments,
            1.0,
            100.0,
            false,
        )?;
        c.range(
            "joint_server.command_max_age_s",
            js.command_max_age_s,
            0.0,
            10.0,
            true,
        )?;
        c.range(
            "joint_server.min_segment_s",
            js.min_segment_s,
            0.0,
            1.0,
            true,
        )?;
        c.range(
            "joint_server.max_segment_s",
            js.max_segment_s,
            js.min_segment_s,
            600.0,
            true,
        )?;
        if !(0..=99).contains(&js.realtime_priority) {
            c.fail(
                "joint_server.realtime_priority",
                format!(
                    "{} is out of range, expected 0..=99 (0: do not ask)",
                    js.realtime_priority
                ),
            )?;
        }
        if let Some(cpu) = js.cpu_affinity {
            let online = crate::timing::online_cpus();
            if cpu >= online || online < 2 {
                c.fail(
                    "joint_server.cpu_affinity",
                    format!(
                        "CPU {cpu}: expected one of 0..{online}, on a machine with at least 2 CPUs \
                         (the other processes need one)"
                    ),
                )?;
            }
        }
        c.each("joint_server.kp", &js.kp, 0.0, 1e7, false)?;
        c.each("joint_server.ki", &js.ki, 0.0, 1e8, false)?;
        c.each("joint_server.kd", &js.kd, 0.0, 1e6, false)?;

        let t = &self.truth;
        c.pose("truth.e_t_c", &t.e_t_c)?;
        c.pose("truth.object_pose", &t.object_pose)?;
        c.points("truth.object_points_m", &t.object_points_m)?;
        c.camera("truth.camera", &t.camera)?;
        c.each(
            "truth.drives.inertia_kgm2",
            &t.drives.inertia_kgm2,
            0.0,
            100.0,
            true,
        )?;
        c.each(
            "truth.drives.viscous_nms_per_rad",
            &t.drives.viscous_nms_per_rad,
            0.0,
            1e4,
            false,
        )?;
        c.each(
            "truth.drives.coulomb_nm",
            &t.drives.coulomb_nm,
            0.0,
            1e4,
            false,
        )?;
        c.each(
            "truth.drives.torque_limit_nm",
            &t.drives.torque_limit_nm,
            0.0,
            1e5,
            true,
        )?;

        t.render.validate(file, "truth.render")?;
        if let Some(collision) = &t.collision {
            collision.validate(file, "truth.collision")?;
        }
        if let Some(motion) = &t.object_motion {
            motion.validate(file, "truth.object_motion")?;
        }
        // After the points check, so the count the occlusions index is sane.
        t.faults
            .validate(file, "truth.faults", t.object_points_m.len())?;

        let m = &self.model;
        c.pose("model.e_t_c", &m.e_t_c)?;
        c.pose("model.object_pose", &m.object_pose)?;
        c.points("model.object_points_m", &m.object_points_m)?;
        c.camera("model.camera", &m.camera)?;
        c.range("model.dls.kappa_max", m.dls.kappa_max, 0.0, 10.0, false)?;
        c.range("model.dls.eps", m.dls.eps, 0.0, 10.0, true)?;
        m.tracker.validate(file, "model.tracker")?;
        m.observer.validate(file, "model.observer")?;
        m.collision.validate(file, "model.collision")?;
        m.mpc.validate(file, "model.mpc")?;

        c.pose("teach.camera_in_object", &self.teach.camera_in_object)?;
        for (i, w) in self.demo.waypoints.iter().enumerate() {
            c.within_limits(
                &format!("demo.waypoints[{i}].q_rad"),
                &w.q_rad,
                &r.q_min_rad,
                &r.q_max_rad,
            )?;
            c.range(
                &format!("demo.waypoints[{i}].duration_s"),
                w.duration_s,
                0.0,
                600.0,
                true,
            )?;
            c.range(
                &format!("demo.waypoints[{i}].dwell_s"),
                w.dwell_s,
                0.0,
                600.0,
                false,
            )?;
        }
        Ok(())
    }
}

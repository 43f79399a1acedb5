//! Collision geometry of the robot, its flange boxes and the obstacles ([model.collision], thesis 6.6, Tables 6.5/6.6).
//!
//! Robot parts are capsules (segment + radius) and boxes fixed in a DH link
//! frame (frame i after joint i, docs/DESIGN.md §5 (kinematics)); obstacles are boxes in the base
//! frame. Box sizes are FULL edge lengths (Table 6.5 length x width x height
//! along the box's x, y, z); a box's pose is its centre frame.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::validate::Checker;
use super::{ConfigError, PoseSpec};

/// Number of DH link frames a part can be fixed in (0 = base .. 6 = flange).
const LINK_FRAMES: usize = 7;

/// A robot capsule: segment a_m-b_m in link frame `frame`, swept by `radius_m`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleSpec {
    pub name: String,
    /// DH frame the segment is fixed in (0..=6).
    pub frame: usize,
    pub a_m: [f64; 3],
    pub b_m: [f64; 3],
    pub radius_m: f64,
}

/// A box: full edge lengths along its own x, y, z and the pose of its centre.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotBoxSpec {
    pub name: String,
    /// DH frame the box is fixed in (0..=6).
    pub frame: usize,
    pub size_m: [f64; 3],
    /// Centre frame in the link frame, thesis notation.
    pub pose: PoseSpec,
}

/// An obstacle box in the base frame: full sizes (Table 6.5), centre pose (Table 6.6).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    pub name: String,
    pub size_m: [f64; 3],
    /// Centre frame in the base frame, thesis notation.
    pub pose: PoseSpec,
    /// Robot parts (by name) never checked against this obstacle, e.g. the
    /// shoulder that stands on the table.
    #[serde(default)]
    pub excluded_parts: Vec<String>,
}

/// Collision geometry of the robot, its flange boxes and the obstacles ([model.collision], thesis 6.6, Tables 6.5/6.6).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
/// Missing keys take their [`Default`] values.
#[serde(deny_unknown_fields, default)]
pub struct CollisionConfig {
    /// Robot capsules (docs/DESIGN.md §8 (collision)).
    pub capsules: Vec<CapsuleSpec>,
    /// Robot boxes (camera, gripper).
    pub robot_boxes: Vec<RobotBoxSpec>,
    /// Obstacles, including the table top.
    pub obstacles: Vec<ObstacleSpec>,
    /// Clearance the DCC keeps, m: distances are used as d(q) - margin in
    /// eq. 6.43, and the robot must not move when d(q_k) <= margin.
    pub safety_margin_m: f64,
    /// Halvings of the segment tried by the DCC bisection (6.6.2) before
    /// the robot is told to stay.
    pub bisection_max_depth: u32,
    /// Extra bisection steps that grow the certified sub-segment between the
    /// last passing and the first failing fraction.
    pub bisection_refine_steps: u32,
}

fn capsule(name: &str, frame: usize, a_m: [f64; 3], b_m: [f64; 3], radius_m: f64) -> CapsuleSpec {
    CapsuleSpec {
        name: name.to_string(),
        frame,
        a_m,
        b_m,
        radius_m,
    }
}

fn pose(xyz_m: [f64; 3], rot_deg: &str) -> PoseSpec {
    PoseSpec {
        xyz_m,
        rot_deg: rot_deg.to_string(),
    }
}

fn robot_box(name: &str, size_m: [f64; 3], xyz_m: [f64; 3]) -> RobotBoxSpec {
    RobotBoxSpec {
        name: name.to_string(),
        frame: 6,
        size_m,
        pose: pose(xyz_m, ""),
    }
}

fn obstacle(name: &str, size_m: [f64; 3], xyz_m: [f64; 3], rot_deg: &str) -> ObstacleSpec {
    ObstacleSpec {
        name: name.to_string(),
        size_m,
        pose: pose(xyz_m, rot_deg),
        excluded_parts: Vec::new(),
    }
}

impl Default for CollisionConfig {
    /// docs/DESIGN.md §8 (collision) capsules; camera box 0.05 x 0.05 x 0.08 m around the optical
    /// axis from z = -0.01 to the eTc origin (0, -0.085, 0.07); gripper box
    /// 0.06 x 0.02 x 0.10 m from the flange plane along flange z; Tables
    /// 6.5/6.6 obstacles (T = Txyz(p) Rz(..)); a 2 x 2 x 0.05 m table top with
    /// its top face at z = 0.10 m that the shoulder is not checked against.
    fn default() -> Self {
        CollisionConfig {
            capsules: vec![
                capsule("shoulder", 1, [0.0, 0.0, -0.17], [0.0, 0.0, 0.17], 0.09),
                capsule(
                    "upper_arm",
                    2,
                    [-0.3048, 0.0, 0.0],
                    [-0.0048, 0.0, 0.0],
                    0.07,
                ),
                capsule("forearm", 3, [0.0, 0.0, 0.0], [0.0, 0.0, 0.33], 0.07),
                capsule(
                    "elbow_housing",
                    3,
                    [0.0, 0.025, 0.05],
                    [0.0, 0.175, 0.05],
                    0.075,
                ),
                capsule("wrist", 5, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0762], 0.05),
            ],
            robot_boxes: vec![
                robot_box("camera", [0.05, 0.05, 0.08], [0.0, -0.085, 0.03]),
                robot_box("gripper", [0.06, 0.02, 0.10], [0.0, 0.0, 0.05]),
            ],
            obstacles: vec![
                obstacle(
                    "textbook_1",
                    [0.255, 0.175, 0.025],
                    [-0.030, 0.570, 0.185],
                    "Rz(60)",
                ),
                obstacle(
                    "textbook_2",
                    [0.235, 0.190, 0.025],
                    [-0.025, 0.450, 0.160],
                    "Rz(95)",
                ),
                obstacle("binder", [0.290, 0.270, 0.040], [-0.040, 0.440, 0.120], ""),
                obstacle(
                    "pliers",
                    [0.165, 0.075, 0.020],
                    [0.110, 0.440, 0.150],
                    "Rz(60)",
                ),
                ObstacleSpec {
                    excluded_parts: vec!["shoulder".to_string()],
                    ..obstacle("table", [2.0, 2.0, 0.05], [0.0, 0.0, 0.075], "")
                },
            ],
            safety_margin_m: 0.005,
            bisection_max_depth: 12,
            bisection_refine_steps: 4,
        }
    }
}

impl CollisionConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let c = Checker::new(file);
        let mut names: Vec<&str> = Vec::new();
        for (i, p) in self.capsules.iter().enumerate() {
            let k = format!("{key}.capsules[{i}]");
            frame_index(&c, &format!("{k}.frame"), p.frame)?;
            for (n, v) in p.a_m.iter().chain(p.b_m.iter()).enumerate() {
                let end = if n < 3 { "a_m" } else { "b_m" };
                c.range(&format!("{k}.{end}[{}]", n % 3), *v, -2.0, 2.0, false)?;
            }
            c.range(&format!("{k}.radius_m"), p.radius_m, 0.0, 1.0, true)?;
            unique(&c, &format!("{k}.name"), &mut names, &p.name)?;
        }
        for (i, b) in self.robot_boxes.iter().enumerate() {
            let k = format!("{key}.robot_boxes[{i}]");
            frame_index(&c, &format!("{k}.frame"), b.frame)?;
            box_shape(&c, &k, &b.size_m, &b.pose, 2.0)?;
            unique(&c, &format!("{k}.name"), &mut names, &b.name)?;
        }
        let mut obstacle_names: Vec<&str> = Vec::new();
        for (i, o) in self.obstacles.iter().enumerate() {
            let k = format!("{key}.obstacles[{i}]");
            box_shape(&c, &k, &o.size_m, &o.pose, 20.0)?;
            unique(&c, &format!("{k}.name"), &mut obstacle_names, &o.name)?;
            for (n, part) in o.excluded_parts.iter().enumerate() {
                if !names.contains(&part.as_str()) {
                    c.fail(
                        &format!("{k}.excluded_parts[{n}]"),
                        format!("`{part}` is not a robot part, expected one of {names:?}"),
                    )?;
                }
            }
        }
        if names.is_empty() {
            c.fail(
                &format!("{key}.capsules"),
                "no robot parts, expected at least one capsule or box".into(),
            )?;
        }
        c.range(
            &format!("{key}.safety_margin_m"),
            self.safety_margin_m,
            0.0,
            0.5,
            false,
        )?;
        c.range(
            &format!("{key}.bisection_max_depth"),
            f64::from(self.bisection_max_depth),
            0.0,
            40.0,
            false,
        )?;
        c.range(
            &format!("{key}.bisection_refine_steps"),
            f64::from(self.bisection_refine_steps),
            0.0,
            40.0,
            false,
        )
    }
}

fn frame_index(c: &Checker<'_>, key: &str, frame: usize) -> Result<(), ConfigError> {
    if frame < LINK_FRAMES {
        return Ok(());
    }
    c.fail(
        key,
        format!(
            "{frame} is out of range, expected a DH frame 0..={}",
            LINK_FRAMES - 1
        ),
    )
}

fn box_shape(
    c: &Checker<'_>,
    key: &str,
    size_m: &[f64; 3],
    pose: &PoseSpec,
    max_size_m: f64,
) -> Result<(), ConfigError> {
    for (n, v) in size_m.iter().enumerate() {
        c.range(&format!("{key}.size_m[{n}]"), *v, 0.0, max_size_m, true)?;
    }
    c.pose(&format!("{key}.pose"), pose)
}

fn unique<'a>(
    c: &Checker<'_>,
    key: &str,
    seen: &mut Vec<&'a str>,
    name: &'a str,
) -> Result<(), ConfigError> {
    if name.is_empty() {
        return c.fail(key, "empty name, expected a unique part name".into());
    }
    if seen.contains(&name) {
        return c.fail(
            key,
            format!("`{name}` appears twice, expected unique names"),
        );
    }
    seen.push(name);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_round_trips_through_toml() {
        let d = CollisionConfig::default();
        assert_eq!(d.validate(Path::new("x.toml"), "model.collision"), Ok(()));
        let text = toml::to_string(&d).expect("serialises");
        let back: CollisionConfig = toml::from_str(&text).expect("parses");
        assert_eq!(back, d);
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut d = CollisionConfig::default();
        d.capsules[1].radius_m = -0.1;
        let e = d
            .validate(Path::new("x.toml"), "model.collision")
            .unwrap_err();
        assert_eq!(e.key, "model.collision.capsules[1].radius_m");
        let mut d = CollisionConfig::default();
        d.robot_boxes[0].frame = 7;
        let e = d
            .validate(Path::new("x.toml"), "model.collision")
            .unwrap_err();
        assert_eq!(e.key, "model.collision.robot_boxes[0].frame");
        let mut d = CollisionConfig::default();
        d.obstacles[4].excluded_parts = vec!["nose".into()];
        let e = d
            .validate(Path::new("x.toml"), "model.collision")
            .unwrap_err();
        assert_eq!(e.key, "model.collision.obstacles[4].excluded_parts[0]");
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let mut text = toml::to_string(&CollisionConfig::default()).expect("serialises");
        text.push_str("\nsafety_marg = 1.0\n");
        assert!(toml::from_str::<CollisionConfig>(&text).is_err());
    }
}

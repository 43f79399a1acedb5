//! How far a run moved the arm (the controller comparison of `./run.sh
//! campaign --controllers`): the joint-space path and the TRUE camera's
//! Cartesian path.
//!
//! Both come from the measured joint states (`robot/joint_state`, every
//! joint-server cycle):
//!
//! - joint path = sum over consecutive states k of sum_j |q_j(k) - q_j(k-1)|,
//!   rad (all six joints added up);
//! - camera path = the length of the polyline of the true camera positions
//!   bTc(q) = f_robot(q) eTc, m, with the scenario's `[truth] e_t_c` and the
//!   arm the simulation moves ([`ArmModel::crs_a465`], the kinematics the
//!   joint server computes its `sim/truth` bTc with; `sim/truth` itself is
//!   published only every few cycles, so the joint states give the finer
//!   path).
//!
//! A state with a non-finite angle is skipped (the path continues from the
//! last finite one). No joint states: both `None`.

use nalgebra::Isometry3;

use crate::msg::Joints;
use crate::robot::ArmModel;

/// The two path lengths of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathLengths {
    /// Sum of |dq| over the run, all joints together, rad.
    pub joint_rad: Option<f64>,
    /// True camera path, m (`None` also when eTc is unknown).
    pub camera_m: Option<f64>,
}

/// The path lengths of the joint states `states`, in record order; the
/// camera path with the true hand-camera transform `true_e_t_c`.
pub fn path_lengths<'a>(
    states: impl Iterator<Item = &'a Joints>,
    true_e_t_c: Option<&Isometry3<f64>>,
) -> PathLengths {
    let arm = ArmModel::crs_a465();
    let mut previous: Option<&Joints> = None;
    let mut joint = 0.0;
    let mut camera = 0.0;
    let mut camera_at: Option<nalgebra::Vector3<f64>> = None;
    for q in states.filter(|q| q.iter().all(|a| a.is_finite())) {
        if let Some(p) = previous {
            joint += q.iter().zip(p).map(|(a, b)| (a - b).abs()).sum::<f64>();
        }
        previous = Some(q);
        if let Some(e_t_c) = true_e_t_c {
            let at = arm.camera_pose(q, e_t_c).translation.vector;
            if let Some(before) = camera_at {
                camera += (at - before).norm();
            }
            camera_at = Some(at);
        }
    }
    PathLengths {
        joint_rad: previous.map(|_| joint),
        camera_m: camera_at.map(|_| camera),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Scenario;
    use crate::msg::JointState;
    use crate::record::summary_tests::{conrod, h, record};
    use crate::record::{Frame, Payload, summarize};

    fn states(qs: &[Joints]) -> Vec<Frame> {
        qs.iter()
            .enumerate()
            .map(|(k, q)| {
                let t = k as u64 * 1_000_000;
                let s = JointState {
                    header: h(k as u64 + 1, t, 0),
                    q_rad: *q,
                    ..Default::default()
                };
                Frame::new(t, Payload::JointState(Box::new(s)))
            })
            .collect()
    }

    fn true_e_t_c(s: &Scenario) -> Isometry3<f64> {
        s.truth.e_t_c.to_isometry().expect("valid eTc")
    }

    #[test]
    fn the_joint_path_adds_every_joints_travel_both_ways() {
        let s = conrod();
        let q0 = s.robot.q_start_rad;
        let mut q1 = q0;
        q1[0] += 0.2;
        q1[4] -= 0.1;
        let mut q2 = q1;
        q2[0] -= 0.05; // back again: a path, not a displacement
        let sum = summarize(&record(states(&[q0, q1, q2])), &s, None);
        let joint = sum.joint_path_length_rad.expect("states");
        assert!((joint - (0.2 + 0.1 + 0.05)).abs() < 1e-12, "{joint}");
        assert!(sum.camera_path_length_m.expect("states") > 0.0);
        let json = serde_json::to_string(&sum).expect("json");
        assert!(json.contains("\"joint_path_length_rad\":"), "{json}");
    }

    #[test]
    fn turning_the_base_moves_the_true_camera_along_its_circle() {
        let s = conrod();
        let e_t_c = true_e_t_c(&s);
        let q0 = s.robot.q_start_rad;
        let arm = ArmModel::crs_a465();
        let p = arm.camera_pose(&q0, &e_t_c).translation.vector;
        let radius = p.x.hypot(p.y);
        // 0.3 rad about the base axis in 300 steps: the chord sum is the arc.
        let qs: Vec<Joints> = (0..=300)
            .map(|k| {
                let mut q = q0;
                q[0] += 0.3 * f64::from(k) / 300.0;
                q
            })
            .collect();
        let got = path_lengths(qs.iter(), Some(&e_t_c));
        let camera = got.camera_m.expect("states");
        assert!(
            (camera - radius * 0.3).abs() < 1e-6,
            "{camera} vs {}",
            radius * 0.3
        );
        assert!((got.joint_rad.expect("states") - 0.3).abs() < 1e-9);
        // It is the TRUE camera: another eTc gives another path.
        let model = s.model.e_t_c.to_isometry().expect("valid");
        let other = path_lengths(qs.iter(), Some(&model))
            .camera_m
            .expect("states");
        assert!((other - camera).abs() > 1e-6, "{other} {camera}");
    }

    #[test]
    fn no_states_no_path_one_state_no_motion_and_nan_states_skipped() {
        let s = conrod();
        let sum = summarize(&record(Vec::new()), &s, None);
        assert_eq!(
            (sum.joint_path_length_rad, sum.camera_path_length_m),
            (None, None)
        );
        let q0 = s.robot.q_start_rad;
        let one = path_lengths([q0].iter(), Some(&true_e_t_c(&s)));
        assert_eq!((one.joint_rad, one.camera_m), (Some(0.0), Some(0.0)));
        let mut bad = q0;
        bad[2] = f64::NAN;
        let mut q1 = q0;
        q1[2] += 0.1;
        let skipped = path_lengths([q0, bad, q1].iter(), None);
        let joint = skipped.joint_rad.expect("finite states");
        assert!((joint - 0.1).abs() < 1e-12, "{joint}");
        assert_eq!(skipped.camera_m, None, "no eTc, no camera path");
    }
}

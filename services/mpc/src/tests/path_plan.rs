//! Plan-then-servo helpers: the taught view recovered by PnP, the path as
//! joint-server segments, the goal box.

use common::msg::{Header, Pose, PoseEstimate, plan_uncertainty};
use common::trajectory::{CommandLimits, Quintic, VELOCITY_HEADROOM};
use nalgebra::Isometry3;

use super::scenario::{QD, model, true_b_t_o};
use crate::JointBox;
use crate::path_plan::{PlanAsk, contains, desired_view, intersect, path_segments};

#[allow(clippy::approx_constant, reason = "Table 6.2's 3.1416 rad limits")]
fn limits() -> CommandLimits {
    CommandLimits {
        q_min_rad: [-2.9845, 0.0, -3.5605, -3.1416, -1.8151, -3.1416],
        q_max_rad: [2.9845, 3.1416, 0.4189, 3.1416, 1.8151, 3.1416],
        qd_max_rad_s: [0.157, 0.157, 0.157, 0.1495, 0.151, 0.1495],
        qdd_max_rad_s2: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
        velocity_share: VELOCITY_HEADROOM,
        accel_share: VELOCITY_HEADROOM,
    }
}

#[test]
fn the_taught_view_is_recovered_from_the_reference_features() {
    let m = model();
    let b_t_o = true_b_t_o();
    let desired = m.features(&QD, &b_t_o).expect("in view");
    let truth: Isometry3<f64> = b_t_o.inverse() * m.arm.camera_pose(&QD, &m.e_t_c);
    let found = desired_view(&m, &desired, &[]).expect("PnP");
    let err = found.inverse() * truth;
    assert!(err.translation.vector.norm() < 1e-6, "{err:?}");
    assert!(err.rotation.angle() < 1e-6, "{err:?}");
    // Features that no pose of the model explains are refused.
    let mut scrambled = desired.clone();
    scrambled.swap(0, 6);
    scrambled.swap(2, 9);
    let e = desired_view(&m, &scrambled, &[]).expect_err("a wrong correspondence");
    assert!(e.contains("px RMS") || e.contains("PnP"), "{e}");
}

#[test]
fn the_request_carries_the_pose_block_of_the_ekf_covariance() {
    let estimate = PoseEstimate {
        header: Header::default(),
        c_t_o: Pose::default(),
        object_twist_base: [0.0; 6],
        covariance: core::array::from_fn(|i| i as f64),
        b_t_o: Pose::default(),
        features_used: 10,
        valid: 1,
    };
    let ask = PlanAsk {
        o_t_c_desired: Isometry3::identity(),
        keep_visible: true,
        k_sigma: 3.0,
        with_calibration: true,
    };
    let r = ask.request(&QD, &estimate);
    assert_eq!(r.covariance[0], 0.0);
    assert_eq!(r.covariance[7], 13.0, "row 1, column 1 of the 12 x 12");
    assert_eq!(r.covariance[35], 65.0, "row 5, column 5");
    assert_eq!(r.keep_visible, 1);
    assert_eq!(r.q_start_rad, QD);
    assert_eq!(r.uncertainty, plan_uncertainty::EKF_WITH_CALIBRATION);
    let ekf_only = PlanAsk {
        with_calibration: false,
        ..ask
    };
    assert_eq!(
        ekf_only.request(&QD, &estimate).uncertainty,
        plan_uncertainty::EKF
    );
}

#[test]
fn the_path_is_executed_on_its_straight_segments_within_the_limits() {
    let l = limits();
    let a = [1.6, 1.3, -2.6, 0.0, -1.7, 0.5];
    let b = [1.0, 1.1, -2.0, 0.3, -1.2, 0.2];
    let c = [0.9, 1.1, -2.0, 0.3, -1.2, 0.25];
    let segments = path_segments(&[a, b, c], &l, 0.05, 2.0).expect("segments");
    // a -> b needs 0.6 rad on joint 0 (7.6 s at 0.149 rad/s): four 1.9 s pieces.
    let first: Vec<_> = segments.iter().filter(|s| s.waypoint == 1).collect();
    assert_eq!(first.len(), 4, "{segments:?}");
    assert_eq!(segments.last().expect("pieces").command.q_target_rad, c);
    let mut from = a;
    for s in &segments {
        let cmd = &s.command;
        assert!(cmd.duration_s <= 2.0 && cmd.duration_s >= 0.05);
        assert_eq!(cmd.qd_target_rad_s, [0.0; 6]);
        let q = Quintic::between(
            &common::trajectory::JointRef::at_rest(from),
            &common::trajectory::JointRef::at_rest(cmd.q_target_rad),
            cmd.duration_s,
        )
        .expect("quintic");
        let e = q.extrema();
        for j in 0..6 {
            assert!(e.qd_abs_max_rad_s[j] <= VELOCITY_HEADROOM * l.qd_max_rad_s[j] + 1e-12);
            // The piece lies on the planner's segment.
            let (w0, w1) = if s.waypoint == 1 { (a, b) } else { (b, c) };
            let t = cmd.q_target_rad;
            let along = (t[0] - w0[0]) / (w1[0] - w0[0]);
            assert!((t[j] - (w0[j] + along * (w1[j] - w0[j]))).abs() < 1e-12);
        }
        from = cmd.q_target_rad;
    }
    let mut outside = b;
    outside[2] = 0.5;
    assert!(path_segments(&[a, outside], &l, 0.05, 2.0).is_err());
}

#[test]
fn boxes_intersect_and_contain() {
    let a = JointBox {
        q_min_rad: [0.0; 6],
        q_max_rad: [1.0; 6],
    };
    let b = JointBox {
        q_min_rad: [0.5; 6],
        q_max_rad: [2.0; 6],
    };
    let both = intersect(&a, &b).expect("overlap");
    assert_eq!(both.q_min_rad, [0.5; 6]);
    assert_eq!(both.q_max_rad, [1.0; 6]);
    assert!(contains(&both, &[0.7; 6]));
    assert!(!contains(&both, &[0.2; 6]));
    let far = JointBox {
        q_min_rad: [1.5; 6],
        q_max_rad: [2.0; 6],
    };
    assert!(intersect(&a, &far).is_none());
}

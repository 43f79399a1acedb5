//! e_PBVS (eq. 4.1) in both frames: what each component measures, theta in
//! [0, pi] up to the ends, the base-frame source, the re-based object frame.

use std::f64::consts::PI;

use common::geometry::{pose_from_spec, rz, txyz};
use nalgebra::{Isometry3, Point3, Vector3};

use super::support::{Q_GOAL, Q_START, b_t_c, b_t_o, model};
use crate::{CurrentPose, ErrorFrame, PoseError};

fn desired() -> Isometry3<f64> {
    pose_from_spec([0.02, -0.01, 0.3], "Rz(30) Rx(170)").expect("spec")
}

#[test]
fn both_errors_vanish_exactly_at_the_goal() {
    for frame in [ErrorFrame::Target, ErrorFrame::Camera] {
        let e = PoseError::new(frame, &desired(), &desired()).expect("finite");
        assert!(e.e.norm() < 1e-12, "{frame:?}: {}", e.e);
        assert!(e.camera_distance_m() < 1e-12);
    }
}

#[test]
fn the_target_frame_error_is_the_camera_in_the_desired_camera_frame() {
    // The current camera 5 cm along the desired camera's x, 2 cm back along
    // its optical axis and turned by 0.4 rad about its own z: c*Tc.
    let c_star_t_c = txyz(0.05, 0.0, -0.02) * rz(0.4);
    let c_t_o = c_star_t_c.inverse() * desired();
    let e = PoseError::new(ErrorFrame::Target, &c_t_o, &desired()).expect("finite");
    assert!((e.translation_m() - Vector3::new(0.05, 0.0, -0.02)).norm() < 1e-12);
    assert!((e.theta_r() - Vector3::new(0.0, 0.0, 0.4)).norm() < 1e-12);
    assert!((e.camera_distance_m() - 0.05f64.hypot(0.02)).abs() < 1e-12);
    assert!((e.rotation_rad() - 0.4).abs() < 1e-12);
}

#[test]
fn the_camera_frame_error_is_where_the_object_is_seen_minus_where_it_should_be() {
    let c_star_t_c = txyz(0.05, 0.01, -0.02) * rz(-0.3);
    let c_t_o = c_star_t_c.inverse() * desired();
    let e = PoseError::new(ErrorFrame::Camera, &c_t_o, &desired()).expect("finite");
    let expected = c_t_o.translation.vector - desired().translation.vector;
    assert!((e.translation_m() - expected).norm() < 1e-12);
    // The rotation part is shared with the target frame.
    let target = PoseError::new(ErrorFrame::Target, &c_t_o, &desired()).expect("finite");
    assert_eq!(e.theta_r(), target.theta_r());
    assert!((e.camera_distance_m() - target.camera_distance_m()).abs() < 1e-15);
}

#[test]
fn theta_is_in_zero_to_pi_and_accurate_at_both_ends() {
    let axis = nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.4, 0.8));
    for theta in [1e-12, 1e-7, 0.5, 2.0, PI - 1e-7, PI] {
        let c_star_t_c = Isometry3::from_parts(
            Vector3::new(0.01, 0.0, 0.0).into(),
            nalgebra::UnitQuaternion::from_axis_angle(&axis, theta),
        );
        let c_t_o = c_star_t_c.inverse() * desired();
        let e = PoseError::new(ErrorFrame::Target, &c_t_o, &desired()).expect("finite");
        // Only the rounding of composing the poses, no loss near 0 or pi.
        assert!(
            (e.rotation_rad() - theta).abs() < 1e-13,
            "theta {theta}: {}",
            e.rotation_rad()
        );
        // The axis too (where rounding leaves one), up to the sign
        // ambiguity at exactly pi.
        let along = e.theta_r().normalize().dot(&axis);
        let axis_ok = along > 1.0 - 1e-9 || (theta == PI && along < -1.0 + 1e-9);
        assert!(theta < 1e-6 || axis_ok, "theta {theta}: {along}");
    }
    // Past pi the error takes the shorter way round.
    let c_star_t_c = Isometry3::rotation(Vector3::z() * (PI + 0.2));
    let c_t_o = c_star_t_c.inverse() * desired();
    let e = PoseError::new(ErrorFrame::Target, &c_t_o, &desired()).expect("finite");
    assert!((e.theta_r() - Vector3::new(0.0, 0.0, -(PI - 0.2))).norm() < 1e-12);
}

#[test]
fn the_base_frame_source_is_the_kinematics_at_the_given_q() {
    let m = model();
    let source = CurrentPose::InBase {
        b_t_o: b_t_o(),
        q_rad: Q_START,
    };
    let c_t_o = source.c_t_o(&m.arm, &m.e_t_c).expect("finite");
    let back = b_t_c(&Q_START) * c_t_o;
    assert!((back.to_homogeneous() - b_t_o().to_homogeneous()).amax() < 1e-12);
    let direct = CurrentPose::InCamera(c_t_o).c_t_o(&m.arm, &m.e_t_c);
    assert_eq!(direct, Ok(c_t_o));
}

#[test]
fn re_basing_the_object_frame_changes_only_the_camera_frame_translation() {
    let m = model();
    let c_t_o = b_t_c(&Q_START).inverse() * b_t_o();
    let c_star_t_o = b_t_c(&Q_GOAL).inverse() * b_t_o();
    let (c_t_p, c_star_t_p) = (m.centred(&c_t_o), m.centred(&c_star_t_o));
    // The centre is what the re-based origin is.
    let centre_seen = c_t_o * m.object_centre_m;
    assert!((c_t_p.translation.vector - centre_seen.coords).norm() < 1e-12);
    let plain = PoseError::new(ErrorFrame::Target, &c_t_o, &c_star_t_o).expect("finite");
    let based = PoseError::new(ErrorFrame::Target, &c_t_p, &c_star_t_p).expect("finite");
    assert!((plain.e - based.e).amax() < 1e-12);
    let plain = PoseError::new(ErrorFrame::Camera, &c_t_o, &c_star_t_o).expect("finite");
    let based = PoseError::new(ErrorFrame::Camera, &c_t_p, &c_star_t_p).expect("finite");
    assert!((plain.theta_r() - based.theta_r()).amax() < 1e-12);
    let expected = centre_seen - c_star_t_o * m.object_centre_m;
    assert!((based.translation_m() - expected).norm() < 1e-12);
    // The conrod's centre is not its origin: the two really differ.
    assert!((plain.translation_m() - based.translation_m()).norm() > 0.01);
    assert!(m.object_centre_m.coords.norm() > 0.03);
    assert_eq!(
        crate::PbvsModel::centroid(&[]),
        Point3::origin(),
        "no points: the origin"
    );
}

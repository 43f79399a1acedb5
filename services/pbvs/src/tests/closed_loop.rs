//! Closed loops on the robot model through `step` (the joint server's
//! quintics as the plant): the translation task and the 180 degree rotation
//! of thesis 4.5.2, and the field-of-view task of 4.5.3.

use common::geometry::rz;
use nalgebra::{Isometry3, Vector3};

use super::support::{
    PoseSource, Q_GOAL, Q_START, b_t_c, closed_loop, closed_loop_with, gains, ik_near, margin_px,
};
use crate::{ErrorFrame, FovPoint, PbvsGains};

fn with_point(mut g: PbvsGains, point: FovPoint) -> PbvsGains {
    g.adaptive.point = point;
    g
}

#[test]
fn the_translation_task_converges_on_a_straight_camera_path() {
    // Thesis task 1 (4.5.2): the bird's-eye start 0.42 m from the conrod to
    // the pre-grasp view, "PBVS with respect to the stationary target frame".
    let run = closed_loop(Q_START, Q_GOAL, &gains(ErrorFrame::Target, false), 400);
    let steps = run.converged_after.expect("converges");
    let deviation = run.max_line_deviation_m();
    println!(
        "translation, target frame: {steps} steps, {:.2} mm off the straight line, margin {:.0} px",
        deviation * 1e3,
        run.min_margin_px
    );
    assert!(steps < 150, "{steps} steps");
    assert_eq!(run.infeasible_segments, 0);
    // Fig. 4.1: the camera moves on the straight line to its goal (the
    // start is 0.3 m away).
    assert!(deviation < 2e-3, "{deviation} m");
    // The same task with the adaptive gains on, in the camera frame.
    for point in [FovPoint::Centre, FovPoint::EveryFeature] {
        let g = with_point(gains(ErrorFrame::Camera, true), point);
        let run = closed_loop(Q_START, Q_GOAL, &g, 600);
        let steps = run.converged_after.expect("converges");
        println!(
            "translation, camera frame, adaptive {point:?}: {steps} steps, margin {:.0} px",
            run.min_margin_px
        );
        assert!(steps < 300 && run.min_margin_px > 50.0, "{point:?}");
    }
}

#[test]
fn a_half_turn_about_the_optical_axis_converges_without_retreat() {
    // Thesis task 2 (4.5.2, Fig. 4.2): the goal view turned by 180 degrees
    // about the optical axis. IBVS retreats along the optical axis here
    // (Fig. 3.2); PBVS turns in place.
    let start = b_t_c(&Q_GOAL) * rz(std::f64::consts::PI);
    let q0 = ik_near(&start, &Q_GOAL).expect("reachable");
    for (name, g) in [
        ("target frame", gains(ErrorFrame::Target, false)),
        (
            "camera frame, adaptive at the centre",
            with_point(gains(ErrorFrame::Camera, true), FovPoint::Centre),
        ),
    ] {
        let run = closed_loop(q0, Q_GOAL, &g, 600);
        let steps = run.converged_after.expect("converges");
        let (along, anywhere) = (run.max_excursion_m(2), run.max_line_deviation_m());
        let max_norm = run.c_star_p_c.iter().map(|p| p.norm()).fold(0.0, f64::max);
        println!(
            "180 deg, {name}: {steps} steps, max optical-axis excursion {:.3} mm, max |c*t_c| {:.3} mm, margin {:.0} px",
            along * 1e3,
            max_norm * 1e3,
            run.min_margin_px
        );
        assert!(steps < 300, "{name}: {steps}");
        assert!(
            along < 1e-3 && max_norm < 2e-3,
            "{name}: {along} m, {anywhere} m"
        );
    }
    // With every feature guarded, the rod's ends sweeping within 100 px of
    // the border freeze the rotation: the law halts (4.2.4: "at worst ...
    // visual servoing may be brought to a halt") rather than let them near.
    let g = with_point(gains(ErrorFrame::Camera, true), FovPoint::EveryFeature);
    let run = closed_loop(q0, Q_GOAL, &g, 600);
    println!(
        "180 deg, every feature guarded: {:?}, margin {:.0} px, min D {:.2e}",
        run.converged_after, run.min_margin_px, run.min_d
    );
    assert!(run.converged_after.is_none() && run.min_margin_px > 60.0 && run.min_d < 1e-3);
}

/// Thesis task 3 (4.5.1, 4.5.3): from the bird's-eye start, PBVS with
/// respect to the camera frame on an initially poor pose estimate (8 cm
/// off along the rod, settling with a 6 s time constant).
fn fov_task(g: &PbvsGains) -> super::support::Run {
    let source = PoseSource::Settling {
        delta_0: Isometry3::new(Vector3::new(0.08, 0.0, 0.0), Vector3::zeros()),
        tau_s: 6.0,
    };
    closed_loop_with(Q_START, Q_GOAL, g, 900, &source)
}

#[test]
fn adaptive_gains_keep_every_feature_in_view_where_plain_pbvs_loses_them() {
    assert!(
        margin_px(&b_t_c(&Q_START)) > 300.0,
        "all in view at the start"
    );
    let plain = fov_task(&gains(ErrorFrame::Camera, false));
    let adaptive = fov_task(&with_point(
        gains(ErrorFrame::Camera, true),
        FovPoint::EveryFeature,
    ));
    let centre = fov_task(&with_point(
        gains(ErrorFrame::Camera, true),
        FovPoint::Centre,
    ));
    for (name, run) in [
        ("plain", &plain),
        ("adaptive, every feature", &adaptive),
        ("adaptive, centre", &centre),
    ] {
        println!(
            "FOV task, {name}: converged after {:?} steps, min margin {:.1} px, min D {:.3}",
            run.converged_after, run.min_margin_px, run.min_d
        );
    }
    // Plain PBVS takes features out of the image.
    assert!(plain.min_margin_px < -50.0, "{}", plain.min_margin_px);
    // The adaptive gains engage, keep every feature well inside, and the
    // task still converges.
    assert!(adaptive.min_d < 0.5);
    assert!(adaptive.min_margin_px > 50.0, "{}", adaptive.min_margin_px);
    let steps = adaptive.converged_after.expect("converges");
    assert!(steps < 900, "{steps}");
    // Read at the object's centre (eq. 4.20 as printed) the gains never
    // engage here: the centroid stays central while the rod's ends leave.
    assert!(centre.min_d > 0.9 && centre.min_margin_px < 0.0);
}

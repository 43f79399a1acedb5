//! The choice of eq. 5.9, its reasons for giving up, determinism, validation.

use super::*;
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

/// The conrod start view turned by 0.5 rad about the optical axis: same
/// start, same goal view for every solution, very different paths between.
fn turned_view(f: &Fixture) -> Isometry3<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5) * f.c_t_o_at(&f.q_start)
}

fn run(f: &Fixture, c_t_o: &Isometry3<f64>, roi: &Roi) -> IkSelection {
    select_most_visible(
        &f.scene(),
        &free_space(),
        &f.q_start,
        c_t_o,
        roi,
        &SelectionOptions::default(),
    )
    .expect("valid input")
}

/// (u, v) of every object point at q(zeta), straight from the kinematics.
fn pixels_at(f: &Fixture, q_goal: &JointVector, zeta: f64) -> Vec<Option<[f64; 2]>> {
    let q: JointVector = std::array::from_fn(|j| f.q_start[j] + zeta * (q_goal[j] - f.q_start[j]));
    let c_t_o = f.c_t_o_at(&q);
    f.points
        .iter()
        .map(|p| f.camera.project(&(c_t_o * p)))
        .collect()
}

#[test]
fn a_path_leaving_the_roi_mid_way_loses_to_one_that_stays() {
    let f = Fixture::conrod();
    let roi = Roi::from_image(&f.camera, 20.0).expect("valid");
    let selection = run(&f, &turned_view(&f), &roi);
    let inside =
        |uvs: &[Option<[f64; 2]>]| uvs.iter().all(|uv| uv.is_some_and(|uv| roi.contains(uv)));
    for c in &selection.candidates {
        assert!(inside(&pixels_at(&f, &c.q_rad, 0.0)) && inside(&pixels_at(&f, &c.q_rad, 1.0)));
    }
    let feasible: Vec<&IkCandidate> = selection
        .candidates
        .iter()
        .filter(|c| matches!(c.class, IkClass::Feasible { .. }))
        .collect();
    // Stays in front of the camera but sweeps out of the image.
    let leaving = feasible
        .iter()
        .find(|c| {
            let v = visibility(c);
            v.hidden_samples == 0 && v.margin_px < 0.0
        })
        .expect("a feasible path that leaves the ROI");
    let v = visibility(leaving);
    assert!(
        !v.continuous && v.worst_zeta > 0.0 && v.worst_zeta < 1.0,
        "{}",
        v.worst_zeta
    );
    let worst = pixels_at(&f, &leaving.q_rad, v.worst_zeta)[v.worst_point].expect("in front");
    assert!(!roi.contains(worst), "{worst:?}");
    assert!((roi.border_distance_px(worst) - v.margin_px).abs() < 1e-6);

    let chosen = selection.selected().expect("one path stays in view");
    let best = visibility(chosen);
    assert!(best.continuous && best.margin_px > 0.0);
    assert!(matches!(chosen.class, IkClass::Feasible { .. }));
    assert_ne!(chosen.q_rad, leaving.q_rad);
    for c in feasible {
        let v = visibility(c);
        assert!(!v.continuous || v.margin_px <= best.margin_px);
    }
    // The branch of the start (same shoulder, elbow and wrist) is the one.
    assert!(
        max_abs_difference(&chosen.q_rad, &f.q_start) < 0.6,
        "{:?}",
        chosen.q_rad
    );

    // Shrunk by a third per dimension, the v borders move in by 728 / 6 px;
    // the same path still qualifies and loses exactly that (to the sampling).
    let small = roi.shrunk_about_centre(1.0 / 3.0).expect("valid");
    let shrunk = run(&f, &turned_view(&f), &small);
    let again = shrunk.selected().expect("still continuously visible");
    assert_eq!(again.q_rad, chosen.q_rad);
    let loss_px = best.margin_px - visibility(again).margin_px;
    assert!((loss_px - 728.0 / 6.0).abs() < 0.5, "{loss_px}");
}

#[test]
fn selection_is_deterministic() {
    let f = Fixture::conrod();
    let s = conrod();
    let collision = CollisionModel::new(&s.model.collision).expect("builds");
    let o_t_c = s.teach.camera_in_object.to_isometry().expect("parses");
    let roi = Roi::from_image(&f.camera, 20.0).expect("valid");
    let select = || {
        select_most_visible(
            &f.scene(),
            &collision,
            &f.q_start,
            &o_t_c.inverse(),
            &roi,
            &SelectionOptions::default(),
        )
        .expect("valid input")
    };
    let first = select();
    assert!(first.selected().is_some(), "{:?}", first.choice);
    assert_eq!(first, select());
}

#[test]
fn non_finite_or_inconsistent_input_is_an_error() {
    let f = Fixture::conrod();
    let roi = Roi::from_image(&f.camera, 20.0).expect("valid");
    let options = SelectionOptions::default();
    let goal = turned_view(&f);
    let collision = free_space();
    let attempt = |scene: &Scene<'_>,
                   q: &JointVector,
                   c_t_o: &Isometry3<f64>,
                   roi: &Roi,
                   o: &SelectionOptions| {
        select_most_visible(scene, &collision, q, c_t_o, roi, o).err()
    };
    let scene = f.scene();
    let nan_q = [f64::NAN, 1.0, -1.0, 0.0, 0.0, 0.0];
    assert_eq!(
        attempt(&scene, &nan_q, &goal, &roi, &options),
        Some(IkSelectionError::NonFinite {
            what: "q_start_rad"
        })
    );
    let nan_pose = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert_eq!(
        attempt(&scene, &f.q_start, &nan_pose, &roi, &options),
        Some(IkSelectionError::NonFinite {
            what: "c_t_o_desired"
        })
    );
    let nan_roi = Roi {
        u_max_px: f64::NAN,
        ..roi
    };
    assert!(matches!(
        attempt(&scene, &f.q_start, &goal, &nan_roi, &options),
        Some(IkSelectionError::InvalidRoi { .. })
    ));
    let nan_options = SelectionOptions {
        max_step_px: f64::NAN,
        ..options
    };
    assert!(matches!(
        attempt(&scene, &f.q_start, &goal, &roi, &nan_options),
        Some(IkSelectionError::InvalidParameter {
            what: "max_step_px",
            ..
        })
    ));
    let b_t_o = Translation3::new(0.0, f64::INFINITY, 0.0) * f.b_t_o;
    let bad = Scene {
        b_t_o: &b_t_o,
        ..scene
    };
    assert_eq!(
        attempt(&bad, &f.q_start, &goal, &roi, &options),
        Some(IkSelectionError::NonFinite { what: "b_t_o" })
    );
    let mut points = f.points.clone();
    points[2].y = f64::NAN;
    let bad = Scene {
        o_points_m: &points,
        ..scene
    };
    assert_eq!(
        attempt(&bad, &f.q_start, &goal, &roi, &options),
        Some(IkSelectionError::NonFinitePoint { index: 2 })
    );
    let bad = Scene {
        o_points_m: &[],
        ..scene
    };
    assert_eq!(
        attempt(&bad, &f.q_start, &goal, &roi, &options),
        Some(IkSelectionError::NoPoints)
    );
    let mut camera = f.camera;
    camera.focal_m = f64::NAN;
    let bad = Scene {
        camera: &camera,
        ..scene
    };
    assert!(matches!(
        attempt(&bad, &f.q_start, &goal, &roi, &options),
        Some(IkSelectionError::Camera(_))
    ));
    let mut dh = *f.arm.dh();
    dh[1].a_m += 0.01;
    let other = ArmModel::new(dh, *f.arm.limits()).expect("valid arm");
    let bad = Scene {
        arm: &other,
        ..scene
    };
    assert_eq!(
        attempt(&bad, &f.q_start, &goal, &roi, &options),
        Some(IkSelectionError::ArmMismatch)
    );
    assert!(trace_visibility(&scene, &f.q_start, &nan_q, &roi, &options).is_err());
    // Unreachable is not an error: a result saying why nothing qualifies.
    let far = Isometry3::translation(0.0, 0.0, -3.0) * goal;
    let selection = select_most_visible(&scene, &collision, &f.q_start, &far, &roi, &options)
        .expect("valid input");
    assert_eq!(selection.choice, Err(NoSolution::Unreachable));
}

fn candidate(class: IkClass, margin_px: f64) -> IkCandidate {
    IkCandidate {
        solution_index: 0,
        q_rad: [0.0; 6],
        class,
        visibility: Some(Visibility {
            margin_px,
            continuous: margin_px >= 0.0,
            worst_zeta: 0.0,
            worst_point: 0,
            hidden_samples: 0,
            zeta: vec![0.0, 1.0],
            image_paths_px: Vec::new(),
            largest_step_px: 0.0,
            truncated: false,
        }),
    }
}

#[test]
fn choose_takes_the_largest_margin_and_says_why_when_nothing_qualifies() {
    let out = IkClass::OutOfLimits {
        joint: 4,
        value_rad: 2.5,
    };
    let hit = IkClass::InCollision { distance_m: 0.0 };
    let ok = IkClass::Feasible { distance_m: 0.2 };
    assert_eq!(choose(&[]), Err(NoSolution::Unreachable));
    assert_eq!(
        choose(&[candidate(out, 90.0)]),
        Err(NoSolution::AllOutOfLimits)
    );
    assert_eq!(
        choose(&[candidate(out, 90.0), candidate(hit, 80.0)]),
        Err(NoSolution::AllInCollision)
    );
    assert_eq!(
        choose(&[candidate(hit, 80.0), candidate(ok, -3.0)]),
        Err(NoSolution::NoneContinuouslyVisible)
    );
    // Out-of-limit and colliding margins never win; ties go to the first.
    let candidates = [
        candidate(out, 500.0),
        candidate(ok, 40.0),
        candidate(hit, 400.0),
        candidate(ok, 60.0),
        candidate(ok, -1.0),
        candidate(ok, 60.0),
    ];
    assert_eq!(choose(&candidates), Ok(3));
    let mut untraced = candidate(ok, 70.0);
    untraced.visibility = None;
    assert_eq!(choose(&[untraced, candidate(ok, 1.0)]), Ok(1));
}

#[test]
fn fig_5_4_cube_seen_from_overhead() {
    // Thesis 5.4.2: a 20 cm cube (8 corners + centroid), centred 0.55 m
    // along the optical axis of the bird's-eye conrod start (in free space:
    // it would stand partly in the table). Goals 0.45 m from its centre, 30
    // deg from the vertical, on the robot's side and from the left of it
    // (steeper or farther goals are out of reach). Reported, not tuned.
    let mut f = Fixture::conrod();
    let centre = f.arm.camera_pose(&f.q_start, &f.e_t_c) * Point3::new(0.0, 0.0, 0.55);
    f.b_t_o = Isometry3::translation(centre.x, centre.y, centre.z);
    f.points = box_corners_m(&Isometry3::identity(), &Vector3::repeat(0.1)).to_vec();
    f.points.push(Point3::origin());
    let roi = Roi::from_image(&f.camera, 0.0).expect("valid");
    let start = pixels_at(&f, &f.q_start, 0.0);
    assert!(
        start.iter().all(|uv| uv.is_some_and(|uv| roi.contains(uv))),
        "{start:?}"
    );
    let towards_base = Vector3::new(-centre.x, -centre.y, 0.0).normalize();
    let left = Vector3::z().cross(&towards_base);
    let (s, c) = 30f64.to_radians().sin_cos();
    for (name, direction) in [("robot side", towards_base), ("left side", left)] {
        let eye = centre + 0.45 * (s * direction + c * Vector3::z());
        let b_t_c_goal = Isometry3::face_towards(&eye, &centre, &Vector3::z());
        let selection = run(&f, &(b_t_c_goal.inverse() * f.b_t_o), &roi);
        assert_eq!(selection.geometric_solutions, 8);
        let in_limits: Vec<&IkCandidate> = selection
            .candidates
            .iter()
            .filter(|c| !matches!(c.class, IkClass::OutOfLimits { .. }))
            .collect();
        let visible = in_limits
            .iter()
            .filter(|c| visibility(c).continuous)
            .count();
        eprintln!(
            "Fig. 5.4 cube, goal from the {name}: {} of 8 solutions in limits, {visible} continuously visible, choice {:?}",
            in_limits.len(),
            selection.choice
        );
        for c in &selection.candidates {
            let v = visibility(c);
            eprintln!(
                "  #{} {:?}: margin {:.1} px at zeta {:.3}, {} samples",
                c.solution_index,
                c.class,
                v.margin_px,
                v.worst_zeta,
                v.zeta.len()
            );
        }
        assert_eq!(selection.choice, choose(&selection.candidates));
    }
}

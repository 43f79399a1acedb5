//! The ROI, the image paths and the margin of eq. 5.9 against hand
//! computations and brute-force sampling.

use super::*;
use nalgebra::Translation3;

/// f ku of Table 6.1: 4.8 mm / 4.65 um.
const F_KU_PX: f64 = 0.0048 / 4.65e-6;

#[test]
fn roi_from_image_and_shrunk_by_a_third() {
    let camera = CameraIntrinsics::thesis_xc_hr70();
    let roi = Roi::from_image(&camera, 20.0).expect("valid");
    assert_eq!(roi, Roi::new(20.0, 1004.0, 20.0, 748.0).expect("valid"));
    // 984 x 728 px keep the middle two thirds about (512, 384).
    let small = roi.shrunk_about_centre(1.0 / 3.0).expect("valid");
    let (half_u, half_v) = (984.0 / 3.0, 728.0 / 3.0);
    for (got, want) in [
        (small.u_min_px, 512.0 - half_u),
        (small.u_max_px, 512.0 + half_u),
        (small.v_min_px, 384.0 - half_v),
        (small.v_max_px, 384.0 + half_v),
    ] {
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }
    assert!((small.border_distance_px([512.0, 384.0]) - half_v).abs() < 1e-9);
    assert!((small.border_distance_px([100.0, 384.0]) - (100.0 - 512.0 + half_u)).abs() < 1e-9);
    assert!(!small.contains([100.0, 384.0]) && small.contains([512.0, 384.0]));
    assert!(!small.contains([f64::NAN, 384.0]));
    assert!(roi.shrunk_about_centre(1.0).is_err());
    assert!(roi.shrunk_about_centre(-0.1).is_err());
    assert!(Roi::from_image(&camera, 600.0).is_err());
    assert!(Roi::new(10.0, 5.0, 0.0, 1.0).is_err());
}

/// Three points 0.5-0.6 m in front of the camera at the conrod start, their
/// pixels computed by hand below.
fn static_scene() -> (Fixture, Roi) {
    let mut f = Fixture::conrod();
    f.camera = CameraIntrinsics::thesis_xc_hr70();
    f.b_t_o = f.arm.camera_pose(&f.q_start, &f.e_t_c) * Translation3::new(0.0, 0.0, 0.5);
    f.points = vec![
        Point3::new(0.05, 0.0, 0.0),
        Point3::new(0.0, -0.03, 0.0),
        Point3::new(0.02, 0.01, 0.1),
    ];
    let roi = Roi::from_image(&f.camera, 20.0)
        .and_then(|r| r.shrunk_about_centre(1.0 / 3.0))
        .expect("valid");
    (f, roi)
}

#[test]
fn margin_of_a_static_path_is_the_smallest_border_distance() {
    let (f, roi) = static_scene();
    // Point 1 at v = 384 - f ku 0.03 / 0.5 is nearest a border: v_min =
    // 384 - 728 / 3. Point 0 at u = 512 + f ku 0.1 is 840 - u = 224.8 px from
    // u_max, point 2 at v = 384 + f ku / 60 is 225.5 px from v_max.
    let expected_px = (384.0 - F_KU_PX * 0.06) - (384.0 - 728.0 / 3.0);
    assert!((expected_px - 180.731).abs() < 1e-3);
    let q = f.q_start;
    let v = trace_visibility(&f.scene(), &q, &q, &roi, &SelectionOptions::default())
        .expect("valid input");
    assert!((v.margin_px - expected_px).abs() < 1e-6, "{}", v.margin_px);
    assert!(v.continuous && v.hidden_samples == 0 && !v.truncated);
    assert_eq!((v.worst_zeta, v.worst_point), (0.0, 1));
    assert_eq!(v.zeta.len(), SelectionOptions::default().initial_samples);
    let u0 = v.image_paths_px[0][0].expect("in front");
    assert!((u0[0] - (512.0 + F_KU_PX * 0.1)).abs() < 1e-6 && (u0[1] - 384.0).abs() < 1e-6);
    assert!(v.image_paths_px[0].iter().all(|uv| *uv == Some(u0)));

    // The IK solution that stays put is a candidate with the same margin.
    let desired = f.c_t_o_at(&q);
    let selection = select_most_visible(
        &f.scene(),
        &free_space(),
        &q,
        &desired,
        &roi,
        &SelectionOptions::default(),
    )
    .expect("valid input");
    let stay = selection
        .candidates
        .iter()
        .find(|c| max_abs_difference(&c.q_rad, &q) < 1e-9)
        .expect("q_start is a solution");
    assert!((visibility(stay).margin_px - expected_px).abs() < 1e-6);
    // Every other path moves, so none can beat the static one by much.
    let chosen = selection.selected().expect("the static path qualifies");
    assert!(visibility(chosen).margin_px >= visibility(stay).margin_px);
}

#[test]
fn a_point_behind_the_camera_is_never_visible() {
    let (mut f, roi) = static_scene();
    f.points.push(Point3::new(0.0, 0.0, -0.7));
    let q = f.q_start;
    let v = trace_visibility(&f.scene(), &q, &q, &roi, &SelectionOptions::default())
        .expect("valid input");
    assert_eq!(v.margin_px, f64::NEG_INFINITY);
    assert!(!v.continuous);
    assert_eq!((v.worst_zeta, v.worst_point), (0.0, 3));
    assert_eq!(v.hidden_samples, v.zeta.len());
    assert!(v.image_paths_px[3].iter().all(Option::is_none));
}

#[test]
fn infinite_step_samples_uniformly() {
    let f = Fixture::conrod();
    let roi = Roi::from_image(&f.camera, 0.0).expect("valid");
    let mut goal = f.q_start;
    goal[3] += 0.5;
    let options = SelectionOptions {
        initial_samples: 11,
        max_step_px: f64::INFINITY,
        ..SelectionOptions::default()
    };
    let v = trace_visibility(&f.scene(), &f.q_start, &goal, &roi, &options).expect("valid");
    let expected: Vec<f64> = (0..11).map(|i| f64::from(i) / 10.0).collect();
    assert_eq!(v.zeta, expected);
    assert!(v.image_paths_px.iter().all(|p| p.len() == 11));
}

#[test]
fn adaptive_sampling_keeps_steps_under_a_pixel_and_matches_brute_force() {
    // A wrist turn of 1.2 rad sweeps the conrod across the image.
    let f = Fixture::conrod();
    let roi = Roi::from_image(&f.camera, 20.0).expect("valid");
    let mut goal = f.q_start;
    goal[3] += 0.4;
    goal[5] -= 0.8;
    let adaptive = trace_visibility(
        &f.scene(),
        &f.q_start,
        &goal,
        &roi,
        &SelectionOptions::default(),
    )
    .expect("valid");
    assert!(!adaptive.truncated && adaptive.hidden_samples == 0);
    assert!(
        adaptive.largest_step_px <= 1.0,
        "{}",
        adaptive.largest_step_px
    );
    assert!(adaptive.zeta.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(
        (adaptive.zeta[0], adaptive.zeta[adaptive.zeta.len() - 1]),
        (0.0, 1.0)
    );
    // Checked independently of `largest_step_px` where it matters most.
    for path in &adaptive.image_paths_px {
        for pair in path.windows(2) {
            let (a, b) = (pair[0].expect("in front"), pair[1].expect("in front"));
            if roi.contains(a) && roi.contains(b) {
                assert!((a[0] - b[0]).hypot(a[1] - b[1]) <= 1.0 + 1e-12);
            }
        }
    }
    let brute = SelectionOptions {
        initial_samples: 50_001,
        max_step_px: f64::INFINITY,
        max_samples: 50_001,
        ..SelectionOptions::default()
    };
    let reference = trace_visibility(&f.scene(), &f.q_start, &goal, &roi, &brute).expect("ok");
    let step = reference.largest_step_px;
    assert!(step < 0.1, "{step}");
    // A 1 px chord strays at most ~half a pixel from the sampled ends.
    let difference = adaptive.margin_px - reference.margin_px;
    assert!((-step..=0.5).contains(&difference), "{difference}");
    assert!(adaptive.zeta.len() < 5_000, "{}", adaptive.zeta.len());
}

#[test]
fn sampling_budget_is_reported() {
    let f = Fixture::conrod();
    let roi = Roi::from_image(&f.camera, 20.0).expect("valid");
    let mut goal = f.q_start;
    goal[5] -= 0.8;
    let options = SelectionOptions {
        initial_samples: 5,
        max_samples: 40,
        ..SelectionOptions::default()
    };
    let v = trace_visibility(&f.scene(), &f.q_start, &goal, &roi, &options).expect("ok");
    assert!(v.truncated && v.zeta.len() == 40, "{}", v.zeta.len());
    assert!(v.largest_step_px > 1.0);
}

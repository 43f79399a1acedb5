//! Degenerate and invalid input: a clear [`Vs25dError`], never a panic nor
//! a non-finite twist.

use super::*;
use crate::error::Vs25dError;
use crate::homography::{
    HomographyMethod, MethodChoice, estimate_auto, estimate_planar, estimate_virtual_parallax,
};
use crate::law::camera_twist;
use crate::plane::select_plane_triple;
use crate::servo::{Vs25dConfig, Vs25dInput, vs25d_twist};

/// A generic noise-free view pair of the tea box.
fn views() -> (Vec<[f64; 2]>, Vec<[f64; 2]>, [usize; 3]) {
    let points = tea_box();
    let (w_t_cs, w_t_c) = random_pair(&mut rng(41), &points, 0.1, 0.5);
    let (cur, des) = (normalized(&w_t_c, &points), normalized(&w_t_cs, &points));
    let plane = select_plane_triple(&cur, &des).expect("triple");
    (cur, des, plane)
}

fn step(
    cur: &[[f64; 2]],
    des: &[[f64; 2]],
    plane: Option<[usize; 3]>,
    reference: usize,
    method: MethodChoice,
) -> Result<nalgebra::Vector6<f64>, Vs25dError> {
    let input = Vs25dInput {
        current: cur,
        desired: des,
        plane,
        reference,
        previous: None,
    };
    let out = vs25d_twist(&input, &Vs25dConfig::new(1.0, 0.5, method))?;
    assert!(out.twist.iter().all(|v| v.is_finite()), "{}", out.twist);
    Ok(out.twist)
}

#[test]
fn too_few_points_are_refused_by_every_method() {
    let (cur, des, _) = views();
    let too_few = |method, needed, got| Vs25dError::TooFewPoints {
        method,
        needed,
        got,
    };
    let plane = [0, 1, 2];
    let parallax = estimate_virtual_parallax(&cur[..7], &des[..7], plane);
    assert_eq!(
        parallax,
        Err(too_few(HomographyMethod::VirtualParallax, 8, 7))
    );
    let planar = estimate_planar(&cur[..3], &des[..3]);
    assert_eq!(planar, Err(too_few(HomographyMethod::Planar, 4, 3)));
    let auto = estimate_auto(&cur[..3], &des[..3], plane, 1e-3).map(|(h, _)| h);
    assert_eq!(auto, Err(too_few(HomographyMethod::Planar, 4, 3)));
    // Non-planar points, 5 of them: no planar fit, too few for the parallax.
    let auto = estimate_auto(&cur[..5], &des[..5], plane, 1e-9).map(|(h, _)| h);
    assert_eq!(auto, Err(too_few(HomographyMethod::VirtualParallax, 8, 5)));
    for method in [
        MethodChoice::Auto,
        MethodChoice::Planar,
        MethodChoice::VirtualParallax,
    ] {
        assert!(step(&cur[..2], &des[..2], None, 0, method).is_err());
        assert!(step(&[], &[], None, 0, method).is_err());
    }
    assert_eq!(
        step(&cur, &des[..11], None, 0, MethodChoice::Auto),
        Err(Vs25dError::MismatchedLengths {
            current: 12,
            desired: 11
        })
    );
}

#[test]
fn collinear_coincident_and_zero_area_plane_triples_are_refused() {
    let (mut cur, des, _) = views();
    let parallax = |c: &[[f64; 2]], p| estimate_virtual_parallax(c, &des, p);
    // The same point twice.
    assert_eq!(
        parallax(&cur, [3, 3, 5]),
        Err(Vs25dError::RepeatedPlanePoint { plane: [3, 3, 5] })
    );
    assert_eq!(
        parallax(&cur, [0, 1, 12]),
        Err(Vs25dError::IndexOutOfRange { index: 12, len: 12 })
    );
    // Three collinear image points, and a zero-area triple (two features
    // at the same pixel), in the current image.
    let plane = [0, 1, 2];
    cur[2] = [0.5 * (cur[0][0] + cur[1][0]), 0.5 * (cur[0][1] + cur[1][1])];
    let collinear = Vs25dError::CollinearPlanePoints {
        plane,
        image: "current",
    };
    assert_eq!(parallax(&cur, plane), Err(collinear.clone()));
    assert_eq!(
        step(&cur, &des, Some(plane), 0, MethodChoice::VirtualParallax),
        Err(collinear.clone())
    );
    cur[2] = cur[1];
    assert_eq!(parallax(&cur, plane), Err(collinear));
    // The selection never picks such a triple; with all points on a line
    // there is none to pick.
    let (cur, _, _) = views();
    let best = select_plane_triple(&cur, &des).expect("triple");
    assert!(parallax(&cur, best).is_ok());
    let line: Vec<[f64; 2]> = (0..9)
        .map(|i| [0.01 * i as f64, -0.02 * i as f64])
        .collect();
    assert!(matches!(
        select_plane_triple(&line, &line),
        Err(Vs25dError::Degenerate(_))
    ));
    for method in [
        MethodChoice::Auto,
        MethodChoice::Planar,
        MethodChoice::VirtualParallax,
    ] {
        assert!(step(&line, &line, None, 0, method).is_err(), "{method:?}");
        let same = vec![[0.1, 0.1]; 9];
        assert!(step(&same, &same, None, 0, method).is_err(), "{method:?}");
    }
}

#[test]
fn non_finite_pixels_are_refused_and_named() {
    let (cur, des, plane) = views();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut c = cur.clone();
        c[4][1] = bad;
        let named = Vs25dError::NonFinitePoint {
            which: "current",
            index: 4,
        };
        assert_eq!(estimate_planar(&c, &des), Err(named.clone()));
        assert_eq!(
            estimate_virtual_parallax(&c, &des, plane),
            Err(named.clone())
        );
        assert_eq!(
            estimate_auto(&c, &des, plane, 1e-3).map(|(h, _)| h),
            Err(named.clone())
        );
        assert_eq!(select_plane_triple(&c, &des), Err(named.clone()));
        for method in [
            MethodChoice::Auto,
            MethodChoice::Planar,
            MethodChoice::VirtualParallax,
        ] {
            assert_eq!(step(&c, &des, None, 0, method), Err(named.clone()));
        }
        let mut d = des.clone();
        d[0][0] = bad;
        assert_eq!(
            step(&cur, &d, None, 0, MethodChoice::Auto),
            Err(Vs25dError::NonFinitePoint {
                which: "desired",
                index: 0
            })
        );
    }
    // A non-finite error or matrix never becomes a twist.
    let mut e = nalgebra::Vector6::repeat(0.1);
    e[2] = f64::NAN;
    let l = nalgebra::Matrix6::identity();
    assert_eq!(camera_twist(&l, &e, 1.0), Err(Vs25dError::NotFinite));
}

#[test]
fn motions_without_parallax_and_bad_parameters_are_refused() {
    let (cur, des, plane) = views();
    // A pure rotation: the virtual parallax has no epipole to find.
    let points = tea_box();
    let target = centroid(&points);
    let w_t_cs = look_at(target + Vector3::new(0.0, 0.0, 0.5), target, 0.0);
    let turned = w_t_cs * Isometry3::new(Vector3::zeros(), Vector3::new(0.05, 0.0, 2.0));
    let (rc, rd) = (normalized(&turned, &points), normalized(&w_t_cs, &points));
    let p = select_plane_triple(&rc, &rd).expect("triple");
    assert!(matches!(
        estimate_virtual_parallax(&rc, &rd, p),
        Err(Vs25dError::Degenerate(_))
    ));
    assert!(step(&rc, &rd, Some(p), p[0], MethodChoice::VirtualParallax).is_err());
    assert!(step(&rc, &rd, Some(p), p[0], MethodChoice::Auto).is_ok());
    // A planar target forced through the virtual parallax.
    let card = planar_card();
    let (w_t_cs, w_t_c) = random_pair(&mut rng(42), &card, 0.1, 0.5);
    let (cc, cd) = (normalized(&w_t_c, &card), normalized(&w_t_cs, &card));
    let p = select_plane_triple(&cc, &cd).expect("triple");
    assert!(matches!(
        estimate_virtual_parallax(&cc, &cd, p),
        Err(Vs25dError::Degenerate(_))
    ));
    // Parameters out of range.
    let input = Vs25dInput {
        current: &cur,
        desired: &des,
        plane: Some(plane),
        reference: 99,
        previous: None,
    };
    let config = Vs25dConfig::new(1.0, 0.5, MethodChoice::Auto);
    assert_eq!(
        vs25d_twist(&input, &config).map(|o| o.twist),
        Err(Vs25dError::IndexOutOfRange { index: 99, len: 12 })
    );
    let input = Vs25dInput {
        reference: 0,
        ..input
    };
    for (lambda, d_star) in [
        (f64::NAN, 0.5),
        (-1.0, 0.5),
        (1.0, 0.0),
        (1.0, f64::INFINITY),
    ] {
        let config = Vs25dConfig::new(lambda, d_star, MethodChoice::Auto);
        let result = vs25d_twist(&input, &config).map(|o| o.twist);
        assert!(
            matches!(result, Err(Vs25dError::InvalidParameter { .. })),
            "{lambda} {d_star}: {result:?}"
        );
    }
}

#[test]
fn random_garbage_never_panics_nor_gives_a_non_finite_twist() {
    let mut rng = rng(43);
    let mut ok = 0;
    for trial in 0..2000 {
        let n = rng.random_range(0..14);
        let scale = [1e-12, 1e-3, 1.0, 1e6, 1e150][trial % 5];
        let point = |rng: &mut StdRng| {
            if rng.random_bool(0.1) {
                [0.0, 0.0]
            } else {
                [sym(rng, scale), sym(rng, scale)]
            }
        };
        let cur: Vec<[f64; 2]> = (0..n).map(|_| point(&mut rng)).collect();
        let mut des: Vec<[f64; 2]> = (0..n).map(|_| point(&mut rng)).collect();
        if rng.random_bool(0.3) {
            // Duplicate the current image (H = I) or a point of it.
            des = cur.clone();
        }
        let method = [
            MethodChoice::Auto,
            MethodChoice::Planar,
            MethodChoice::VirtualParallax,
        ][trial % 3];
        let reference = if n > 0 { rng.random_range(0..n) } else { 0 };
        // `step` asserts the twist is finite whenever there is one.
        ok += usize::from(step(&cur, &des, None, reference, method).is_ok());
    }
    eprintln!("random garbage: {ok} of 2000 steps gave a (finite) twist");
}

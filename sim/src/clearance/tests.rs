//! The oracle against dense surface sampling on adversarial cases (parallel
//! faces, edge/edge, vertex/face, grazing contact, penetration), and the
//! controller side's distances against the oracle.

use common::collision::distance as model;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::primitives::{box_box, point_box_sq, segment_box, segment_segment_sq};

/// Points on the surface of box [-h, h]: an n x n grid on each face.
fn surface_samples(h: &Vector3<f64>, n: usize) -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    let f = |i: usize| -1.0 + 2.0 * i as f64 / n as f64;
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [-1.0, 1.0] {
            for i in 0..=n {
                for j in 0..=n {
                    let mut p = Point3::origin();
                    p[axis] = side * h[axis];
                    p[u] = f(i) * h[u];
                    p[v] = f(j) * h[v];
                    pts.push(p);
                }
            }
        }
    }
    pts
}

/// Brute force: the smallest exact point/box distance over sampled points of
/// A's surface (A's frame mapped into B's by `a_in_b`). An upper bound of the
/// true distance, within half the grid spacing of it.
fn brute_box_box(ha: &Vector3<f64>, a_in_b: &Isometry3<f64>, hb: &Vector3<f64>, n: usize) -> f64 {
    surface_samples(ha, n)
        .iter()
        .map(|p| point_box_sq(&(a_in_b * p), hb))
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

fn brute_segment_box(a: &Point3<f64>, b: &Point3<f64>, hb: &Vector3<f64>, n: usize) -> f64 {
    (0..=n)
        .map(|i| point_box_sq(&(a + (b - a) * (i as f64 / n as f64)), hb))
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// The gripper (6 x 2 x 10 cm) and a textbook (25.5 x 17.5 x 2.5 cm).
const GRIPPER: [f64; 3] = [0.03, 0.01, 0.05];
const BOOK: [f64; 3] = [0.1275, 0.0875, 0.0125];

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

/// Adversarial box pairs: A above B, faces parallel, at gaps from penetration
/// through grazing contact to clear, over the face interior, its edges and its
/// corners, turned by multiples of 90 deg (still parallel) and slightly off.
fn adversarial_pairs() -> Vec<Isometry3<f64>> {
    let (ha, hb) = (v(GRIPPER), v(BOOK));
    let top = ha.z + hb.z;
    let mut out = Vec::new();
    for gap in [-2e-3, -1e-9, 0.0, 1e-9, 1e-6, 1.45e-3, 5e-3, 3.2e-2] {
        for (x, y) in [
            (0.0, 0.0),
            (0.05, -0.03),
            (hb.x, 0.0),
            (hb.x + ha.x, 0.0),
            (hb.x, hb.y),
            (hb.x + ha.x, hb.y + ha.y),
            (hb.x + ha.x + 0.004, hb.y + ha.y + 0.003),
        ] {
            for yaw in [
                0.0,
                std::f64::consts::FRAC_PI_2,
                std::f64::consts::PI,
                1e-7,
                0.3,
            ] {
                for tilt in [0.0, 1e-8, 0.02] {
                    out.push(pose([x, y, top + gap], [tilt, 0.0, yaw]));
                }
            }
        }
        // Side by side, face to face across the y faces; and edge to edge.
        out.push(pose([0.0, hb.y + ha.y + gap, 0.0], [0.0, 0.0, 0.0]));
        out.push(pose(
            [hb.x + ha.y + gap, 0.0, top - 0.02],
            [0.0, 0.0, std::f64::consts::FRAC_PI_2],
        ));
        let edge = std::f64::consts::FRAC_PI_4;
        out.push(pose(
            [
                0.0,
                hb.y + gap + ha.x * edge.cos() + ha.y * edge.sin(),
                top + gap,
            ],
            [edge, 0.0, 0.0],
        ));
    }
    out
}

#[test]
fn primitives_on_hand_values() {
    let h = v([1.0, 2.0, 3.0]);
    assert_eq!(point_box_sq(&Point3::new(0.5, -1.0, 2.0), &h), 0.0);
    assert!((point_box_sq(&Point3::new(4.0, 6.0, 3.0), &h) - 25.0).abs() < 1e-12);
    // Crossed segments 1 apart, parallel ones 2 apart, a point and a segment.
    let o = Point3::origin();
    let s = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
    assert!(
        (segment_segment_sq(
            &s(-1., 0., 0.),
            &s(1., 0., 0.),
            &s(0., -1., 1.),
            &s(0., 1., 1.)
        ) - 1.0)
            .abs()
            < 1e-15
    );
    assert!(
        (segment_segment_sq(
            &s(0., 0., 0.),
            &s(1., 0., 0.),
            &s(0.5, 2., 0.),
            &s(3., 2., 0.)
        ) - 4.0)
            .abs()
            < 1e-15
    );
    assert!((segment_segment_sq(&o, &o, &s(3., 4., 0.), &s(3., 4., 0.)) - 25.0).abs() < 1e-12);
    assert_eq!(segment_box(&s(-5., 0., 0.), &s(5., 0., 0.), &h), 0.0);
    assert!((segment_box(&s(-5., 3., 4.), &s(5., 3., 4.), &h) - 2f64.sqrt()).abs() < 1e-12);
}

#[test]
fn oracle_box_box_matches_dense_sampling_on_adversarial_pairs() {
    let (ha, hb) = (v(GRIPPER), v(BOOK));
    let n = 60;
    let pairs = adversarial_pairs();
    for a_in_b in &pairs {
        let d = box_box(&ha, a_in_b, &hb);
        let brute = brute_box_box(&ha, a_in_b, &hb, n);
        // Sampling A's surface finds a point within half a grid cell diagonal.
        let cell = 2.0 * ha.max() / n as f64;
        // Nearly parallel edges cost segment/segment some digits: 1e-9 m.
        assert!(d <= brute + 1e-9, "{a_in_b}: oracle {d} > brute {brute}");
        assert!(brute - d <= cell, "{a_in_b}: oracle {d} << brute {brute}");
        // Symmetric.
        let back = box_box(&hb, &a_in_b.inverse(), &ha);
        assert!((d - back).abs() < 1e-9, "{d} vs {back}");
    }
    // Touching and penetrating are contact; a grazing gap is its size.
    let top = ha.z + hb.z;
    assert_eq!(box_box(&ha, &pose([0.0, 0.0, top], [0.0; 3]), &hb), 0.0);
    assert_eq!(
        box_box(&ha, &pose([0.0, 0.0, top - 1e-3], [0.0; 3]), &hb),
        0.0
    );
    let grazing = box_box(&ha, &pose([0.0, 0.0, top + 1e-6], [0.0; 3]), &hb);
    assert!((grazing - 1e-6).abs() < 1e-12, "{grazing}");
}

#[test]
fn oracle_segment_box_matches_dense_sampling() {
    let hb = v(BOOK);
    let mut rng = StdRng::seed_from_u64(7);
    for _ in 0..2000 {
        let mut p = || {
            Point3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.1..0.1),
            )
        };
        let (a, b) = (p(), p());
        let d = segment_box(&a, &b, &hb);
        let brute = brute_segment_box(&a, &b, &hb, 4000);
        assert!(
            d <= brute + 1e-12 && brute - d < (b - a).norm() / 4000.0 + 1e-12,
            "{a} {b}: {d} vs {brute}"
        );
    }
}

/// The controller side's exact distances agree with the oracle to 1e-9 m on
/// the adversarial pairs and on random ones.
#[test]
fn controller_distances_agree_with_the_oracle() {
    let (ha, hb) = (v(GRIPPER), v(BOOK));
    let mut worst: f64 = 0.0;
    let mut rng = StdRng::seed_from_u64(11);
    let mut random: Vec<Isometry3<f64>> = (0..20_000)
        .map(|_| {
            pose(
                [
                    rng.random_range(-0.25..0.25),
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.1..0.15),
                ],
                [
                    rng.random_range(-3.2..3.2),
                    rng.random_range(-1.6..1.6),
                    rng.random_range(-3.2..3.2),
                ],
            )
        })
        .collect();
    random.extend(adversarial_pairs());
    for a_in_b in &random {
        let oracle = box_box(&ha, a_in_b, &hb);
        let ours = model::box_box(&ha, a_in_b, &hb);
        worst = worst.max((oracle - ours).abs());
        // Capsule cores: the gripper's long axis as a segment.
        let (a, b) = (
            a_in_b * Point3::new(0.0, 0.0, -ha.z),
            a_in_b * Point3::new(0.0, 0.0, ha.z),
        );
        worst = worst.max((segment_box(&a, &b, &hb) - model::segment_box(&a, &b, &hb)).abs());
    }
    eprintln!(
        "controller vs oracle, {} pairs: max |diff| {worst:e} m",
        random.len()
    );
    assert!(worst < 1e-9, "{worst}");
}

//! Thesis 3.4.3 in simulation: the accuracy of (R, t/|t|, n*) recovered
//! from the virtual-parallax homography with 0.5 px Gaussian noise on the
//! pixels of both images, over random views of a non-planar object. Run
//! with --nocapture for the figures.
//!
//! What limits it (measured while writing this test): the three plane
//! points map exactly by construction, so their noise goes straight into
//! H, and a 250 px object in a 14 deg field of view decomposes with the
//! classic rotation / translation ambiguity; noise on the plane points
//! alone costs about as much as noise on the other nine. The two visible
//! solutions are only about 12 deg apart here, so the first-step choice
//! (B.4, second plane) is right in about two thirds of the ambiguous views.

use rand_distr::{Distribution, Normal};

use super::*;
use crate::decomposition::{decompose, visibility_filter};
use crate::homography::MethodChoice;
use crate::plane::select_plane_triple;
use crate::servo::{Vs25dConfig, Vs25dInput, vs25d_twist};

const NOISE_PX: f64 = 0.5;
const TRIALS: usize = 200;

/// Median and p90 of each error of the chosen solution, deg.
#[derive(Debug)]
struct Stats {
    rotation: [f64; 2],
    translation: [f64; 2],
    normal: [f64; 2],
    /// Rotation error of the better visible solution (the estimator
    /// without the B.4 choice), median, deg.
    best_rotation: f64,
    /// Views with two visible solutions, and those where B.4 took the one
    /// nearer the truth.
    ambiguous: usize,
    chose_better: usize,
    failures: usize,
}

fn noisy(rng: &mut StdRng, points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let normal = Normal::new(0.0, NOISE_PX / F_PX).expect("sigma > 0");
    points
        .iter()
        .map(|p| [p[0] + normal.sample(rng), p[1] + normal.sample(rng)])
        .collect()
}

/// [`TRIALS`] noisy views of `points` through the first step of the servo
/// (its B.4 first-step rule), against the truth of the plane it chose.
fn trials(points: &[Point3<f64>], method: MethodChoice, seed: u64) -> Stats {
    let mut rng = rng(seed);
    let (mut rot, mut trans, mut norm, mut best) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut ambiguous, mut chose_better, mut failures) = (0, 0, 0);
    while rot.len() + failures < TRIALS {
        let (w_t_cs, w_t_c) = random_pair(&mut rng, points, 0.1, 0.5);
        let exact_des = normalized(&w_t_cs, points);
        let exact_cur = normalized(&w_t_c, points);
        let plane = select_plane_triple(&exact_cur, &exact_des).expect("triple");
        let truth = truth(&w_t_cs, &w_t_c, points, plane);
        if truth.t_over_d().norm() < 0.05 {
            // Too little translation for its direction to mean anything.
            continue;
        }
        let (cur, des) = (noisy(&mut rng, &exact_cur), noisy(&mut rng, &exact_des));
        let mut config = Vs25dConfig::new(1.0, truth.d_star, method);
        config.planar_tolerance = NOISE_PX / F_PX;
        config.min_translation_for_normal = 0.0;
        let input = Vs25dInput {
            current: &cur,
            desired: &des,
            plane: Some(plane),
            reference: plane[0],
            previous: None,
        };
        let Ok(out) = vs25d_twist(&input, &config) else {
            failures += 1;
            continue;
        };
        let chosen = out.decomposition;
        let r_err = rotation_error_deg(&chosen.rotation, &truth.rotation);
        rot.push(r_err);
        trans.push(direction_error_deg(&chosen.t_over_d, &truth.t));
        norm.push(direction_error_deg(&chosen.normal, &truth.normal));
        let visible = visibility_filter(&decompose(&out.homography.matrix), &plane.map(|i| des[i]));
        let errors: Vec<f64> = visible
            .iter()
            .map(|s| rotation_error_deg(&s.rotation, &truth.rotation))
            .collect();
        let least = errors.iter().copied().fold(f64::INFINITY, f64::min);
        best.push(least);
        if visible.len() == 2 {
            ambiguous += 1;
            chose_better += usize::from(r_err <= least + 1e-9);
        }
    }
    let q = |v: &[f64]| [quantile(v, 0.5), quantile(v, 0.9)];
    Stats {
        rotation: q(&rot),
        translation: q(&trans),
        normal: q(&norm),
        best_rotation: quantile(&best, 0.5),
        ambiguous,
        chose_better,
        failures,
    }
}

fn report(name: &str, s: &Stats) {
    eprintln!(
        "{name}, {NOISE_PX} px noise, {TRIALS} views, median / p90: rotation {:.2} / {:.2} deg, \
         translation direction {:.2} / {:.2} deg, normal {:.2} / {:.2} deg; better visible \
         solution's rotation {:.2} deg; B.4 took the better of two in {} of {}; {} failures",
        s.rotation[0],
        s.rotation[1],
        s.translation[0],
        s.translation[1],
        s.normal[0],
        s.normal[1],
        s.best_rotation,
        s.chose_better,
        s.ambiguous,
        s.failures,
    );
}

#[test]
fn half_a_pixel_of_noise_costs_degrees_not_tens_of_degrees() {
    let tea_box = trials(&tea_box(), MethodChoice::VirtualParallax, 31);
    report(
        "tea box (12 points, 6 cm deep, 0.4-0.6 m), virtual parallax",
        &tea_box,
    );
    // Loose bounds (about 1.5x the measured figures) that a broken
    // estimator fails: a mis-scaled or wrongly signed homography, or a
    // wrong monomial order, gives tens of degrees; always taking the false
    // solution would put the rotation median near the 12 deg gap. The
    // thesis measured 3-8 deg (rotation) and 10-20 deg (translation
    // direction) on real SIFT features.
    let s = &tea_box;
    assert!(s.best_rotation < 6.0, "{s:?}");
    assert!(s.rotation[0] < 9.0 && s.rotation[1] < 20.0, "{s:?}");
    assert!(s.translation[0] < 45.0 && s.translation[1] < 100.0, "{s:?}");
    assert!(s.normal[0] < 50.0 && s.normal[1] < 110.0, "{s:?}");
    // Better than a coin toss (always false: 0).
    assert!(s.chose_better * 100 > 50 * s.ambiguous, "{s:?}");
    assert!(s.failures <= TRIALS / 50, "{s:?}");
    // The nearly planar conrod (8 mm deep): with the automatic choice the
    // planar fit takes over where the parallax drowns in the noise.
    let conrod = trials(&conrod(), MethodChoice::Auto, 32);
    report("conrod (10 points, 8 mm deep), auto", &conrod);
    assert!(conrod.failures <= TRIALS / 10, "{conrod:?}");
}

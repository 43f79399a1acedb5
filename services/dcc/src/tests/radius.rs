//! r_j bounds (eq. 6.40) against sampled configurations.

use nalgebra::{Point3, Vector3};

use super::{default_model, rng};
use rand::Rng;

#[test]
fn radius_bounds_hold_on_10000_random_configurations() {
    let model = default_model();
    let r = model.radius_bounds();
    let mut rng = rng(7);
    let mut worst = [0.0_f64; 6];
    for _ in 0..10_000 {
        let mut q = [0.0; 6];
        for v in &mut q {
            *v = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        }
        let frames = model.arm().link_frames(&q);
        for j in 0..6 {
            let origin: Point3<f64> = frames[j] * Point3::origin();
            let axis: Vector3<f64> = frames[j] * Vector3::z();
            for part in model.parts().iter().filter(|p| p.frame > j) {
                for p in &part.hull_points_m {
                    let v = frames[part.frame] * p - origin;
                    let d = (v - axis * v.dot(&axis)).norm() + part.sweep_radius_m;
                    worst[j] = worst[j].max(d);
                }
            }
        }
    }
    for j in 0..6 {
        assert!(
            worst[j] <= r[j] + 1e-12,
            "joint {j}: {} > r {}",
            worst[j],
            r[j]
        );
        // Conservative but not absurd.
        assert!(
            r[j] < 1.3 * worst[j] + 0.05,
            "joint {j}: r {} vs {}",
            r[j],
            worst[j]
        );
    }
    eprintln!("r_j = {r:?}\nsampled max = {worst:?}");
}

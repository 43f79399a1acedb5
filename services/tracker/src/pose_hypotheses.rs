//! Start poses of the correspondence search: the rough object pose turned
//! about its own z axis (through the model centroid) over the whole circle,
//! each moved so that the model centroid projects onto the mean of the
//! detections, at the depth that matches their image spread.
//!
//! The rough pose is trusted for the object's position (centimetres) and
//! its tilt (tens of degrees), not for its turn about z: the pattern itself
//! must tell which way round it lies, and a pattern that looks alike after
//! some turn is ambiguous whatever the rough pose says.

use common::camera::CameraIntrinsics;
use common::config::TrackerConfig;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::rough_view::project;
use crate::similarity::{mean, spread};

/// Spacing of the turn hypotheses, rad. The assign-and-fit iteration
/// converges from half of it (5 deg) plus the rough tilt and position
/// errors for the elongated conrod pattern; 36 starts cost a few ms.
pub const TURN_STEP_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// The start poses cTo, one per turn of [`TURN_STEP_RAD`] about the rough
/// pose's z axis through `centroid_m` (object frame).
pub(crate) fn start_poses(
    rough_c_t_o: &Isometry3<f64>,
    points: &[Point3<f64>],
    centroid_m: &Point3<f64>,
    camera: &CameraIntrinsics,
    detections: &[[f64; 2]],
    config: &TrackerConfig,
) -> Vec<Isometry3<f64>> {
    let turns = (std::f64::consts::TAU / TURN_STEP_RAD).round() as usize;
    let about_centroid = Isometry3::from_parts(
        Translation3::from(centroid_m.coords),
        UnitQuaternion::identity(),
    );
    (0..turns)
        .map(|k| {
            let turn = Isometry3::rotation(Vector3::z() * (k as f64 * TURN_STEP_RAD));
            let turned = rough_c_t_o * about_centroid * turn * about_centroid.inverse();
            recentred(&turned, points, centroid_m, camera, detections, config)
        })
        .collect()
}

/// `c_t_o` moved in the camera frame so that the model centroid projects
/// onto the detections' mean, its depth scaled by the ratio of the image
/// spreads when both sets are about the same size (else kept).
fn recentred(
    c_t_o: &Isometry3<f64>,
    points: &[Point3<f64>],
    centroid_m: &Point3<f64>,
    camera: &CameraIntrinsics,
    detections: &[[f64; 2]],
    config: &TrackerConfig,
) -> Isometry3<f64> {
    let centre_c = c_t_o * centroid_m;
    if detections.is_empty() || centre_c.z <= 0.0 {
        return *c_t_o;
    }
    let predicted: Vec<[f64; 2]> = project(camera, c_t_o, points)
        .into_iter()
        .flatten()
        .collect();
    let comparable =
        2 * detections.len() >= predicted.len() && detections.len() <= 2 * predicted.len();
    let ratio = spread(&predicted) / spread(detections);
    let max = config.max_scale_ratio;
    let depth_scale = if comparable && ratio.is_finite() && ratio > 0.0 {
        // max-then-min, not clamp: an unvalidated config must not panic.
        ratio.max(1.0 / max).min(max)
    } else {
        1.0
    };
    let [x, y] = camera.normalized_from_pixel(mean(detections));
    let target = Vector3::new(x, y, 1.0) * (centre_c.z * depth_scale);
    Isometry3::from_parts(
        Translation3::from(target - centre_c.coords),
        UnitQuaternion::identity(),
    ) * c_t_o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rough_view::centroid;

    #[test]
    fn every_start_puts_the_pattern_on_the_detections_at_their_scale() {
        let camera = CameraIntrinsics::thesis_xc_hr70();
        let points: Vec<Point3<f64>> = [[0.0, 0.0], [0.06, 0.0], [0.06, 0.02], [0.0, 0.03]]
            .iter()
            .map(|p| Point3::new(p[0], p[1], 0.0))
            .collect();
        let rough = Isometry3::translation(0.02, -0.01, 0.40);
        // The truth: 0.5 m away (smaller), elsewhere in the image.
        let truth = Isometry3::translation(-0.03, 0.02, 0.50);
        let detections: Vec<[f64; 2]> = project(&camera, &truth, &points)
            .into_iter()
            .flatten()
            .collect();
        let c = centroid(&points);
        let config = TrackerConfig::default();
        let starts = start_poses(&rough, &points, &c, &camera, &detections, &config);
        assert_eq!(starts.len(), 36);
        for start in &starts {
            let centre = camera.project(&(start * c)).expect("in front");
            let want = mean(&detections);
            assert!((centre[0] - want[0]).hypot(centre[1] - want[1]) < 1e-6);
            let shown: Vec<_> = project(&camera, start, &points)
                .into_iter()
                .flatten()
                .collect();
            let scale = spread(&shown) / spread(&detections);
            assert!((scale - 1.0).abs() < 0.02, "{scale}");
        }
        // The second start is the rough pose turned 10 deg about its z axis.
        let relative = starts[0].rotation.inverse() * starts[1].rotation;
        assert!((relative.angle() - TURN_STEP_RAD).abs() < 1e-9);
        let axis = relative.axis().expect("a turn");
        assert!((axis.into_inner() - Vector3::z()).norm() < 1e-9);
    }
}

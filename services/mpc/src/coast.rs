//! The coast's stand-in measurement (thesis 7.3.1): while the tracker has
//! lost the features, the features the camera WOULD see, from the last pose
//! estimate carried to now with its twist and the measured joints, through
//! the model's eTc and intrinsics.

use common::robot::JointVector;

use crate::object_motion::ObjectEstimate;
use crate::prediction::PredictionModel;

/// The predicted p_j of every model point at `q_rad` (measured joints) and
/// `now_ns`, px; `None` for a point not in front of the camera. Points
/// outside the image are kept: the MPC's field-of-view rows are what bring
/// them back, and dropping them would leave it nothing to servo on.
pub fn predicted_features(
    model: &PredictionModel,
    q_rad: &JointVector,
    estimate: &ObjectEstimate,
    now_ns: u64,
) -> Vec<Option<[f64; 2]>> {
    let c_t_o = model.arm.camera_pose(q_rad, &model.e_t_c).inverse() * estimate.at(now_ns);
    model
        .object_points_m
        .iter()
        .map(|o_p| model.camera.project(&(c_t_o * o_p)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::object_motion::ObjectTwist;
    use crate::tests::scenario::{Q0, model, true_b_t_o};
    use nalgebra::{Point3, UnitQuaternion, Vector3};

    /// The object moves for 0.6 s after its estimate: every predicted
    /// feature is the projection of the point where rigid-body kinematics
    /// (integrated here point by point) puts it.
    #[test]
    fn predicted_features_are_the_true_projections_of_the_moved_object() {
        let m = model();
        let v = Vector3::new(0.03, -0.02, 0.01);
        let w = Vector3::new(0.1, 0.25, -0.2);
        let estimate = ObjectEstimate {
            b_t_o: true_b_t_o(),
            twist: ObjectTwist::from_base(&[v.x, v.y, v.z, w.x, w.y, w.z]),
            at_ns: 2_000_000_000,
        };
        let now_ns = 2_600_000_000;
        let got = predicted_features(&m, &Q0, &estimate, now_ns);
        // Each base-frame point moves with v + w x (p - origin); Euler steps.
        let steps = 60_000;
        let h = 0.6 / f64::from(steps);
        let b_t_c = m.arm.camera_pose(&Q0, &m.e_t_c);
        for (j, o_p) in m.object_points_m.iter().enumerate() {
            let mut origin = true_b_t_o().translation.vector;
            let mut arm = true_b_t_o().rotation * o_p.coords;
            for _ in 0..steps {
                origin += v * h;
                arm = UnitQuaternion::from_scaled_axis(w * h) * arm;
            }
            let truth = m
                .camera
                .project(&(b_t_c.inverse() * Point3::from(origin + arm)))
                .expect("in front");
            let p = got[j].expect("in front");
            let err = (p[0] - truth[0]).hypot(p[1] - truth[1]);
            assert!(err < 1e-6, "point {j}: {p:?} vs {truth:?}");
        }
        // A still estimate predicts the model's own view of it.
        let still = ObjectEstimate {
            twist: None,
            ..estimate
        };
        let view = m.features(&Q0, &true_b_t_o()).expect("in view");
        let got = predicted_features(&m, &Q0, &still, now_ns);
        assert_eq!(got, view.into_iter().map(Some).collect::<Vec<_>>());
    }
}

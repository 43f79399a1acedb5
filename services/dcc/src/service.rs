//! The answer to one `{ns}/safety/collision` request (docs/DESIGN.md §8 (collision)): the plan
//! q_k -> q(1|k) -> ... checked by eq. 6.43 and, when its first step does not
//! pass, the bisection box the controller must re-solve in (eq. 6.62).

use common::collision::CollisionModel;
use common::msg::{CollisionRequest, CollisionResponse, MAX_PLAN_STEPS, collision_verdict};

use crate::check::{BoxResult, DynamicCollisionCheck};

/// Why a request cannot be answered as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("collision request: steps = {0}, expected 1..={MAX_PLAN_STEPS}")]
    BadStepCount(u32),
    #[error("collision request: non-finite joint value")]
    NotFinite,
}

/// Checks the request's plan. Verdicts:
/// - `FREE`: the first step q_k -> q(1|k) passes eq. 6.43; `certified_steps`
///   counts the consecutive segments that pass; the box has corners q_k, q(1|k).
/// - `BOUNDED`: only the bisection box toward q(1|k) is certified; the
///   controller must bound every q(i|k) by it and re-plan.
/// - `COLLISION`: d(q_k) is within the safety margin (or the request is bad):
///   the robot must not move; the box is the point q_k.
///
/// `clearance_m` is d(q_k) (model geometry).
pub fn answer(model: &CollisionModel, request: &CollisionRequest) -> CollisionResponse {
    let mut response = CollisionResponse {
        request_seq: request.header.seq,
        verdict: collision_verdict::COLLISION,
        box_min_rad: request.q_current_rad,
        box_max_rad: request.q_current_rad,
        ..CollisionResponse::default()
    };
    let plan = match validate(request) {
        Ok(plan) => plan,
        Err(_) => {
            response.clearance_m = 0.0;
            return response;
        }
    };
    let q_k = &request.q_current_rad;
    response.clearance_m = model.distance(q_k);
    let certificate = model.certify_plan(q_k, plan);
    response.certified_steps = certificate.certified_steps as u32;
    match certificate.first_step {
        BoxResult::Collision { .. } => {}
        BoxResult::Free { joint_box } => {
            response.verdict = collision_verdict::FREE;
            response.box_min_rad = joint_box.lower_rad;
            response.box_max_rad = joint_box.upper_rad;
        }
        BoxResult::Bounded { joint_box, .. } => {
            response.verdict = collision_verdict::BOUNDED;
            response.box_min_rad = joint_box.lower_rad;
            response.box_max_rad = joint_box.upper_rad;
        }
    }
    response
}

/// The plan part of a request, if it is well formed.
pub fn validate(request: &CollisionRequest) -> Result<&[common::msg::Joints], RequestError> {
    let steps = request.steps as usize;
    if steps == 0 || steps > MAX_PLAN_STEPS {
        return Err(RequestError::BadStepCount(request.steps));
    }
    let plan = &request.plan_rad[..steps];
    let finite = request
        .q_current_rad
        .iter()
        .chain(plan.iter().flatten())
        .all(|v| v.is_finite());
    if !finite {
        return Err(RequestError::NotFinite);
    }
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::config::CollisionConfig;

    fn model() -> CollisionModel {
        CollisionModel::new(&CollisionConfig::default()).expect("default geometry")
    }

    fn request(q: [f64; 6], plan: &[[f64; 6]]) -> CollisionRequest {
        let mut r = CollisionRequest {
            q_current_rad: q,
            steps: plan.len() as u32,
            ..CollisionRequest::default()
        };
        r.plan_rad[..plan.len()].copy_from_slice(plan);
        r
    }

    /// The conrod start pose of config/conrod.toml: well clear of everything.
    const Q_START: [f64; 6] = [1.603, 1.337, -2.604, 0.016, -1.765, 0.499];

    #[test]
    fn a_small_step_in_free_space_is_free_with_its_corner_box() {
        let m = model();
        let mut q1 = Q_START;
        q1[0] += 0.005;
        let r = answer(&m, &request(Q_START, &[q1, q1]));
        assert_eq!(r.verdict, collision_verdict::FREE);
        assert_eq!(r.certified_steps, 2);
        assert_eq!(r.box_max_rad[0], q1[0]);
        assert_eq!(r.box_min_rad[0], Q_START[0]);
        assert!(r.clearance_m > 0.05, "clearance {}", r.clearance_m);
    }

    #[test]
    fn a_long_step_is_bounded_inside_the_segment() {
        let m = model();
        let mut q1 = Q_START;
        q1[1] -= 1.2;
        q1[2] += 1.0;
        let r = answer(&m, &request(Q_START, &[q1]));
        assert_eq!(r.verdict, collision_verdict::BOUNDED, "{r:?}");
        assert!(r.box_max_rad[1] <= Q_START[1] && r.box_min_rad[1] > q1[1]);
    }

    #[test]
    fn a_configuration_in_collision_must_not_move() {
        let m = model();
        // Upper arm level, forearm folded straight down through the table top.
        let q = [0.0, 0.0, -std::f64::consts::PI, 0.0, 0.0, 0.0];
        assert!(
            m.distance(&q) <= m.safety_margin_m(),
            "d = {}",
            m.distance(&q)
        );
        let r = answer(&m, &request(q, &[q]));
        assert_eq!(r.verdict, collision_verdict::COLLISION);
        assert_eq!(r.box_min_rad, q);
        assert_eq!(r.box_max_rad, q);
    }

    #[test]
    fn bad_requests_are_answered_as_collisions() {
        let m = model();
        let r = answer(&m, &request(Q_START, &[]));
        assert_eq!(r.verdict, collision_verdict::COLLISION);
        let mut bad = Q_START;
        bad[3] = f64::NAN;
        let r = answer(&m, &request(Q_START, &[bad]));
        assert_eq!(r.verdict, collision_verdict::COLLISION);
        assert_eq!(
            validate(&request(Q_START, &[bad])),
            Err(RequestError::NotFinite)
        );
    }
}

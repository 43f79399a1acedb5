//! The answer to one `{ns}/safety/collision` request (docs/DESIGN.md §8 (collision)): the plan
//! q_k -> q(1|k) -> ... checked by eq. 6.43 and, when its first step does not
//! pass, the bisection box the controller must re-solve in (eq. 6.62); or a
//! box centred on q_k, shrunk until the r_j bound certifies it.

use common::collision::CollisionModel;
use common::msg::{
    CollisionRequest, CollisionResponse, MAX_PLAN_STEPS, collision_request_kind, collision_verdict,
};

use crate::check::{BoxResult, DynamicCollisionCheck};

/// Why a request cannot be answered as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("collision request: steps = {0}, expected 1..={MAX_PLAN_STEPS}")]
    BadStepCount(u32),
    #[error("collision request: non-finite joint value")]
    NotFinite,
    #[error("collision request: a box request with steps = {0}, expected 0")]
    BoxWithSteps(u32),
    #[error("collision request: box half width {0} rad, expected finite and >= 0")]
    BadHalfWidth(f64),
    #[error("collision request: kind = {0}, expected 0 (plan) or 1 (box)")]
    BadKind(u32),
}

/// Checks the request's plan. Verdicts:
/// - `FREE`: the first step q_k -> q(1|k) passes eq. 6.43; `certified_steps`
///   counts the consecutive segments that pass; the box has corners q_k, q(1|k).
/// - `BOUNDED`: only the bisection box toward q(1|k) is certified; the
///   controller must bound every q(i|k) by it and re-plan.
/// - `COLLISION`: d(q_k) is within the safety margin (or the request is bad):
///   the robot must not move; the box is the point q_k.
///
/// A `BOX` request gets `FREE` when the whole box [q_k - h, q_k + h] keeps
/// the margin, `BOUNDED` with the box shrunk about q_k until it does, and
/// `COLLISION` as above; `certified_steps` is 0.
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
    if request.kind == collision_request_kind::BOX {
        if let Some((joint_box, share)) = model.centred_box(q_k, &request.box_half_rad) {
            response.verdict = if share >= 1.0 {
                collision_verdict::FREE
            } else {
                collision_verdict::BOUNDED
            };
            response.box_min_rad = joint_box.lower_rad;
            response.box_max_rad = joint_box.upper_rad;
        }
        return response;
    }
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

/// The plan part of a request (empty for a box request), if it is well formed.
pub fn validate(request: &CollisionRequest) -> Result<&[common::msg::Joints], RequestError> {
    let steps = request.steps as usize;
    match request.kind {
        collision_request_kind::PLAN => {
            if steps == 0 || steps > MAX_PLAN_STEPS {
                return Err(RequestError::BadStepCount(request.steps));
            }
        }
        collision_request_kind::BOX => {
            if steps != 0 {
                return Err(RequestError::BoxWithSteps(request.steps));
            }
            if let Some(&h) = request
                .box_half_rad
                .iter()
                .find(|h| !(h.is_finite() && **h >= 0.0))
            {
                return Err(RequestError::BadHalfWidth(h));
            }
        }
        kind => return Err(RequestError::BadKind(kind)),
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

    fn box_request(q: [f64; 6], half: [f64; 6]) -> CollisionRequest {
        CollisionRequest {
            q_current_rad: q,
            kind: collision_request_kind::BOX,
            box_half_rad: half,
            ..CollisionRequest::default()
        }
    }

    #[test]
    fn a_small_centred_box_in_free_space_is_free_as_asked() {
        let m = model();
        let half = [0.01; 6];
        let r = answer(&m, &box_request(Q_START, half));
        assert_eq!(r.verdict, collision_verdict::FREE, "{r:?}");
        assert_eq!(r.certified_steps, 0);
        for j in 0..6 {
            assert_eq!(r.box_min_rad[j], Q_START[j] - half[j]);
            assert_eq!(r.box_max_rad[j], Q_START[j] + half[j]);
        }
    }

    #[test]
    fn a_large_centred_box_is_shrunk_until_the_radius_bound_certifies_it() {
        let m = model();
        let half = [0.5; 6];
        let r = answer(&m, &box_request(Q_START, half));
        assert_eq!(r.verdict, collision_verdict::BOUNDED, "{r:?}");
        let radii = m.radius_bounds();
        let da = m.distance(&Q_START) - m.safety_margin_m() - crate::DISTANCE_TOLERANCE_M;
        let share = (r.box_max_rad[0] - Q_START[0]) / half[0];
        assert!(share > 0.0 && share < 1.0, "share {share}");
        let reach: f64 = (0..6)
            .map(|j| radii[j] * (r.box_max_rad[j] - Q_START[j]))
            .sum();
        assert!(
            reach < da && reach > 0.99 * da,
            "reach {reach} m, usable {da} m"
        );
        for j in 0..6 {
            let lo = Q_START[j] - r.box_min_rad[j];
            let hi = r.box_max_rad[j] - Q_START[j];
            assert!((lo - hi).abs() < 1e-12 && (hi / half[j] - share).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_box_requests_are_answered_as_collisions_and_named() {
        let m = model();
        let mut half = [0.01; 6];
        half[2] = -0.01;
        let r = answer(&m, &box_request(Q_START, half));
        assert_eq!(r.verdict, collision_verdict::COLLISION);
        assert_eq!(
            validate(&box_request(Q_START, half)),
            Err(RequestError::BadHalfWidth(-0.01))
        );
        half[2] = f64::NAN;
        assert!(matches!(
            validate(&box_request(Q_START, half)),
            Err(RequestError::BadHalfWidth(h)) if h.is_nan()
        ));
        let mut with_steps = box_request(Q_START, [0.01; 6]);
        with_steps.steps = 2;
        assert_eq!(validate(&with_steps), Err(RequestError::BoxWithSteps(2)));
        let mut unknown = box_request(Q_START, [0.01; 6]);
        unknown.kind = 7;
        assert_eq!(validate(&unknown), Err(RequestError::BadKind(7)));
        assert_eq!(answer(&m, &unknown).verdict, collision_verdict::COLLISION);
    }

    #[test]
    fn a_centred_box_at_a_configuration_in_collision_is_refused() {
        let m = model();
        let q = [0.0, 0.0, -std::f64::consts::PI, 0.0, 0.0, 0.0];
        let r = answer(&m, &box_request(q, [0.01; 6]));
        assert_eq!(r.verdict, collision_verdict::COLLISION);
        assert_eq!((r.box_min_rad, r.box_max_rad), (q, q));
    }
}

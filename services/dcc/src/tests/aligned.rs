//! d(q) against the independent oracle (`sim::clearance`) where parallel box
//! faces made parry overestimate: the flange pointing straight down over
//! every obstacle, yawed parallel to it, at heights from penetration to clear.

use common::geometry::pose_from_spec;
use common::msg::{CollisionRequest, Joints, collision_verdict};
use rand::Rng;
use rand::rngs::StdRng;
use sim::clearance::TrueClearance;

use super::{default_model, rng};
use crate::{CollisionModel, answer};

/// Aligned configurations checked; `DCC_ALIGNED=100000` for the full run.
fn aligned_count() -> usize {
    std::env::var("DCC_ALIGNED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000)
}

/// The flange pose above `obstacle` (index), pointing down, yawed by one of
/// the obstacle's axes (or at random), with the gripper's tip `gap_m` above
/// the obstacle's top face; its in-limit IK solutions.
pub(crate) fn flange_down_over(
    model: &CollisionModel,
    obstacle: usize,
    gap_m: f64,
    rng: &mut StdRng,
) -> Vec<Joints> {
    let o = &model.obstacles()[obstacle];
    let h = o.half_extents_m;
    // Over the face (and a little beyond its edges); the table: near the arm.
    let reach = |half: f64| (half + 0.08).min(0.35);
    let local = nalgebra::Point3::new(
        rng.random_range(-reach(h.x)..reach(h.x)),
        rng.random_range(-reach(h.y)..reach(h.y)),
        h.z,
    );
    let top = o.pose * local;
    let (x, y) = if o.name == "table" {
        (rng.random_range(-0.55..0.55), rng.random_range(-0.55..0.55))
    } else {
        (top.x, top.y)
    };
    let (_, _, obstacle_yaw) = o.pose.rotation.euler_angles();
    let yaw_deg = if rng.random_bool(0.8) {
        obstacle_yaw.to_degrees() + 90.0 * f64::from(rng.random_range(0..4))
    } else {
        rng.random_range(-180.0..180.0)
    };
    // Gripper box: 0.10 m along flange z from the flange plane.
    let z = top.z + 0.10 + gap_m;
    let Ok(pose) = pose_from_spec([x, y, z], &format!("Rz({yaw_deg}) Rx(180)")) else {
        return Vec::new();
    };
    model.arm().inverse_kinematics(&pose)
}

/// The configurations of the audit (issue 9): the model said 32.0 mm at q0,
/// the exact distance is 1.45 mm; [q1] from q0 was certified FREE and ends
/// 6.5 mm inside textbook_1.
pub(crate) const AUDIT_Q0: Joints = [
    1.9022495645852322,
    0.6581038599061696,
    -2.6716630252753584,
    4.44e-16,
    -1.1280334882206047,
    -0.4686688165911397,
];
pub(crate) const AUDIT_Q1: Joints = [
    1.9022495645852322,
    0.645284812038164,
    -2.675310494681689,
    4.44e-16,
    -1.111566970946269,
    -0.4686688165911397,
];

#[test]
fn the_audited_step_into_textbook_1_is_not_certified() {
    let model = default_model();
    let oracle = TrueClearance::new(&model);
    let mut request = CollisionRequest {
        q_current_rad: AUDIT_Q0,
        steps: 1,
        ..CollisionRequest::default()
    };
    request.plan_rad[0] = AUDIT_Q1;
    let response = answer(&model, &request);
    // q0 is already inside the 5 mm margin: the robot must not move.
    assert_eq!(
        response.verdict,
        collision_verdict::COLLISION,
        "{response:?}: model d(q0) {} m",
        model.distance(&AUDIT_Q0)
    );
    let d0 = model.distance(&AUDIT_Q0);
    let truth0 = oracle.distance(&AUDIT_Q0);
    assert!((d0 - truth0).abs() <= 1e-6, "model {d0} vs oracle {truth0}");
    assert!((truth0 - 1.45e-3).abs() < 0.05e-3, "oracle {truth0}");
    assert_eq!(oracle.distance(&AUDIT_Q1), 0.0);
    let report = model.clearance_report(&AUDIT_Q0).expect("pairs");
    assert_eq!(
        (report.part.as_str(), report.obstacle.as_str()),
        ("gripper", "textbook_1")
    );
}

#[test]
fn distance_equals_the_oracle_on_aligned_flange_down_configurations() {
    let model = default_model();
    let oracle = TrueClearance::new(&model);
    let mut rng = rng(431);
    let n = aligned_count();
    let (mut checked, mut in_margin, mut contact) = (0, 0, 0);
    let mut worst: f64 = 0.0;
    while checked < n {
        let obstacle = rng.random_range(0..model.obstacles().len());
        let gap_m = rng.random_range(-0.01..0.06);
        for q in flange_down_over(&model, obstacle, gap_m, &mut rng) {
            let d = model.distance(&q);
            let truth = oracle.distance(&q);
            assert!(
                (d - truth).abs() <= 1e-6,
                "q {q:?}: model {d} m, oracle {truth} m"
            );
            worst = worst.max((d - truth).abs());
            in_margin += usize::from(truth <= model.safety_margin_m());
            contact += usize::from(truth == 0.0);
            checked += 1;
        }
    }
    eprintln!(
        "{checked} aligned configurations: {in_margin} within the margin, {contact} in contact, \
         max |model - oracle| {worst:e} m"
    );
    assert!(
        in_margin > checked / 20 && contact > 0,
        "the sweep must reach contact"
    );
}

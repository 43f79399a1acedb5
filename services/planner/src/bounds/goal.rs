//! The closed-loop goal as a function of the object-pose deviation, its
//! Jacobian, and the linear bounds of eq. 6.51.

use common::geometry::{skew, theta_r_from_rotation, zyx_rate_matrix};
use common::robot::{ArmModel, JointVector};
use dcc::JointBox;
use nalgebra::{Isometry3, Matrix3, Matrix6, Vector6};
use std::f64::consts::PI;

use super::{BoundsError, PoseDelta, PoseDeviation, check_isometry};

/// The nominal goal must reach its flange pose this closely (m, rad).
const GOAL_MATCH_TOL: f64 = 1e-7;
/// How far the goal must stay from each singularity, at the nominal and over
/// the whole box: shoulder r (m), elbow |cos q3|, wrist |sin q5| (about 3
/// deg for the angles). Nearer, joint rates grow as 1 / margin and the
/// branch can flip within the box between the points a search looks at.
pub(crate) const SINGULAR_MARGINS: [f64; 3] = [0.02, 0.05, 0.05];

/// bTe the closed loop converges to (eqs. 6.46-6.47 with cTo = cTo*):
/// bTo oTc* eTc^-1, oTc* being the desired camera pose in the object frame.
pub fn goal_flange_pose(
    b_t_o: &Isometry3<f64>,
    o_t_c_desired: &Isometry3<f64>,
    e_t_c: &Isometry3<f64>,
) -> Isometry3<f64> {
    b_t_o * o_t_c_desired * e_t_c.inverse()
}

/// Why the closed-loop goal is not defined at some deviation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum GoalFailure {
    #[error("the flange pose is out of reach")]
    Unreachable,
    /// No IK solution carries the nominal's labels: the pose sits on a
    /// shoulder, elbow or wrist singularity where branches merge.
    #[error("the nominal's IK branch does not exist there (singular pose)")]
    BranchMissing,
    /// Closer to the shoulder, elbow or wrist singularity than
    /// `SINGULAR_MARGINS`: the branch continuous with the nominal may
    /// change there, and its range is not bounded by this analysis.
    #[error("within the margin of the {0} singularity, where the IK branch may change")]
    NearSingularity(&'static str),
    #[error("the robot Jacobian is singular there")]
    SingularJacobian,
    /// A joint would turn by about pi or more: unwrapping near the nominal
    /// is then ambiguous.
    #[error("joint {0} (0-based) turns by about pi or more")]
    JointSwing(usize),
}

/// The discrete IK branch of a configuration of the A465 structure: which of
/// the up to 8 geometric solutions it is. Each label is the sign of a
/// quantity that is zero only on the corresponding singularity, so along a
/// continuous closed-loop motion that avoids them the branch is fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Branch {
    /// Wrist centre in front of joint 1's direction: r = a2 c2 - d4 s23 > 0.
    pub shoulder_front: bool,
    /// cos q3 > 0.
    pub elbow_positive: bool,
    /// sin q5 > 0.
    pub wrist_positive: bool,
}

/// How far from each singularity a configuration is, signed by its branch
/// (all positive on the branch): r (m), cos q3, sin q5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchMargins {
    pub shoulder_m: f64,
    pub elbow: f64,
    pub wrist: f64,
}

/// (r, cos q3, sin q5) with their gradients in q.
pub(crate) fn label_quantities(arm: &ArmModel, q: &JointVector) -> [(f64, JointVector); 3] {
    let (a2, d4) = (arm.dh()[1].a_m, arm.dh()[3].d_m);
    let (s2, c2) = q[1].sin_cos();
    let (s23, c23) = (q[1] + q[2]).sin_cos();
    let r = a2 * c2 - d4 * s23;
    let dr = [0.0, -a2 * s2 - d4 * c23, -d4 * c23, 0.0, 0.0, 0.0];
    let (s3, c3) = q[2].sin_cos();
    let (s5, c5) = q[4].sin_cos();
    [
        (r, dr),
        (c3, [0.0, 0.0, -s3, 0.0, 0.0, 0.0]),
        (s5, [0.0, 0.0, 0.0, 0.0, c5, 0.0]),
    ]
}

impl Branch {
    pub fn of(arm: &ArmModel, q: &JointVector) -> Branch {
        let [r, c3, s5] = label_quantities(arm, q).map(|(v, _)| v);
        Branch {
            shoulder_front: r > 0.0,
            elbow_positive: c3 > 0.0,
            wrist_positive: s5 > 0.0,
        }
    }

    pub(crate) fn signs(&self) -> [f64; 3] {
        [
            self.shoulder_front,
            self.elbow_positive,
            self.wrist_positive,
        ]
        .map(|b| if b { 1.0 } else { -1.0 })
    }

    pub fn margins(&self, arm: &ArmModel, q: &JointVector) -> BranchMargins {
        let s = self.signs();
        let [r, c3, s5] = label_quantities(arm, q).map(|(v, _)| v);
        BranchMargins {
            shoulder_m: s[0] * r,
            elbow: s[1] * c3,
            wrist: s[2] * s5,
        }
    }
}

pub(crate) const SINGULARITY_NAMES: [&str; 3] = ["shoulder", "elbow", "wrist"];

/// The positioning task under pose uncertainty: the estimated object pose
/// bTo_hat, the desired camera pose oTc*, eTc, and the planned goal q_hat
/// (an IK solution of the nominal goal flange pose; its branch is the one
/// the closed loop stays on).
#[derive(Debug, Clone)]
pub struct ClosedLoopGoal {
    arm: ArmModel,
    b_t_o: Isometry3<f64>,
    o_t_e: Isometry3<f64>,
    q_goal_rad: JointVector,
    branch: Branch,
}

impl ClosedLoopGoal {
    /// Checks that `q_goal_rad` reaches bTo_hat oTc* eTc^-1 and is off every
    /// singularity; joint limits are checked later, on the bounds.
    pub fn new(
        arm: ArmModel,
        b_t_o_estimate: Isometry3<f64>,
        o_t_c_desired: Isometry3<f64>,
        e_t_c: Isometry3<f64>,
        q_goal_rad: JointVector,
    ) -> Result<Self, BoundsError> {
        check_isometry("bTo estimate", &b_t_o_estimate)?;
        check_isometry("oTc desired", &o_t_c_desired)?;
        check_isometry("eTc", &e_t_c)?;
        for (j, v) in q_goal_rad.iter().enumerate() {
            super::check_finite(&format!("q_goal_rad[{j}]"), *v)?;
        }
        let target = goal_flange_pose(&b_t_o_estimate, &o_t_c_desired, &e_t_c);
        let reached = arm.flange_pose(&q_goal_rad);
        let position_m = (reached.translation.vector - target.translation.vector).norm();
        let rotation_rad =
            theta_r_from_rotation(reached.rotation.inverse() * target.rotation).norm();
        if position_m.is_nan()
            || rotation_rad.is_nan()
            || position_m > GOAL_MATCH_TOL
            || rotation_rad > GOAL_MATCH_TOL
        {
            return Err(BoundsError::GoalMismatch {
                position_m,
                rotation_rad,
            });
        }
        let branch = Branch::of(&arm, &q_goal_rad);
        let margins = branch.margins(&arm, &q_goal_rad);
        let values = [margins.shoulder_m, margins.elbow, margins.wrist];
        for (k, value) in values.iter().enumerate() {
            if *value < SINGULAR_MARGINS[k] {
                let name = SINGULARITY_NAMES[k];
                return Err(BoundsError::NominalGoal(GoalFailure::NearSingularity(name)));
            }
        }
        Ok(ClosedLoopGoal {
            arm,
            b_t_o: b_t_o_estimate,
            o_t_e: o_t_c_desired * e_t_c.inverse(),
            q_goal_rad,
            branch,
        })
    }

    pub fn arm(&self) -> &ArmModel {
        &self.arm
    }

    /// q_hat, the open-loop goal.
    pub fn q_goal_rad(&self) -> JointVector {
        self.q_goal_rad
    }

    pub fn branch(&self) -> Branch {
        self.branch
    }

    /// bTo_hat.
    pub fn b_t_o_estimate(&self) -> Isometry3<f64> {
        self.b_t_o
    }

    /// The goal flange pose when the actual object deviates by `d`:
    /// bTo_hat oT'o(d) oTc* eTc^-1.
    pub fn flange_pose_at(&self, d: &PoseDeviation) -> Isometry3<f64> {
        self.b_t_o * d.to_isometry() * self.o_t_e
    }

    /// IK of `b_t_e` on the nominal's branch, each joint unwrapped to within
    /// pi of q_hat: the configuration continuous with q_hat as long as no
    /// singularity is crossed (see [`Branch`]).
    pub fn goal_for_flange(&self, b_t_e: &Isometry3<f64>) -> Result<JointVector, GoalFailure> {
        let solutions = self.arm.inverse_kinematics_unfiltered(b_t_e);
        if solutions.is_empty() {
            return Err(GoalFailure::Unreachable);
        }
        let q = solutions
            .into_iter()
            .find(|q| Branch::of(&self.arm, q) == self.branch)
            .ok_or(GoalFailure::BranchMissing)?;
        Ok(std::array::from_fn(|j| {
            let turn = (q[j] - self.q_goal_rad[j] + PI).rem_euclid(2.0 * PI) - PI;
            self.q_goal_rad[j] + turn
        }))
    }

    /// q(d): the closed-loop goal for the object deviation `d`.
    pub fn goal_at(&self, d: &PoseDeviation) -> Result<JointVector, GoalFailure> {
        self.goal_for_flange(&self.flange_pose_at(d))
    }

    /// q(d) and dq/dd (6 x 6; columns dx, dy, dz, dphi, dalpha, dpsi):
    /// J_base(q)^-1 times the flange twist per unit deviation parameter (the
    /// inverse Jacobian of eq. 6.51, generalised to d != 0).
    pub fn goal_jacobian_at(
        &self,
        d: &PoseDeviation,
    ) -> Result<(JointVector, Matrix6<f64>), GoalFailure> {
        let q = self.goal_at(d)?;
        let j_inv = self
            .arm
            .jacobian_base(&q)
            .try_inverse()
            .ok_or(GoalFailure::SingularJacobian)?;
        Ok((q, j_inv * self.twist_per_parameter(d)))
    }

    /// d[v_e; omega] / d(deviation), base frame, v of the flange origin: with
    /// p_e = bTo (t + R(a) m) for m the flange origin in the deviated object
    /// frame, v = bRo (dt + omega_o x R(a) m), omega = bRo omega_o and
    /// omega_o = E(a) da (the z-y-x rate matrix).
    fn twist_per_parameter(&self, d: &PoseDeviation) -> Matrix6<f64> {
        let b_r_o: Matrix3<f64> = self.b_t_o.rotation.to_rotation_matrix().into_inner();
        let o_r_o = d.to_isometry().rotation.to_rotation_matrix().into_inner();
        let e = zyx_rate_matrix(d.zyx_rad);
        let lever = o_r_o * self.o_t_e.translation.vector;
        let mut a = Matrix6::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&b_r_o);
        a.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-b_r_o * skew(&lever) * e));
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&(b_r_o * e));
        a
    }

    /// Eq. 6.51: q_hat +- sum_k |dq_j/dd_k| Delta_k, the first-order image of
    /// the box (exact for a linear map; the closed loop can fall outside).
    pub fn linear_bounds(&self, delta: &PoseDelta) -> Result<LinearBounds, BoundsError> {
        let (_, jacobian) = self
            .goal_jacobian_at(&PoseDeviation::ZERO)
            .map_err(|cause| BoundsError::GoalUndefined {
                deviation: PoseDeviation::ZERO,
                cause,
            })?;
        let h = delta.to_vector();
        let half: Vector6<f64> = jacobian.abs() * h;
        Ok(LinearBounds {
            q_goal_rad: self.q_goal_rad,
            half_width_rad: [half[0], half[1], half[2], half[3], half[4], half[5]],
            jacobian,
        })
    }
}

/// The symmetric first-order bounds of eq. 6.51 about q_hat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearBounds {
    pub q_goal_rad: JointVector,
    /// sum_k |G_jk| Delta_k per joint, rad.
    pub half_width_rad: JointVector,
    /// G = dq/dd at d = 0.
    pub jacobian: Matrix6<f64>,
}

impl LinearBounds {
    pub fn lower_rad(&self) -> JointVector {
        std::array::from_fn(|j| self.q_goal_rad[j] - self.half_width_rad[j])
    }

    pub fn upper_rad(&self) -> JointVector {
        std::array::from_fn(|j| self.q_goal_rad[j] + self.half_width_rad[j])
    }

    pub fn joint_box(&self) -> JointBox {
        JointBox {
            lower_rad: self.lower_rad(),
            upper_rad: self.upper_rad(),
        }
    }
}

//! Visible vertices from virtual IBVS (thesis 5.6.2-5.6.4, eqs. 5.14-5.16,
//! Figs. 5.6-5.7).
//!
//! IBVS is simulated on the model, no process and no I/O: the image
//! features of static object points seen from q (forward kinematics, eTc,
//! projection) are driven towards the features seen from the goal by the
//! law of 3.3.2, v_c = -lambda L^+ (s - s*) in normalized coordinates with
//! the interaction matrix at the current features and model depths, and
//! qd = J_c^+ v_c; both inverses are the damped least squares of 4.5.4
//! (Appendix C, eqs. C.1, C.3), which keeps the run usable near
//! singularities (5.6.4). q is integrated with a fixed step.
//!
//! The straight image paths of IBVS keep the features in view, but its
//! joint path can be long (camera retreat), so it is only a source of
//! vertices: from a converged run, the backward half-distance rule
//! (eqs. 5.14-5.15); from a failed one, the configuration closest to the
//! goal (eq. 5.16). [`plan_visible_path`] inserts such vertices recursively
//! until the DVC (5.5.3, eq. 5.13) certifies every segment.
//!
//! Collisions are not checked here: as the thesis says (5.6.2), the
//! vertices must still pass the DCC, e.g. with `prm::Roadmap::segment_certified`.

mod plan;
mod select;
mod simulate;
#[cfg(test)]
mod tests;

pub use plan::{InsertedVertex, PlanError, PlanOptions, VisiblePath, plan_visible_path};
pub use select::{
    HalfDistanceFrom, SelectionRule, VertexChoice, joint_distance_rad, select_vertex,
};
pub use simulate::{
    IbvsEnd, IbvsScene, IbvsTrajectory, VirtualIbvsError, VirtualIbvsOptions, features_px, simulate,
};

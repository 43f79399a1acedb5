//! Recursive insertion of virtual-IBVS vertices until the DVC certifies
//! every segment (thesis 5.6.3: "applied recursively for each segment ...
//! until the continuous visibility criterion is met in DVC").

use common::msg::Joints;
use thiserror::Error;

use super::select::{HalfDistanceFrom, SelectionRule, select_vertex};
use super::simulate::{
    IbvsEnd, IbvsScene, VirtualIbvsError, VirtualIbvsOptions, check_joints, features_px, simulate,
};
use crate::dvc::{DvcCheck, DvcError};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanOptions {
    pub ibvs: VirtualIbvsOptions,
    pub half_distance_from: HalfDistanceFrom,
    /// Recursion depth: a segment is split at most this many times.
    pub max_depth: u32,
    /// Inserted vertices over the whole plan.
    pub max_vertices: usize,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            ibvs: VirtualIbvsOptions::default(),
            half_distance_from: HalfDistanceFrom::default(),
            max_depth: 6,
            max_vertices: 16,
        }
    }
}

/// One inserted vertex and where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InsertedVertex {
    pub q_rad: Joints,
    pub rule: SelectionRule,
    /// How the IBVS run it was taken from ended.
    pub ibvs_end: IbvsEnd,
    /// Samples the choice was moved along the run to reach a configuration
    /// inside the DVC's frustum (0: the rule's own pick).
    pub shifted_samples: usize,
    pub depth: u32,
}

/// q_start, inserted vertices..., q_goal: every segment DVC-certified.
#[derive(Debug, Clone, PartialEq)]
pub struct VisiblePath {
    pub waypoints_rad: Vec<Joints>,
    pub inserted: Vec<InsertedVertex>,
    /// IBVS runs simulated.
    pub ibvs_runs: usize,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    #[error("virtual IBVS input: {0}")]
    Input(#[from] VirtualIbvsError),
    #[error("DVC: {0}")]
    Dvc(#[from] DvcError),
    #[error("{which} is not a visible vertex (DVC margin {margin_m} m)")]
    EndpointNotVisible { which: &'static str, margin_m: f64 },
    #[error("segment still not certified at recursion depth {depth}")]
    DepthExhausted { depth: u32 },
    #[error("vertex budget of {max_vertices} spent")]
    VertexBudget { max_vertices: usize },
    #[error("virtual IBVS ({end:?}) offers no visible vertex for a segment at depth {depth}")]
    NoVertex { end: IbvsEnd, depth: u32 },
}

/// Plans start -> goal through visible vertices: if the DVC certifies the
/// segment, done; else a virtual-IBVS vertex (eqs. 5.14-5.16) splits it and
/// both halves recurse, within the depth and vertex budgets.
pub fn plan_visible_path(
    scene: &IbvsScene,
    dvc: &DvcCheck,
    start: &Joints,
    goal: &Joints,
    options: &PlanOptions,
) -> Result<VisiblePath, PlanError> {
    scene.validate()?;
    check_joints("start", start)?;
    check_joints("goal", goal)?;
    for (which, q) in [("start", start), ("goal", goal)] {
        let margin_m = dvc.margin(q)?.margin_m;
        let visible = margin_m > dvc.config().tolerance_m;
        if !visible {
            return Err(PlanError::EndpointNotVisible { which, margin_m });
        }
    }
    let mut path = VisiblePath {
        waypoints_rad: vec![*start],
        inserted: Vec::new(),
        ibvs_runs: 0,
    };
    let planner = Planner {
        scene,
        dvc,
        options,
    };
    planner.segment(start, goal, 0, &mut path)?;
    Ok(path)
}

struct Planner<'a> {
    scene: &'a IbvsScene,
    dvc: &'a DvcCheck,
    options: &'a PlanOptions,
}

impl Planner<'_> {
    /// Appends the waypoints after `a` up to and including `b`.
    fn segment(
        &self,
        a: &Joints,
        b: &Joints,
        depth: u32,
        path: &mut VisiblePath,
    ) -> Result<(), PlanError> {
        if self.dvc.certify_segment(a, b)?.is_certified() {
            path.waypoints_rad.push(*b);
            return Ok(());
        }
        if depth >= self.options.max_depth {
            return Err(PlanError::DepthExhausted { depth });
        }
        let max_vertices = self.options.max_vertices;
        if path.inserted.len() >= max_vertices {
            return Err(PlanError::VertexBudget { max_vertices });
        }
        let desired = features_px(self.scene, b)?;
        let run = simulate(self.scene, a, &desired, &self.options.ibvs)?;
        path.ibvs_runs += 1;
        let no_vertex = PlanError::NoVertex {
            end: run.end,
            depth,
        };
        let choice =
            select_vertex(&run, b, self.options.half_distance_from).ok_or(no_vertex.clone())?;
        let (index, shifted_samples) = self.nearest_visible(&run.q_rad, choice.index)?;
        let Some(index) = index else {
            return Err(no_vertex);
        };
        let v = run.q_rad[index];
        path.inserted.push(InsertedVertex {
            q_rad: v,
            rule: choice.rule,
            ibvs_end: run.end,
            shifted_samples,
            depth,
        });
        tracing::debug!(depth, index, ?choice.rule, "virtual IBVS vertex");
        self.segment(a, &v, depth + 1, path)?;
        self.segment(&v, b, depth + 1, path)
    }

    /// The sample nearest `index` (outward, later samples first on ties)
    /// inside the DVC's frustum, excluding the run's start: the IBVS keeps
    /// the features in the image, not necessarily in a smaller ROI.
    fn nearest_visible(
        &self,
        q: &[Joints],
        index: usize,
    ) -> Result<(Option<usize>, usize), PlanError> {
        let tol = self.dvc.config().tolerance_m;
        for shift in 0..q.len() {
            for k in [index.checked_add(shift), index.checked_sub(shift)]
                .into_iter()
                .flatten()
            {
                if k == 0 || k >= q.len() {
                    continue;
                }
                if self.dvc.margin(&q[k])?.margin_m > tol {
                    return Ok((Some(k), shift));
                }
            }
        }
        Ok((None, 0))
    }
}

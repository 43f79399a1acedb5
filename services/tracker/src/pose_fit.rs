//! One start pose refined into a candidate correspondence, ICP-like in full
//! perspective: assign the detections to the model points projected at the
//! current pose cTo (Kuhn-Munkres, gated), fit cTo to the matched pairs
//! (PnP: Levenberg-Marquardt on the reprojection error), and repeat with a
//! gate shrinking from the pattern's image size to the final one, until the
//! assignment no longer changes.

use common::camera::CameraIntrinsics;
use common::config::TrackerConfig;
use common::pnp::{PnpSettings, refine};
use nalgebra::{Isometry3, Point3};

use crate::assignment::{Assignment, assign};
use crate::similarity::spread;

/// Assign-and-fit rounds per start: the gate halves per round (about 3
/// rounds from the pattern's size to the final gate), then the assignment
/// settles within a few more.
const MAX_ROUNDS: usize = 12;
/// Fewest matched pairs a pose is fitted to: 3 leave the P3P ambiguity.
const MIN_PAIRS_TO_FIT: usize = 4;
/// Each round's PnP polishes the previous round's pose: a few LM steps do.
const PNP: PnpSettings = PnpSettings {
    max_iterations: 30,
    step_tolerance: 1e-9,
};

/// What a correspondence is searched in.
pub(crate) struct Problem<'a> {
    pub camera: &'a CameraIntrinsics,
    /// Model points, object frame (index = model point = assignment row).
    pub points: &'a [Point3<f64>],
    pub detections: &'a [[f64; 2]],
    pub config: &'a TrackerConfig,
}

/// A settled assignment and the pose fitted to it.
#[derive(Debug, Clone)]
pub(crate) struct Candidate {
    pub assignment: Assignment,
    pub c_t_o: Isometry3<f64>,
    /// The final gate of this candidate, px.
    pub gate_px: f64,
}

impl Problem<'_> {
    /// Projections of every model point at `c_t_o`; a point that does not
    /// project is infinitely far (it stays unmatched).
    pub fn projected(&self, c_t_o: &Isometry3<f64>) -> Vec<[f64; 2]> {
        self.points
            .iter()
            .map(|p| {
                self.camera
                    .project(&(c_t_o * p))
                    .unwrap_or([f64::INFINITY; 2])
            })
            .collect()
    }

    /// The configured gate, raised in proportion to the pattern's image
    /// spread (the model's point errors grow with it).
    pub fn final_gate_px(&self, projected: &[[f64; 2]]) -> f64 {
        let relative = 2.0 * self.config.max_residual_fraction * spread(&shown(projected));
        self.config.correspondence_gate_px.max(relative)
    }

    /// The matched detection of every model point under `a`.
    pub fn features(&self, a: &Assignment) -> Vec<Option<[f64; 2]>> {
        a.columns
            .iter()
            .map(|c| c.map(|j| self.detections[j]))
            .collect()
    }

    /// PnP of the pairs of `a`, started at `c_t_o`.
    pub fn fit_pose(&self, c_t_o: &Isometry3<f64>, a: &Assignment) -> Option<Isometry3<f64>> {
        let features = self.features(a);
        refine(c_t_o, self.points, &features, self.camera, &PNP).map(|s| s.c_t_o)
    }

    /// The assignment at `c_t_o` under its final gate.
    pub fn candidate_at(&self, c_t_o: Isometry3<f64>) -> Option<Candidate> {
        let projected = self.projected(&c_t_o);
        let gate_px = self.final_gate_px(&projected);
        let assignment = assign(&projected, self.detections, gate_px, &[])?;
        Some(Candidate {
            assignment,
            c_t_o,
            gate_px,
        })
    }

    /// Assign and fit from `start` until the assignment settles under the
    /// final gate; `None` when a fit puts a matched point behind the camera.
    /// A start that never matches enough points to fit a pose gives its
    /// best assignment at the start pose.
    pub fn settle(&self, start: Isometry3<f64>) -> Option<Candidate> {
        let mut c_t_o = start;
        let mut gate_px = f64::INFINITY;
        let mut fitted_to: Option<Vec<Option<usize>>> = None;
        for _ in 0..MAX_ROUNDS {
            let projected = self.projected(&c_t_o);
            let final_gate_px = self.final_gate_px(&projected);
            gate_px = gate_px.min(spread(&shown(&projected))).max(final_gate_px);
            let a = assign(&projected, self.detections, gate_px, &[])?;
            let settled = gate_px <= final_gate_px && fitted_to.as_ref() == Some(&a.columns);
            if settled {
                return Some(Candidate {
                    assignment: a,
                    c_t_o,
                    gate_px,
                });
            }
            if a.matched() < MIN_PAIRS_TO_FIT {
                break;
            }
            c_t_o = self.fit_pose(&c_t_o, &a)?;
            fitted_to = Some(a.columns);
            gate_px *= 0.5;
        }
        self.candidate_at(c_t_o)
    }
}

/// The projections of [`Problem::projected`] that exist.
pub(crate) fn shown(projected: &[[f64; 2]]) -> Vec<[f64; 2]> {
    projected
        .iter()
        .copied()
        .filter(|p| p[0].is_finite())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::geometry::{rx, rz, txyz};

    #[test]
    fn a_start_tilted_23_deg_turned_6_deg_and_2_cm_off_in_depth_settles_on_the_truth() {
        let camera = CameraIntrinsics::thesis_xc_hr70();
        let points: Vec<Point3<f64>> = common::thesis::CONROD_POINTS_M
            .iter()
            .map(|p| Point3::from(*p))
            .collect();
        let truth = txyz(0.01, -0.02, 0.42) * rz(2.0) * rx(std::f64::consts::PI);
        let mut detections: Vec<[f64; 2]> = points
            .iter()
            .map(|p| camera.project(&(truth * p)).expect("in front"))
            .collect();
        detections.reverse();
        let config = TrackerConfig::default();
        let problem = Problem {
            camera: &camera,
            points: &points,
            detections: &detections,
            config: &config,
        };
        let start = txyz(0.0, 0.0, 0.02) * truth * rz(0.1) * rx(0.4);
        let c = problem.settle(start).expect("settled");
        let want: Vec<Option<usize>> = (0..10).rev().map(Some).collect();
        assert_eq!(c.assignment.columns, want);
        assert!(c.assignment.matched_px2 < 1e-12, "{c:?}");
    }
}

//! Path shortcutting, the usual roadmap post-processing: a roadmap path
//! zig-zags between random vertices; any two waypoints joined by a segment
//! the same certificates pass (DCC, and the DVC when the plan keeps the
//! object in view) may replace the waypoints between them. Greedy from the
//! start, farthest reachable waypoint first; the result is never longer in
//! the metric (triangle inequality) and every segment is still certified.

use common::msg::Joints;

use super::query::VisibilityRequirement;
use super::sweep::SegmentCertifier;

/// Halvings allowed when certifying a shortcut (as for start and goal links:
/// the ends may lie near obstacles).
const SHORTCUT_BISECTION_DEPTH: u32 = super::MAX_EDGE_BISECTION_DEPTH;

/// `waypoints` with every certifiable shortcut taken; the indices of the
/// kept waypoints in the input.
pub(crate) fn shortcut(
    waypoints: &[Joints],
    certifier: &SegmentCertifier,
    visibility: &VisibilityRequirement<'_>,
) -> Vec<usize> {
    let n = waypoints.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let passes = |a: &Joints, b: &Joints| {
        let (sa, sb) = (certifier.sample(a), certifier.sample(b));
        let free = certifier
            .certify_samples_to_depth(&sa, &sb, SHORTCUT_BISECTION_DEPTH)
            .certified;
        free && match visibility {
            VisibilityRequirement::Ignore => true,
            VisibilityRequirement::KeepInView(dvc) => {
                dvc.certify_segment(a, b).is_ok_and(|r| r.is_certified())
            }
        }
    };
    let mut kept = vec![0];
    let mut i = 0;
    while i < n - 1 {
        // The next waypoint always passes: it is the path's own segment.
        let j = (i + 2..n)
            .rev()
            .find(|&j| passes(&waypoints[i], &waypoints[j]))
            .unwrap_or(i + 1);
        kept.push(j);
        i = j;
    }
    kept
}

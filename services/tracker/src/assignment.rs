//! Optimal assignment of model points (rows) to detections (columns) by
//! Kuhn-Munkres (pathfinding's `kuhn_munkres`, which maximises an integer
//! weight: the weights are negated, scaled squared distances).
//!
//! Every row also has a private "unmatched" column at the gate cost, so a
//! model point that is not in the image (or farther than the gate from every
//! detection) stays unmatched instead of stealing a spurious blob, and the
//! matrix always has at least as many columns as rows.

use pathfinding::prelude::{Matrix, kuhn_munkres};

/// Integer cost units per px^2: squared distances are rounded to 1/64 px^2,
/// far below the centroid noise, while 32 rows of the largest capped cost
/// stay far inside i64.
pub const COST_UNITS_PER_PX2: f64 = 64.0;

/// Squared distances are capped here, px^2 (beyond any gate, and it bounds
/// the integer sum).
const MAX_COST_PX2: f64 = 1.0e7;

/// Weight of a forbidden pairing: more negative than any sum of real costs
/// (32 * 1e7 * 64 ~ 2e10), small enough not to overflow a 32-row sum.
const FORBIDDEN: i64 = -(1 << 50);

/// One assignment: per row, the matched column or `None`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Assignment {
    pub columns: Vec<Option<usize>>,
    /// Sum of squared distances of the matched rows, px^2.
    pub matched_px2: f64,
    /// Gate^2 per unmatched row, px^2.
    pub unmatched_px2: f64,
}

impl Assignment {
    pub fn cost_px2(&self) -> f64 {
        self.matched_px2 + self.unmatched_px2
    }

    pub fn matched(&self) -> usize {
        self.columns.iter().flatten().count()
    }
}

fn units(d2_px2: f64) -> i64 {
    -(d2_px2.min(MAX_COST_PX2) * COST_UNITS_PER_PX2).round() as i64
}

fn d2(a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    if d.is_finite() { d } else { MAX_COST_PX2 }
}

/// The cheapest assignment of `rows` to `cols`; each `forbid` entry =
/// (row, a column, `None` = its unmatched column) excludes one pairing.
/// `None` only when the exclusions leave a row nothing.
pub(crate) fn assign(
    rows: &[[f64; 2]],
    cols: &[[f64; 2]],
    gate_px: f64,
    forbid: &[(usize, Option<usize>)],
) -> Option<Assignment> {
    let (m, n) = (rows.len(), cols.len());
    if m == 0 {
        return Some(Assignment {
            columns: Vec::new(),
            matched_px2: 0.0,
            unmatched_px2: 0.0,
        });
    }
    let gate2 = gate_px * gate_px;
    let weights = Matrix::from_fn(m, n + m, |(i, j)| {
        let forbidden = forbid
            .iter()
            .any(|&(row, col)| row == i && col.map_or(j == n + i, |c| c == j));
        if forbidden {
            FORBIDDEN
        } else if j < n {
            units(d2(rows[i], cols[j]))
        } else if j == n + i {
            units(gate2)
        } else {
            FORBIDDEN
        }
    });
    let (total, picks) = kuhn_munkres(&weights);
    if total <= FORBIDDEN / 2 {
        return None;
    }
    let columns: Vec<Option<usize>> = picks.iter().map(|&j| (j < n).then_some(j)).collect();
    let matched_px2 = columns
        .iter()
        .enumerate()
        .filter_map(|(i, c)| c.map(|j| d2(rows[i], cols[j])))
        .sum();
    let unmatched = columns.iter().filter(|c| c.is_none()).count();
    Some(Assignment {
        columns,
        matched_px2,
        unmatched_px2: unmatched as f64 * gate2,
    })
}

/// The cheapest assignment in which some row takes a detection other than
/// its one in `best` (Murty's first partition, per row: forbid its column
/// and its unmatched column). Merely leaving a point unmatched is not a
/// rival reading of the image, so it does not count.
pub(crate) fn second_best(
    rows: &[[f64; 2]],
    cols: &[[f64; 2]],
    gate_px: f64,
    best: &Assignment,
) -> Option<Assignment> {
    best.columns
        .iter()
        .enumerate()
        .filter_map(|(i, &c)| {
            let forbid = [(i, c), (i, None)];
            assign(
                rows,
                cols,
                gate_px,
                &forbid[..if c.is_some() { 2 } else { 1 }],
            )
        })
        .min_by(|a, b| a.cost_px2().total_cmp(&b.cost_px2()))
}

/// `other` gives some row a detection that `best` does not give it.
pub(crate) fn rival(best: &Assignment, other: &Assignment) -> bool {
    other
        .columns
        .iter()
        .zip(&best.columns)
        .any(|(o, b)| o.is_some() && o != b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_far_from_every_detection_stay_unmatched() {
        let rows = [[0.0, 0.0], [100.0, 0.0], [500.0, 500.0]];
        let cols = [[101.0, 0.0], [1.0, 1.0], [300.0, 0.0]];
        let a = assign(&rows, &cols, 20.0, &[]).expect("assignment");
        assert_eq!(a.columns, vec![Some(1), Some(0), None]);
        assert!((a.matched_px2 - 3.0).abs() < 1e-9);
        assert_eq!(a.unmatched_px2, 400.0);
    }

    #[test]
    fn the_second_best_differs_by_the_cheapest_change() {
        let rows = [[0.0, 0.0], [10.0, 0.0]];
        let cols = [[0.0, 0.0], [10.0, 0.0], [0.0, 3.0]];
        let best = assign(&rows, &cols, 20.0, &[]).expect("best");
        assert_eq!(best.columns, vec![Some(0), Some(1)]);
        let second = second_best(&rows, &cols, 20.0, &best).expect("second");
        assert_eq!(second.columns, vec![Some(2), Some(1)]);
        assert!((second.cost_px2() - 9.0).abs() < 1e-9);
    }

    #[test]
    fn dropping_a_point_is_not_a_rival() {
        // Row 1 is 15 px from its detection, gate 20: unmatching it is cheap
        // but says nothing about identity; the rival takes the far blob.
        let rows = [[0.0, 0.0], [100.0, 0.0]];
        let cols = [[0.0, 0.0], [115.0, 0.0], [100.0, 60.0]];
        let best = assign(&rows, &cols, 20.0, &[]).expect("best");
        assert_eq!(best.columns, vec![Some(0), Some(1)]);
        let second = second_best(&rows, &cols, 20.0, &best).expect("second");
        assert!(rival(&best, &second), "{second:?}");
        assert!(second.cost_px2() > 400.0, "{second:?}");
    }

    #[test]
    fn no_rows_and_no_columns_are_fine() {
        assert_eq!(
            assign(&[], &[[1.0, 1.0]], 5.0, &[]).map(|a| a.matched()),
            Some(0)
        );
        let a = assign(&[[0.0, 0.0]], &[], 5.0, &[]).expect("unmatched");
        assert_eq!(a.columns, vec![None]);
        assert!(assign(&[[0.0, 0.0]], &[], 5.0, &[(0, None)]).is_none());
    }
}

//! Eq. 5.13 and the per-joint axis-distance bounds rho_j behind its sweep
//! (steps 3-4 of the proof in the `dvc` module doc).

use common::msg::{JOINTS, Joints};

/// Eq. 5.13 for one point and plane: s_a > 0, s_b > 0 and
/// sweep < s_a + s_b (distances already reduced by the tolerance). Written
/// so that NaN fails.
pub fn segment_passes(sweep_m: f64, sa_m: f64, sb_m: f64) -> bool {
    sa_m > 0.0 && sb_m > 0.0 && sweep_m < sa_m + sb_m
}

/// rho_j of step 3 of the module doc: bounds on the distance from a base
/// point to joint axis j over a segment, from the distances `da_m`, `db_m`
/// at its ends and the joint steps `dq_abs_rad` = |qb - qa|. Returns the
/// radii and the sweep sum_j rho_j |dq_j| (step 4). NaN in, NaN sweep out.
pub fn axis_distance_bounds_m(dq_abs_rad: &Joints, da_m: &Joints, db_m: &Joints) -> (Joints, f64) {
    let mut rho = [0.0; JOINTS];
    // S_j: how far p can move relative to the frame of axis j.
    let mut upstream_m = 0.0;
    for (j, rho_j) in rho.iter_mut().enumerate() {
        let mean = 0.5 * (da_m[j] + db_m[j] + upstream_m);
        *rho_j = min_nan(min_nan(da_m[j], db_m[j]) + upstream_m, mean);
        upstream_m += dq_abs_rad[j] * *rho_j;
    }
    (rho, upstream_m)
}

/// min that keeps NaN (f64::min drops it, which would hide a bad distance).
fn min_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

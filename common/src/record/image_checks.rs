//! The image side of the run summary: TRUE projections leaving the image,
//! tracker losses, and the feature error against the taught reference.

use std::collections::BTreeSet;

use nalgebra::Point3;

use super::reader::Record;
use crate::camera::CameraIntrinsics;
use crate::msg::{Features, MAX_FEATURES};
use crate::reference::ReferenceFeatures;

/// Counts, per object point, the times its TRUE projection (`sim/truth`
/// camera and object poses through `camera`) left the image.
pub fn fov_exits(record: &Record, camera: &CameraIntrinsics, points_m: &[[f64; 3]]) -> u64 {
    let mut inside_before: Vec<Option<bool>> = vec![None; points_m.len()];
    let mut exits = 0;
    for (_, truth) in record.sim_truth() {
        let c_t_o = truth.b_t_c.to_isometry().inverse() * truth.b_t_o.to_isometry();
        for (p, before) in points_m.iter().zip(inside_before.iter_mut()) {
            let p_c = c_t_o * Point3::from(*p);
            let inside = camera
                .project(&p_c)
                .is_some_and(|uv| camera.visible(uv, 0.0));
            if *before == Some(true) && !inside {
                exits += 1;
            }
            *before = Some(inside);
        }
    }
    exits
}

fn valid_indices(f: &Features) -> BTreeSet<u32> {
    f.items
        .iter()
        .take((f.count as usize).min(MAX_FEATURES))
        .filter(|i| i.valid != 0)
        .map(|i| i.model_index)
        .collect()
}

/// Valid-to-invalid transitions per model point (a point missing from a
/// message counts as invalid).
pub fn features_lost(record: &Record) -> u64 {
    let mut valid_before = BTreeSet::new();
    let mut lost = 0;
    for (_, f) in record.features() {
        let valid = valid_indices(f);
        lost += valid_before.difference(&valid).count() as u64;
        valid_before = valid;
    }
    lost
}

/// RMS of |p - p_d| over the valid features that have a reference, px.
pub fn rms_against_reference(f: &Features, reference: &ReferenceFeatures) -> Option<f64> {
    let mut sum_px2 = 0.0;
    let mut n = 0usize;
    for item in f
        .items
        .iter()
        .take((f.count as usize).min(MAX_FEATURES))
        .filter(|i| i.valid != 0)
    {
        if let Some(r) = reference
            .features
            .iter()
            .find(|r| r.model_index == item.model_index)
        {
            sum_px2 += (item.u_px - r.u_px).powi(2) + (item.v_px - r.v_px).powi(2);
            n += 1;
        }
    }
    (n > 0).then(|| (sum_px2 / n as f64).sqrt())
}

//! Reading a [`Features`] message by object-model point.

use super::{Features, MAX_FEATURES};

impl Features {
    /// The measured (u, v) of every model point 0..`model_points`, px; `None`
    /// where the point is not tracked (invalid, absent or out of range).
    pub fn measured_px(&self, model_points: usize) -> Vec<Option<[f64; 2]>> {
        let mut px = vec![None; model_points];
        for item in self
            .items
            .iter()
            .take((self.count as usize).min(MAX_FEATURES))
        {
            let index = item.model_index as usize;
            if item.valid != 0
                && index < model_points
                && item.u_px.is_finite()
                && item.v_px.is_finite()
            {
                px[index] = Some([item.u_px, item.v_px]);
            }
        }
        px
    }
}

#[cfg(test)]
mod tests {
    use super::super::Feature;
    use super::*;

    #[test]
    fn measured_px_orders_by_model_index_and_skips_invalid_items() {
        let mut f = Features::default();
        f.items[0] = Feature {
            model_index: 2,
            valid: 1,
            u_px: 10.0,
            v_px: 20.0,
        };
        f.items[1] = Feature {
            model_index: 0,
            valid: 0,
            u_px: 1.0,
            v_px: 2.0,
        };
        f.items[2] = Feature {
            model_index: 7,
            valid: 1,
            u_px: 1.0,
            v_px: 2.0,
        };
        f.items[3] = Feature {
            model_index: 1,
            valid: 1,
            u_px: f64::NAN,
            v_px: 2.0,
        };
        f.items[4] = Feature {
            model_index: 0,
            valid: 1,
            u_px: 5.0,
            v_px: 6.0,
        };
        f.count = 4;
        assert_eq!(f.measured_px(3), vec![None, None, Some([10.0, 20.0])]);
        f.count = 5;
        assert_eq!(
            f.measured_px(3),
            vec![Some([5.0, 6.0]), None, Some([10.0, 20.0])]
        );
    }
}

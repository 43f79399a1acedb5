//! The prediction horizon as an affine map of the decision variables
//! (eq. 6.12 with joint positions as inputs, docs/DESIGN.md §9 (controllers)).
//!
//! Decision variables x = (q(1|k), .., q(Nc|k)); q(0|k) = q_k (eq. 6.33).
//! Past Nc the last joint velocity is held:
//! q(i|k) = q(Nc|k) + (i - Nc) (q(Nc|k) - q(Nc-1|k)) for i > Nc.
//! With y_0 = q_k and y_j = x_j, every predicted position and velocity is
//! sum_j c_ij y_j, the same scalar per joint, so d q(i|k)/d x_j = c_ij I.

use common::robot::JointVector;
use nalgebra::DMatrix;

/// Horizon lengths Np >= Nc >= 1, the time step and the coefficient tables.
#[derive(Debug, Clone)]
pub struct Horizon {
    np: usize,
    nc: usize,
    dt_s: f64,
    /// q(i|k) = sum_j position_coef[(i-1, j)] y_j, i = 1..Np, j = 0..Nc.
    position_coef: DMatrix<f64>,
    /// qdot(i|k) = sum_j velocity_coef[(i, j)] y_j, i = 0..Np-1 (rad/s):
    /// qdot(i|k) = (q(i+1|k) - q(i|k)) / dt (eq. 6.12).
    velocity_coef: DMatrix<f64>,
}

impl Horizon {
    /// `None` unless 1 <= nc <= np and dt_s > 0.
    pub fn new(np: usize, nc: usize, dt_s: f64) -> Option<Self> {
        if nc == 0 || nc > np || !(dt_s.is_finite() && dt_s > 0.0) {
            return None;
        }
        let mut position_coef = DMatrix::zeros(np, nc + 1);
        for i in 1..=np {
            if i <= nc {
                position_coef[(i - 1, i)] = 1.0;
            } else {
                let m = (i - nc) as f64;
                position_coef[(i - 1, nc)] += 1.0 + m;
                position_coef[(i - 1, nc - 1)] -= m;
            }
        }
        let mut velocity_coef = DMatrix::zeros(np, nc + 1);
        for i in 0..np {
            for j in 0..=nc {
                let next = position_coef[(i, j)];
                let here = if i == 0 {
                    f64::from(u8::from(j == 0))
                } else {
                    position_coef[(i - 1, j)]
                };
                velocity_coef[(i, j)] = (next - here) / dt_s;
            }
        }
        Some(Horizon {
            np,
            nc,
            dt_s,
            position_coef,
            velocity_coef,
        })
    }

    /// Prediction horizon Np.
    pub fn np(&self) -> usize {
        self.np
    }

    /// Control horizon Nc (number of decision joint vectors).
    pub fn nc(&self) -> usize {
        self.nc
    }

    /// Time step delta_t, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// d q(i|k) / d x_j as a scalar times I (i = 1..Np, j = 1..Nc).
    pub fn position_coef(&self, i: usize, j: usize) -> f64 {
        self.position_coef[(i - 1, j)]
    }

    /// d qdot(i|k) / d x_j as a scalar times I, 1/s (i = 0..Np-1, j = 1..Nc).
    pub fn velocity_coef(&self, i: usize, j: usize) -> f64 {
        self.velocity_coef[(i, j)]
    }

    /// Predicted positions q(1|k)..q(Np|k).
    pub fn positions(&self, q_k: &JointVector, x: &[JointVector]) -> Vec<JointVector> {
        (0..self.np)
            .map(|r| combine(&self.position_coef, r, q_k, x))
            .collect()
    }

    /// Predicted velocities qdot(0|k)..qdot(Np-1|k), rad/s.
    pub fn velocities(&self, q_k: &JointVector, x: &[JointVector]) -> Vec<JointVector> {
        (0..self.np)
            .map(|r| combine(&self.velocity_coef, r, q_k, x))
            .collect()
    }

    /// Number of distinct velocities qdot(0|k)..qdot(Nc-1|k); the rest repeat
    /// the last one, so limiting these limits all.
    pub fn distinct_velocities(&self) -> usize {
        self.nc
    }

    /// The decision variables shifted by one step for a warm start:
    /// (q(2|k-1), .., q(Nc+1|k-1)).
    pub fn shifted(&self, q_prev_k: &JointVector, x_prev: &[JointVector]) -> Vec<JointVector> {
        let q = self.positions(q_prev_k, x_prev);
        (1..=self.nc).map(|i| q[i.min(self.np - 1)]).collect()
    }
}

fn combine(coef: &DMatrix<f64>, row: usize, q_k: &JointVector, x: &[JointVector]) -> JointVector {
    let mut out = q_k.map(|v| v * coef[(row, 0)]);
    for (j, xj) in x.iter().enumerate() {
        let c = coef[(row, j + 1)];
        if c != 0.0 {
            for (o, v) in out.iter_mut().zip(xj) {
                *o += c * v;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_last_velocity_past_nc() {
        let h = Horizon::new(5, 2, 0.1).expect("valid");
        let q_k = [0.0; 6];
        let x = [[0.1; 6], [0.3; 6]];
        let q = h.positions(&q_k, &x);
        let want = [0.1, 0.3, 0.5, 0.7, 0.9];
        for (qi, w) in q.iter().zip(want) {
            assert!((qi[0] - w).abs() < 1e-12, "{qi:?} vs {w}");
        }
        let v = h.velocities(&q_k, &x);
        let want = [1.0, 2.0, 2.0, 2.0, 2.0];
        for (vi, w) in v.iter().zip(want) {
            assert!((vi[3] - w).abs() < 1e-9, "{vi:?} vs {w}");
        }
        assert!(Horizon::new(3, 4, 0.1).is_none());
        assert!(Horizon::new(3, 1, 0.0).is_none());
    }
}

//! Numbers printed in the thesis that tests and benchmarks share (scenario
//! files carry their own copies for the running system).

/// Conrod feature points in the object frame, m (thesis Table 6.4).
pub const CONROD_POINTS_M: [[f64; 3]; 10] = [
    [0.076, 0.031, 0.0],
    [0.064, 0.031, -0.003],
    [0.058, 0.015, 0.0],
    [0.054, 0.0, 0.0],
    [0.058, -0.015, 0.0],
    [0.064, -0.031, -0.003],
    [0.076, -0.031, 0.0],
    [0.037, 0.0, -0.008],
    [0.019, 0.0, -0.008],
    [0.0, 0.0, -0.008],
];

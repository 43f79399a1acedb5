//! The time-optimal bound of a run: the least time in which the arm could
//! have made its measured move at the limits in force (per joint a
//! rest-to-rest trapezoid at the velocity and acceleration limits; the slowest
//! joint sets the bound). A controller's convergence time is judged against
//! it: `convergence_ratio = time_to_converge_s / (bound + convergence_hold_s)`.

use crate::msg::{JOINTS, Joints};

/// Least time to move `distance_rad` from rest to rest with |qd| <= `v` and
/// |qdd| <= `a`, s: a trapezoid, or a triangle when the move is too short to
/// reach `v`. Infinite for a non-positive or non-finite limit with a move to
/// make; 0 for no move.
pub fn trapezoid_time_s(distance_rad: f64, v_max_rad_s: f64, a_max_rad_s2: f64) -> f64 {
    let d = distance_rad.abs();
    if d == 0.0 {
        return 0.0;
    }
    let usable = |x: f64| x.is_finite() && x > 0.0;
    if !(usable(v_max_rad_s) && usable(a_max_rad_s2) && d.is_finite()) {
        return f64::INFINITY;
    }
    // Accelerating to v and back covers v^2 / a.
    if d >= v_max_rad_s * v_max_rad_s / a_max_rad_s2 {
        d / v_max_rad_s + v_max_rad_s / a_max_rad_s2
    } else {
        2.0 * (d / a_max_rad_s2).sqrt()
    }
}

/// The slowest joint's [`trapezoid_time_s`] for the move `start` -> `end`.
pub fn time_optimal_bound_s(
    start_rad: &Joints,
    end_rad: &Joints,
    qd_max_rad_s: &Joints,
    qdd_max_rad_s2: &Joints,
) -> f64 {
    (0..JOINTS)
        .map(|j| {
            trapezoid_time_s(
                end_rad[j] - start_rad[j],
                qd_max_rad_s[j],
                qdd_max_rad_s2[j],
            )
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_and_triangle_on_hand_values() {
        // 0.64 rad at 0.1495 rad/s and 1 rad/s^2: cruise 4.2809 s + 0.1495 s.
        let t = trapezoid_time_s(0.64, 0.1495, 1.0);
        assert!((t - (0.64 / 0.1495 + 0.1495)).abs() < 1e-12, "{t}");
        // 0.01 rad at 1 rad/s, 1 rad/s^2: never reaches v, 2 sqrt(0.01) = 0.2 s.
        assert!((trapezoid_time_s(-0.01, 1.0, 1.0) - 0.2).abs() < 1e-12);
        // Exactly reaching v: both formulas agree (1 rad at 1 rad/s, 1 rad/s^2: 2 s).
        assert!((trapezoid_time_s(1.0, 1.0, 1.0) - 2.0).abs() < 1e-12);
        assert_eq!(trapezoid_time_s(0.0, 0.0, 0.0), 0.0);
        assert_eq!(trapezoid_time_s(0.1, 0.0, 1.0), f64::INFINITY);
    }

    #[test]
    fn the_slowest_joint_sets_the_bound() {
        let start = [0.0; JOINTS];
        let end = [0.1, -0.64, 0.2, 0.0, 0.3, 0.05];
        let v = [0.1495; JOINTS];
        let a = [1.0; JOINTS];
        let t = time_optimal_bound_s(&start, &end, &v, &a);
        assert!((t - trapezoid_time_s(0.64, 0.1495, 1.0)).abs() < 1e-12);
    }
}

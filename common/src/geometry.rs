//! Rigid-body geometry in thesis notation: transform builders, rotation specs
//! ("Rz(90) Rx(-12.5)"), z-y-x Euler angles, theta-r axis-angle and twists.
//!
//! Conventions: `a_t_b` is the pose of frame b in frame a (the thesis's aTb),
//! so `a_t_b * b_p = a_p`; composition in current frames is right
//! multiplication. Twists are `[v; omega]` (linear first).

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Rotation3, Translation3, Unit, UnitQuaternion, Vector3, Vector6,
};
use thiserror::Error;

/// Below this |cos(alpha)| the z-y-x angles are at gimbal lock (alpha = ±pi/2).
const GIMBAL_LOCK_EPS: f64 = 1e-12;
/// Below this |sin(theta/2)| the axis-angle log uses its Taylor series.
const SMALL_ANGLE_EPS: f64 = 1e-8;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeometryError {
    #[error(
        "rotation {index} `{token}` in `{spec}`: {problem}; expected R<axis>(<degrees>) with axis x, y or z, e.g. `Rz(90)`"
    )]
    BadRotation {
        spec: String,
        /// 1-based position of the rotation in the spec.
        index: usize,
        token: String,
        problem: String,
    },
    #[error("translation component {axis} is {value}: expected a finite number of metres")]
    NonFiniteTranslation { axis: char, value: f64 },
}

/// Pure translation Txyz(x, y, z), metres.
pub fn txyz(x_m: f64, y_m: f64, z_m: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x_m, y_m, z_m), UnitQuaternion::identity())
}

/// Pure rotation Rx(angle) about the current x axis.
pub fn rx(angle_rad: f64) -> Isometry3<f64> {
    rotation_about(Vector3::x_axis(), angle_rad)
}

/// Pure rotation Ry(angle) about the current y axis.
pub fn ry(angle_rad: f64) -> Isometry3<f64> {
    rotation_about(Vector3::y_axis(), angle_rad)
}

/// Pure rotation Rz(angle) about the current z axis.
pub fn rz(angle_rad: f64) -> Isometry3<f64> {
    rotation_about(Vector3::z_axis(), angle_rad)
}

fn rotation_about(axis: Unit<Vector3<f64>>, angle_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&axis, angle_rad),
    )
}

/// Parses a thesis rotation sequence in degrees, e.g. `"Rz(90) Rx(-12.5)"`,
/// composed about current axes left to right (R = R1 R2 ...). Axis letters are
/// case-insensitive, rotations may be separated by whitespace or not, and an
/// empty spec is the identity.
pub fn parse_rotations(spec: &str) -> Result<UnitQuaternion<f64>, GeometryError> {
    let mut rotation = UnitQuaternion::identity();
    let mut rest = spec.trim_start();
    let mut index = 0;
    while !rest.is_empty() {
        index += 1;
        // A token runs to its closing parenthesis, so "Rz(90)Rx(5)" and
        // "Rz( 90 )" both work; without one it runs to the next whitespace.
        let end = rest
            .find(')')
            .map(|i| i + 1)
            .or_else(|| rest.find(char::is_whitespace))
            .unwrap_or(rest.len());
        let token = &rest[..end];
        let bad = |problem: String| GeometryError::BadRotation {
            spec: spec.to_string(),
            index,
            token: token.to_string(),
            problem,
        };
        let (axis, angle_deg) = parse_rotation_token(token).map_err(bad)?;
        rotation *= UnitQuaternion::from_axis_angle(&axis, angle_deg.to_radians());
        rest = rest[end..].trim_start();
    }
    Ok(rotation)
}

fn parse_rotation_token(token: &str) -> Result<(Unit<Vector3<f64>>, f64), String> {
    let mut chars = token.chars();
    match chars.next() {
        Some('R' | 'r') => {}
        other => return Err(format!("starts with {other:?} instead of `R`")),
    }
    let axis = match chars.next() {
        Some('x' | 'X') => Vector3::x_axis(),
        Some('y' | 'Y') => Vector3::y_axis(),
        Some('z' | 'Z') => Vector3::z_axis(),
        other => return Err(format!("axis {other:?} is not x, y or z")),
    };
    let args = chars.as_str().trim();
    let inner = args
        .strip_prefix('(')
        .and_then(|a| a.strip_suffix(')'))
        .ok_or_else(|| format!("angle `{args}` is not enclosed in parentheses"))?
        .trim();
    let angle_deg: f64 = inner
        .parse()
        .map_err(|_| format!("angle `{inner}` is not a number of degrees"))?;
    if !angle_deg.is_finite() {
        return Err(format!("angle `{inner}` is not finite"));
    }
    Ok((axis, angle_deg))
}

/// Pose T = Txyz(p) R1 R2 ... (docs/DESIGN.md §5 (frames), "Scenario notation"): `xyz_m` is the
/// origin in the parent frame, `rotations` as in [`parse_rotations`].
pub fn pose_from_spec(xyz_m: [f64; 3], rotations: &str) -> Result<Isometry3<f64>, GeometryError> {
    for (axis, value) in ['x', 'y', 'z'].into_iter().zip(xyz_m) {
        if !value.is_finite() {
            return Err(GeometryError::NonFiniteTranslation { axis, value });
        }
    }
    let rotation = parse_rotations(rotations)?;
    Ok(Isometry3::from_parts(Translation3::from(xyz_m), rotation))
}

/// z-y-x Euler angles [phi, alpha, psi] with R = Rz(phi) Ry(alpha) Rx(psi),
/// alpha in [-pi/2, pi/2]. At gimbal lock psi = 0 and phi carries the whole
/// rotation about the (then collinear) z and x axes.
pub fn zyx_from_rotation(rotation: impl Into<Rotation3<f64>>) -> [f64; 3] {
    let rotation: Rotation3<f64> = rotation.into();
    let r = rotation.matrix();
    let cos_alpha = r[(0, 0)].hypot(r[(1, 0)]);
    if cos_alpha < GIMBAL_LOCK_EPS {
        // R = Rz(phi) Ry(±pi/2): its second column is (-sin phi, cos phi, 0).
        let phi = (-r[(0, 1)]).atan2(r[(1, 1)]);
        let (s, c) = phi.sin_cos();
        let alpha = (-r[(2, 0)]).atan2(c * r[(0, 0)] + s * r[(1, 0)]);
        return [phi, alpha, 0.0];
    }
    let phi = r[(1, 0)].atan2(r[(0, 0)]);
    // Solving alpha and psi from Rz(phi)^T R keeps R = Rz Ry Rx exact to
    // rounding even near lock, where phi alone is poorly conditioned.
    let (s, c) = phi.sin_cos();
    let alpha = (-r[(2, 0)]).atan2(c * r[(0, 0)] + s * r[(1, 0)]);
    let psi = (s * r[(0, 2)] - c * r[(1, 2)]).atan2(c * r[(1, 1)] - s * r[(0, 1)]);
    [phi, alpha, psi]
}

/// R = Rz(phi) Ry(alpha) Rx(psi) from [phi, alpha, psi] (docs/DESIGN.md §5 (frames)).
pub fn rotation_from_zyx(angles_rad: [f64; 3]) -> UnitQuaternion<f64> {
    let [phi, alpha, psi] = angles_rad;
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), alpha)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), psi)
}

/// E with omega = E d[phi, alpha, psi]/dt, omega expressed in the parent frame
/// of R = Rz(phi) Ry(alpha) Rx(psi). Singular at alpha = ±pi/2.
pub fn zyx_rate_matrix(angles_rad: [f64; 3]) -> Matrix3<f64> {
    let [phi, alpha, _] = angles_rad;
    let (sp, cp) = phi.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    // Columns: z, Rz(phi) y, Rz(phi) Ry(alpha) x.
    Matrix3::new(0.0, -sp, cp * ca, 0.0, cp, sp * ca, 1.0, 0.0, -sa)
}

/// theta r (axis times angle, theta in [0, pi]) of a rotation: the log map.
/// Uses the quaternion so it stays accurate near 0 and near pi.
pub fn theta_r_from_rotation(rotation: impl Into<UnitQuaternion<f64>>) -> Vector3<f64> {
    let q: UnitQuaternion<f64> = rotation.into();
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let sin_half = v.norm();
    if sin_half < SMALL_ANGLE_EPS {
        // theta / sin(theta/2) = 2 / w (1 + O(sin^2)), with w ~ 1 here.
        return v * (2.0 / w);
    }
    v * (2.0 * sin_half.atan2(w) / sin_half)
}

/// Rotation from theta r (the exponential map).
pub fn rotation_from_theta_r(theta_r: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*theta_r)
}

/// Skew-symmetric [w]x with [w]x p = w x p.
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// Adjoint of `a_t_b`: maps a twist [v; omega] expressed in frame b, with v the
/// velocity of the body point at b's origin, to the same rigid motion expressed
/// in frame a with v the velocity of the body point at a's origin:
/// omega_a = R omega_b, v_a = R v_b + p x (R omega_b), for a_t_b = (R, p).
pub fn twist_transform(a_t_b: &Isometry3<f64>) -> Matrix6<f64> {
    let r = a_t_b.rotation.to_rotation_matrix().into_inner();
    let p = a_t_b.translation.vector;
    let mut ad = Matrix6::zeros();
    ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    ad.fixed_view_mut::<3, 3>(0, 3).copy_from(&(skew(&p) * r));
    ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    ad
}

/// blockdiag(R, R): re-expresses a twist in rotated coordinates while keeping
/// its reference point (unlike [`twist_transform`]).
pub fn twist_rotation(a_r_b: &UnitQuaternion<f64>) -> Matrix6<f64> {
    let r = a_r_b.to_rotation_matrix().into_inner();
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    m
}

/// Splits a twist into (v, omega).
pub fn twist_parts(twist: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (
        twist.fixed_rows::<3>(0).into_owned(),
        twist.fixed_rows::<3>(3).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::{FRAC_PI_2, PI};

    fn rotation_angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
        theta_r_from_rotation(a.inverse() * b).norm()
    }

    #[test]
    fn builders_compose_in_current_frames() {
        // Txyz(1,0,0) Rz(90) then a point on the new x axis lands on base +y.
        let t = txyz(1.0, 0.0, 0.0) * rz(FRAC_PI_2) * rx(0.3) * ry(-0.2);
        let p = t * nalgebra::Point3::new(0.0, 0.0, 0.0);
        assert!((p.coords - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        let x_new = (txyz(1.0, 0.0, 0.0) * rz(FRAC_PI_2)) * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!((x_new.coords - Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn parse_rotations_matches_builders_and_rejects_bad_tokens() {
        let parsed = parse_rotations("Rz(90) rX( -12.5 )Ry(3)").expect("valid spec");
        let built = (rz(FRAC_PI_2) * rx((-12.5f64).to_radians()) * ry(3f64.to_radians())).rotation;
        assert!(rotation_angle_between(&parsed, &built) < 1e-14);
        assert_eq!(parse_rotations("  ").ok(), Some(UnitQuaternion::identity()));
        for (spec, bad_token) in [
            ("Rz(90) Rw(3)", "Rw(3)"),
            ("Rz(90) Qx(3)", "Qx(3)"),
            ("Rz(ninety)", "Rz(ninety)"),
            ("Rz 90", "Rz"),
            ("Rz(90", "Rz(90"),
            ("Rz(inf)", "Rz(inf)"),
        ] {
            match parse_rotations(spec) {
                Err(GeometryError::BadRotation { token, .. }) => assert_eq!(token, bad_token),
                other => panic!("{spec}: expected BadRotation, got {other:?}"),
            }
        }
        let pose = pose_from_spec([0.0, -0.085, 0.07], "Rz(90) Rx(-12.5)").expect("valid");
        assert!((pose.translation.vector - Vector3::new(0.0, -0.085, 0.07)).norm() < 1e-15);
        assert!(pose_from_spec([f64::NAN, 0.0, 0.0], "").is_err());
    }

    #[test]
    fn zyx_round_trip_including_gimbal_lock() {
        let mut rng = StdRng::seed_from_u64(7);
        for _ in 0..500 {
            let angles = [
                rng.random_range(-PI..PI),
                rng.random_range(-FRAC_PI_2..FRAC_PI_2),
                rng.random_range(-PI..PI),
            ];
            let r = rotation_from_zyx(angles);
            let back = zyx_from_rotation(r);
            for (a, b) in angles.iter().zip(back) {
                assert!((a - b).abs() < 1e-9, "{angles:?} -> {back:?}");
            }
        }
        for alpha in [FRAC_PI_2, -FRAC_PI_2] {
            let r = rotation_from_zyx([0.4, alpha, -0.7]);
            let back = zyx_from_rotation(r);
            assert_eq!(back[2], 0.0);
            assert!(rotation_angle_between(&rotation_from_zyx(back), &r) < 1e-12);
            // Near lock the rotation is still reproduced exactly.
            let near = rotation_from_zyx([0.4, alpha * (1.0 - 1e-9), -0.7]);
            let back = zyx_from_rotation(near);
            assert!(rotation_angle_between(&rotation_from_zyx(back), &near) < 1e-12);
        }
    }

    #[test]
    fn zyx_rate_matrix_matches_finite_differences() {
        let mut rng = StdRng::seed_from_u64(11);
        let h = 1e-6;
        for _ in 0..100 {
            let a = [
                rng.random_range(-PI..PI),
                rng.random_range(-1.5..1.5),
                rng.random_range(-PI..PI),
            ];
            let rate = [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ];
            let at = |t: f64| rotation_from_zyx([0, 1, 2].map(|i| a[i] + t * rate[i]));
            // omega in the parent frame: R(t+h) R(t-h)^T = exp(2h [omega]x).
            let omega_fd = theta_r_from_rotation(at(h) * at(-h).inverse()) / (2.0 * h);
            let omega = zyx_rate_matrix(a) * Vector3::from(rate);
            assert!((omega - omega_fd).amax() < 1e-6, "{omega} vs {omega_fd}");
        }
    }

    #[test]
    fn theta_r_round_trip_near_zero_and_pi() {
        let mut rng = StdRng::seed_from_u64(3);
        for angle in [0.0, 1e-12, 1e-7, 0.3, 2.0, PI - 1e-7, PI - 1e-12, PI] {
            let axis = Unit::new_normalize(Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ));
            let q = UnitQuaternion::from_axis_angle(&axis, angle);
            let tr = theta_r_from_rotation(q.to_rotation_matrix());
            assert!((tr.norm() - angle).abs() < 1e-12, "angle {angle}");
            assert!(rotation_angle_between(&rotation_from_theta_r(&tr), &q) < 1e-12);
            if angle > 1e-9 && angle < PI - 1e-6 {
                assert!((tr.normalize() - axis.into_inner()).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn twist_transform_moves_reference_point() {
        let a_t_b = txyz(0.1, -0.4, 0.3) * rz(0.7) * rx(-1.1);
        let twist_b = Vector6::new(0.2, -0.1, 0.5, 0.3, 0.8, -0.6);
        let twist_a = twist_transform(&a_t_b) * twist_b;
        // Move frame b by the twist for a short time and watch a body point
        // that sits at a's origin.
        let h = 1e-6;
        let body_p_a = a_t_b.inverse() * nalgebra::Point3::origin();
        let moved = |t: f64| {
            let (v, w) = twist_parts(&(twist_b * t));
            a_t_b * Isometry3::new(v, w) * body_p_a
        };
        let v_fd = (moved(h) - moved(-h)) / (2.0 * h);
        let (v_a, w_a) = twist_parts(&twist_a);
        assert!((v_a - v_fd).amax() < 1e-8);
        let (_, w_b) = twist_parts(&twist_b);
        assert!((w_a - a_t_b.rotation * w_b).amax() < 1e-15);
        let rot_only = twist_rotation(&a_t_b.rotation) * twist_b;
        assert!(
            (twist_parts(&rot_only).0 - a_t_b.rotation * twist_parts(&twist_b).0).amax() < 1e-15
        );
    }
}

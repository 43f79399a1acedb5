//! Tests of the 2 1/2-D pipeline on synthetic ground truth: a camera pair
//! looking at a point set, everything in the object frame ("world").
//!
//! - [`homography`]: estimation (virtual parallax, planar, auto) to 1e-9;
//! - [`decomposition`]: B.2 solutions, B.3 visibility, B.4 choice;
//! - [`law`]: L_2.5D against finite differences, depth ratios, e_dot = -lambda e;
//! - [`noise`]: 0.5 px noise statistics (thesis 3.4.3);
//! - [`closed_loop`]: kinematic loops (180 deg about the optical axis, a
//!   translation with out-of-plane rotation);
//! - [`degenerate`]: errors instead of panics or NaN;
//! - [`control_law`]: `Vs25dLaw::step` on a synthetic frame.

mod closed_loop;
mod control_law;
mod decomposition;
mod degenerate;
mod homography;
mod law;
mod noise;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Focal length of the thesis camera (4.8 mm lens, 4.65 um pixels), px:
/// converts normalized units to pixels in the noise and convergence figures.
pub const F_PX: f64 = 0.0048 / 4.65e-6;

pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// The 10 conrod points of thesis Table 6.4: nearly planar (8 mm deep).
pub fn conrod() -> Vec<Point3<f64>> {
    common::thesis::CONROD_POINTS_M
        .iter()
        .map(|p| Point3::from(*p))
        .collect()
}

/// 12 points on four faces of a 12 x 8 x 6 cm box (a "tea box", 3.4.3):
/// clearly non-planar, no three collinear.
pub fn tea_box() -> Vec<Point3<f64>> {
    [
        [0.02, 0.02, 0.0],
        [0.10, 0.015, 0.0],
        [0.06, 0.065, 0.0],
        [0.11, 0.07, 0.0],
        [0.03, 0.0, -0.02],
        [0.09, 0.0, -0.045],
        [0.05, 0.0, -0.055],
        [0.12, 0.02, -0.03],
        [0.12, 0.06, -0.01],
        [0.12, 0.05, -0.05],
        [0.0, 0.06, -0.03],
        [0.0, 0.025, -0.05],
    ]
    .iter()
    .map(|p| Point3::from(*p))
    .collect()
}

/// 8 points of the plane z = 0, no three collinear.
pub fn planar_card() -> Vec<Point3<f64>> {
    [
        [0.0, 0.0],
        [0.1, 0.0],
        [0.1, 0.08],
        [0.0, 0.08],
        [0.05, 0.03],
        [0.02, 0.06],
        [0.08, 0.05],
        [0.035, 0.015],
    ]
    .iter()
    .map(|p| Point3::new(p[0], p[1], 0.0))
    .collect()
}

pub fn centroid(points: &[Point3<f64>]) -> Point3<f64> {
    let sum = points.iter().fold(Vector3::zeros(), |s, p| s + p.coords);
    Point3::from(sum / points.len() as f64)
}

/// Camera pose in the world with its optical axis (z) from `eye` towards
/// `target`, turned by `roll` about it.
pub fn look_at(eye: Point3<f64>, target: Point3<f64>, roll: f64) -> Isometry3<f64> {
    let z = (target - eye).normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = helper.cross(&z).normalize();
    let y = z.cross(&x);
    let base = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let rotation = UnitQuaternion::from_rotation_matrix(&base)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
    Isometry3::from_parts(Translation3::from(eye.coords), rotation)
}

/// Normalized coordinates of the points seen from camera pose `w_t_c`
/// (points behind the camera give non-finite or negative-depth garbage:
/// callers check with [`in_view`]).
pub fn normalized(w_t_c: &Isometry3<f64>, points: &[Point3<f64>]) -> Vec<[f64; 2]> {
    let c_t_w = w_t_c.inverse();
    points
        .iter()
        .map(|p| {
            let x = c_t_w * p;
            [x.x / x.z, x.y / x.z]
        })
        .collect()
}

/// Every point at least 5 cm in front and within +-0.6 normalized units
/// (a wide view: the estimators, not the field of view, are under test).
pub fn in_view(w_t_c: &Isometry3<f64>, points: &[Point3<f64>]) -> bool {
    let c_t_w = w_t_c.inverse();
    points.iter().all(|p| {
        let x = c_t_w * p;
        x.z > 0.05 && (x.x / x.z).abs() < 0.6 && (x.y / x.z).abs() < 0.6
    })
}

/// The Euclidean ground truth of a camera pair and a plane triple.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    /// cRc*.
    pub rotation: Rotation3<f64>,
    /// ct_c*, m.
    pub t: Vector3<f64>,
    /// n* (unit, in F*, pointing away from the desired camera).
    pub normal: Vector3<f64>,
    /// d*, m.
    pub d_star: f64,
    /// R + (t/d*) n*^T.
    pub h: Matrix3<f64>,
}

impl Truth {
    pub fn t_over_d(&self) -> Vector3<f64> {
        self.t / self.d_star
    }
}

/// Ground truth for desired camera `w_t_cs`, current camera `w_t_c` and
/// the plane through `points[plane]`.
pub fn truth(
    w_t_cs: &Isometry3<f64>,
    w_t_c: &Isometry3<f64>,
    points: &[Point3<f64>],
    plane: [usize; 3],
) -> Truth {
    let c_t_cs = w_t_c.inverse() * w_t_cs;
    let rotation = c_t_cs.rotation.to_rotation_matrix();
    let t = c_t_cs.translation.vector;
    let [a, b, c] = plane.map(|i| w_t_cs.inverse() * points[i]);
    let mut normal = (b - a).cross(&(c - a)).normalize();
    let mut d_star = normal.dot(&a.coords);
    if d_star < 0.0 {
        normal = -normal;
        d_star = -d_star;
    }
    let h = rotation.matrix() + t * normal.transpose() / d_star;
    Truth {
        rotation,
        t,
        normal,
        d_star,
        h,
    }
}

/// Uniform in [-a, a].
pub fn sym(rng: &mut StdRng, a: f64) -> f64 {
    rng.random_range(-a..=a)
}

/// A random desired view of `points` (0.4-0.6 m away, within 25 deg of
/// the object's +z axis, looking at its centroid) and a current view
/// displaced by up to `shift_m` per axis and `roll_rad` about the optical
/// axis, looking at a point up to 2 cm off the centroid. Both in view.
pub fn random_pair(
    rng: &mut StdRng,
    points: &[Point3<f64>],
    shift_m: f64,
    roll_rad: f64,
) -> (Isometry3<f64>, Isometry3<f64>) {
    let target = centroid(points);
    loop {
        let tilt = rng.random_range(0.0..25f64.to_radians());
        let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
        let distance = rng.random_range(0.4..0.6);
        let dir = Vector3::new(
            tilt.sin() * azimuth.cos(),
            tilt.sin() * azimuth.sin(),
            tilt.cos(),
        );
        let eye = target + distance * dir;
        let roll_desired = sym(rng, std::f64::consts::PI);
        let w_t_cs = look_at(eye, target, roll_desired);
        let shift = Vector3::new(sym(rng, shift_m), sym(rng, shift_m), sym(rng, shift_m));
        let aim = target + Vector3::new(sym(rng, 0.02), sym(rng, 0.02), 0.0);
        let w_t_c = look_at(eye + shift, aim, roll_desired + sym(rng, roll_rad));
        if in_view(&w_t_cs, points) && in_view(&w_t_c, points) {
            return (w_t_cs, w_t_c);
        }
    }
}

/// Geodesic angle between two rotations, deg.
pub fn rotation_error_deg(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    // Through the quaternion: acos of the trace loses half the digits near 0.
    crate::decomposition::rotation_angle_between(a, b).to_degrees()
}

/// Angle between two directions, deg.
pub fn direction_error_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.normalize()
        .dot(&b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Largest entry of |a - b|.
pub fn max_abs_diff(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).amax()
}

/// The q-quantile (0..=1) of `values` (sorted copy, nearest rank).
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 - 1.0) * q).round() as usize;
    v[i.min(v.len() - 1)]
}

//! nalgebra (f64, the workspace's type) to parry3d (glam, f32) at the boundary.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Rotation, Vector};

/// A base-frame pose as a parry pose (f32).
pub(crate) fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    let rotation = Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize();
    Pose::from_parts(to_vector(&iso.translation.vector), rotation)
}

/// A vector as a parry vector (f32).
pub(crate) fn to_vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A point as a parry vector (f32).
pub(crate) fn point_to_vector(p: &Point3<f64>) -> Vector {
    to_vector(&p.coords)
}

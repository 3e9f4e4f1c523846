//! The one boundary between our maths (nalgebra, f64) and rapier's (glam, f32).

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Rotation, Vector};

/// A nalgebra vector as rapier's.
pub fn to_glam_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A rapier vector as nalgebra's.
pub fn from_glam_vec(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// A rapier vector as a nalgebra point.
pub fn from_glam_point(v: Vector) -> Point3<f64> {
    Point3::from(from_glam_vec(v))
}

/// A nalgebra isometry as rapier's pose.
pub fn to_glam_pose(pose: &Isometry3<f64>) -> Pose {
    let q = pose.rotation.quaternion();
    Pose::from_parts(
        to_glam_vec(&pose.translation.vector),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// A rapier pose as a nalgebra isometry.
pub fn from_glam_pose(pose: &Pose) -> Isometry3<f64> {
    let r = pose.rotation;
    Isometry3::from_parts(
        Translation3::from(from_glam_vec(pose.translation)),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

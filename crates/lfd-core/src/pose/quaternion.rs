//! Unit-quaternion arithmetic over any scalar the rollouts use (`f64` or forward-mode dual
//! numbers), as `[w, x, y, z]` arrays, and the SO(3) Jacobians that carry angular velocities
//! into tangent coordinates.
//!
//! Rotation vectors are angle times axis (radians). [`log`] does **not** pick the nearer of `q`
//! and `-q`: on the sphere of quaternions a turn of up to 2π about one axis keeps its size, so a
//! demonstration turning 270° stays a 270° turn (the SO(3) logarithm would call it -90°).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use num_dual::DualNum;

/// Below this squared angle, `exp` and `log` use their series (the closed forms divide by the
/// angle, and a dual number's derivative of `sqrt` at 0 is infinite).
const SERIES_BELOW: f64 = 1e-12;

/// `a ⊗ b`.
pub fn mul<T: DualNum<Primitive = f64> + Copy>(a: [T; 4], b: [T; 4]) -> [T; 4] {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// The conjugate, the inverse of a unit quaternion.
pub fn conj<T: DualNum<Primitive = f64> + Copy>(q: [T; 4]) -> [T; 4] {
    [q[0], -q[1], -q[2], -q[3]]
}

/// `q / |q|`: keeps a long product on the sphere.
pub fn normalize<T: DualNum<Primitive = f64> + Copy>(q: [T; 4]) -> [T; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|c| c / n)
}

/// The unit quaternion of rotation vector `v`: `(cos(θ/2), sin(θ/2) v/θ)`, `θ = |v|`.
pub fn exp<T: DualNum<Primitive = f64> + Copy>(v: [T; 3]) -> [T; 4] {
    let t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let (w, s) = if t2.re() < SERIES_BELOW {
        (
            T::from(1.0) - t2 * (1.0 / 8.0),
            T::from(0.5) - t2 * (1.0 / 48.0),
        )
    } else {
        let t = t2.sqrt();
        let (sin, cos) = (t * 0.5).sin_cos();
        (cos, sin / t)
    };
    [w, v[0] * s, v[1] * s, v[2] * s]
}

/// The rotation vector of `q` on the sphere of quaternions, angle `2·atan2(|xyz|, w)` in
/// `[0, 2π]` (no hemisphere is chosen; see the module's documentation). The inverse of [`exp`]
/// away from the full turn `-1`, where every axis is the same and zero is returned.
pub fn log<T: DualNum<Primitive = f64> + Copy>(q: [T; 4]) -> [T; 3] {
    let [w, x, y, z] = q;
    let n2 = x * x + y * y + z * z;
    let factor = if n2.re() < SERIES_BELOW {
        if w.re() <= 0.0 {
            return [T::from(0.0); 3];
        }
        // 2 atan(n / w) / n = 2/w - 2 n² / (3 w³) + O(n⁴)
        let inv = w.recip();
        inv * 2.0 - n2 * inv * inv * inv * (2.0 / 3.0)
    } else {
        let n = n2.sqrt();
        n.atan2(w) * 2.0 / n
    };
    [x * factor, y * factor, z * factor]
}

/// `q` as an array.
pub fn array(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// An array (normalised) as a unit quaternion, its sign kept.
pub fn unit(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// The rotation vector that turns `from` into `to` in the world frame, `log(to ⊗ from⁻¹)`, with
/// the signs as given (up to 2π).
pub fn turn(from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>) -> Vector3<f64> {
    Vector3::from(log(mul(array(to), conj(array(from)))))
}

/// `exp(v) ⊗ q`: `q` turned by rotation vector `v` in the world frame, sign kept.
pub fn turned(v: &Vector3<f64>, q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    unit(mul(exp([v.x, v.y, v.z]), array(q)))
}

/// The geodesic angle between two orientations (radians, in `[0, π]`; `q` and `-q` are one
/// orientation).
/// From the relative quaternion's parts by `atan2`, exact near zero (an `acos` of the dot
/// product cannot resolve angles below about 1e-8).
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let r = mul(array(a), conj(array(b)));
    let vector = (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
    2.0 * vector.atan2(r[0].abs())
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The left Jacobian of SO(3) at rotation vector `v`: if `R(t) = exp(v(t)) R_b`, the world-frame
/// angular velocity is `J_l(v) v̇`.
pub fn left_jacobian(v: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = v.norm_squared();
    let k = skew(v);
    let (a, b) = if t2 < 1e-10 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let t = t2.sqrt();
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    Matrix3::identity() + k * a + k * k * b
}

/// The inverse of [`left_jacobian`]: `v̇ = J_l(v)⁻¹ ω`. Defined for `|v| < 2π`.
pub fn left_jacobian_inverse(v: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = v.norm_squared();
    let k = skew(v);
    let c = if t2 < 1e-10 {
        1.0 / 12.0 + t2 / 720.0
    } else {
        let t = t2.sqrt();
        1.0 / t2 - (1.0 + t.cos()) / (2.0 * t * t.sin())
    };
    Matrix3::identity() - k * 0.5 + k * k * c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_exp_past_half_a_turn() {
        for angle in [0.0, 1e-9, 0.3, 3.0, 4.5, 6.0] {
            let v = Vector3::new(0.2, -0.5, 0.84).normalize() * angle;
            let back = Vector3::from(log(exp([v.x, v.y, v.z])));
            assert!((back - v).norm() < 1e-12, "{angle}: {back} vs {v}");
        }
    }

    #[test]
    fn jacobians_are_inverse_and_match_differences() {
        let v = Vector3::new(0.7, -1.1, 0.4);
        let j = left_jacobian(&v);
        assert!((j * left_jacobian_inverse(&v) - Matrix3::identity()).norm() < 1e-12);
        // exp(v + h e) ⊗ exp(v)⁻¹ ≈ exp(h J e)
        let h = 1e-6;
        for axis in 0..3 {
            let mut e = Vector3::zeros();
            e[axis] = h;
            let q = unit(exp([v.x, v.y, v.z]));
            let w = turn(&q, &unit(exp([v.x + e.x, v.y + e.y, v.z + e.z]))) / h;
            assert!(
                (w - j.column(axis)).norm() < 1e-5,
                "{w} vs {}",
                j.column(axis)
            );
        }
    }
}

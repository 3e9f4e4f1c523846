//! Shape operations on position paths (`O x N`, a column a sample over normalised time
//! `u in [0, 1]`): the building blocks from which triplets are generated.
//!
//! Every operation says what it does to a shape; labels come from which operations made a
//! sample, never from a score.

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Normalised times `u_k = k / (N - 1)`.
pub fn unit_times(n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64 / (n - 1).max(1) as f64).collect()
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

/// Rotation matrix taking direction `a` to direction `b` (both non-zero), in the plane they span.
fn rotation_between(a: &DVector<f64>, b: &DVector<f64>) -> DMatrix<f64> {
    let o = a.len();
    let (ua, ub) = (a.normalize(), b.normalize());
    let c = ua.dot(&ub).clamp(-1.0, 1.0);
    let mut r = DMatrix::identity(o, o);
    let w = &ub - &ua * c;
    let wn = w.norm();
    if wn < 1e-12 {
        if c < 0.0 {
            // opposite: rotate by pi in a plane containing ua
            let mut e = DVector::zeros(o);
            e[if ua[0].abs() < 0.9 { 0 } else { 1.min(o - 1) }] = 1.0;
            let v = (&e - &ua * ua.dot(&e)).normalize();
            r -= (&ua * ua.transpose() + &v * v.transpose()) * 2.0;
        }
        return r;
    }
    let v = w / wn;
    let s = (1.0 - c * c).sqrt();
    // R = I + (c - 1)(ua uaᵀ + v vᵀ) + s (v uaᵀ - ua vᵀ)
    r += (&ua * ua.transpose() + &v * v.transpose()) * (c - 1.0)
        + (&v * ua.transpose() - &ua * v.transpose()) * s;
    r
}

/// The similarity transform (rotation, uniform scale, translation) sending `s0 -> s1` and
/// `e0 -> e1`, applied to `path`; `None` when it would scale by more than `max_scale` either
/// way or the old endpoints coincide.
pub fn similarity_map(
    path: &DMatrix<f64>,
    (s0, e0): (&DVector<f64>, &DVector<f64>),
    (s1, e1): (&DVector<f64>, &DVector<f64>),
    max_scale: f64,
) -> Option<DMatrix<f64>> {
    let (d0, d1) = (e0 - s0, e1 - s1);
    if d0.norm() < 1e-9 || d1.norm() < 1e-9 {
        return None;
    }
    let k = d1.norm() / d0.norm();
    if k > max_scale || k < 1.0 / max_scale {
        return None;
    }
    let r = rotation_between(&d0, &d1) * k;
    let mut out = path.clone();
    for (mut col, src) in out.column_iter_mut().zip(path.column_iter()) {
        col.copy_from(&(&r * (src - s0) + s1));
    }
    Some(out)
}

/// Maps `path` onto new endpoints: the similarity transform when it is moderate (scale within
/// 2.5x), otherwise a translation to the new start plus a smooth warp of the end.
pub fn endpoint_map(
    path: &DMatrix<f64>,
    old: (&DVector<f64>, &DVector<f64>),
    new: (&DVector<f64>, &DVector<f64>),
) -> DMatrix<f64> {
    if let Some(m) = similarity_map(path, old, new, 2.5) {
        return m;
    }
    let n = path.ncols();
    let shift = new.0 - old.0;
    let end_fix = (new.1 - old.1) - &shift;
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let c = path.column(k) + &shift + &end_fix * smoothstep(u);
        out.set_column(k, &c);
    }
    out
}

/// Re-samples `path` along a smooth monotone time warp `u + a sin(2 pi u) / (2 pi)`, `|a| < 1`.
pub fn time_warp(path: &DMatrix<f64>, a: f64) -> DMatrix<f64> {
    let n = path.ncols();
    let tau = std::f64::consts::TAU;
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let w = (u + a * (tau * u).sin() / tau).clamp(0.0, 1.0) * (n - 1) as f64;
        let i = (w.floor() as usize).min(n - 2);
        let f = w - i as f64;
        out.set_column(k, &(path.column(i) * (1.0 - f) + path.column(i + 1) * f));
    }
    out
}

/// Adds `displacement · g(u)` where `g` is a Gaussian of width `sigma` at `center`, corrected so
/// that both endpoints stay where they are.
pub fn bump(
    path: &DMatrix<f64>,
    center: f64,
    sigma: f64,
    displacement: &DVector<f64>,
) -> DMatrix<f64> {
    let n = path.ncols();
    let g = |u: f64| (-(u - center) * (u - center) / (2.0 * sigma * sigma)).exp();
    let (g0, g1) = (g(0.0), g(1.0));
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let w = g(u) - (g0 * (1.0 - u) + g1 * u);
        let c = path.column(k) + displacement * w;
        out.set_column(k, &c);
    }
    out
}

/// Position of `path` at normalised time `u` (linear interpolation).
pub fn at(path: &DMatrix<f64>, u: f64) -> DVector<f64> {
    let n = path.ncols();
    let w = u.clamp(0.0, 1.0) * (n - 1) as f64;
    let i = (w.floor() as usize).min(n - 2);
    let f = w - i as f64;
    path.column(i) * (1.0 - f) + path.column(i + 1) * f
}

/// Warps `path` with a Gaussian of width `sigma` so it passes `target` at time `u`. Wide
/// `sigma` keeps the shape; narrow `sigma` makes a kink.
pub fn meet_via(path: &DMatrix<f64>, u: f64, target: &DVector<f64>, sigma: f64) -> DMatrix<f64> {
    // the endpoint correction lowers the bump's height at u to w; scale the displacement by 1/w
    let g = |x: f64| (-(x - u) * (x - u) / (2.0 * sigma * sigma)).exp();
    let w = 1.0 - (g(0.0) * (1.0 - u) + g(1.0) * u);
    if w <= 1e-6 {
        return path.clone();
    }
    let miss = (target - at(path, u)) / w;
    bump(path, u, sigma, &miss)
}

/// Adds a smooth low-frequency warp (two sinusoids a dimension, amplitude `amp`) that vanishes
/// at both ends.
pub fn low_frequency_warp(path: &DMatrix<f64>, amp: f64, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let (o, n) = path.shape();
    let params: Vec<(f64, f64, f64)> = (0..2 * o)
        .map(|_| {
            (
                rng.random_range(0.5..2.0),
                rng.random_range(0.0..std::f64::consts::TAU),
                rng.random_range(-amp..amp),
            )
        })
        .collect();
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let window = (std::f64::consts::PI * u).sin();
        for d in 0..o {
            for (f, ph, a) in &params[2 * d..2 * d + 2] {
                out[(d, k)] += window * a * (std::f64::consts::TAU * f * u + ph).sin();
            }
        }
    }
    out
}

/// Blends `path` toward the straight line between its endpoints (`alpha = 1`: the line).
pub fn flatten(path: &DMatrix<f64>, alpha: f64) -> DMatrix<f64> {
    let n = path.ncols();
    let (s, e) = (path.column(0).into_owned(), path.column(n - 1).into_owned());
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let line = &s + (&e - &s) * smoothstep(u);
        out.set_column(k, &(path.column(k) * (1.0 - alpha) + line * alpha));
    }
    out
}

/// `path` scaled by `factor` about `centre` (every point pulled toward it).
pub fn shrink_toward(path: &DMatrix<f64>, centre: &DVector<f64>, factor: f64) -> DMatrix<f64> {
    let mut out = path.clone();
    for mut c in out.column_iter_mut() {
        let p = c.clone_owned();
        c.copy_from(&(centre + (p - centre) * factor));
    }
    out
}

/// Gaussian smoothing in time over `width` (fraction of the duration), endpoints re-pinned.
pub fn oversmooth(path: &DMatrix<f64>, width: f64) -> DMatrix<f64> {
    let (o, n) = path.shape();
    let sigma = (width * (n - 1) as f64).max(0.5);
    let half = (3.0 * sigma).ceil() as isize;
    let mut out = DMatrix::zeros(o, n);
    for k in 0..n as isize {
        let mut acc = DVector::zeros(o);
        let mut wsum = 0.0;
        for j in (k - half)..=(k + half) {
            let jj = j.clamp(0, n as isize - 1) as usize;
            let w = (-((j - k) as f64).powi(2) / (2.0 * sigma * sigma)).exp();
            acc += path.column(jj) * w;
            wsum += w;
        }
        out.set_column(k as usize, &(acc / wsum));
    }
    repin(
        &out,
        &path.column(0).into_owned(),
        &path.column(n - 1).into_owned(),
    )
}

/// Adds a linear-in-time correction so the path starts at `s` and ends at `e`.
pub fn repin(path: &DMatrix<f64>, s: &DVector<f64>, e: &DVector<f64>) -> DMatrix<f64> {
    let n = path.ncols();
    let ds = s - path.column(0);
    let de = e - path.column(n - 1);
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let c = path.column(k) + &ds * (1.0 - u) + &de * u;
        out.set_column(k, &c);
    }
    out
}

/// `path` following `reached` (a version that ends elsewhere) until `1 - frac`, then snapping to
/// `path`'s end within the last `frac` of the time: an abrupt change near the end point.
pub fn snap_to_end(reached: &DMatrix<f64>, end: &DVector<f64>, frac: f64) -> DMatrix<f64> {
    let n = reached.ncols();
    let miss = end - reached.column(n - 1);
    let mut out = reached.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let w = smoothstep((u - (1.0 - frac)) / frac);
        let c = reached.column(k) + &miss * w;
        out.set_column(k, &c);
    }
    out
}

/// The mirror of [`snap_to_end`]: leaves `start` abruptly within the first `frac` of the time,
/// then follows `reached` (a version that starts elsewhere).
pub fn snap_from_start(reached: &DMatrix<f64>, start: &DVector<f64>, frac: f64) -> DMatrix<f64> {
    let miss = start - reached.column(0);
    let mut out = reached.clone();
    for (k, u) in unit_times(reached.ncols()).into_iter().enumerate() {
        let w = 1.0 - smoothstep(u / frac);
        let c = reached.column(k) + &miss * w;
        out.set_column(k, &c);
    }
    out
}

/// A loop (a full circle of radius `radius`) traced around normalised time `center` over
/// `span`; endpoints unchanged. 2-D loops lie in the first two dimensions.
pub fn add_loop(path: &DMatrix<f64>, center: f64, span: f64, radius: f64) -> DMatrix<f64> {
    let (o, n) = path.shape();
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let x = (u - (center - span / 2.0)) / span;
        if (0.0..=1.0).contains(&x) {
            let th = std::f64::consts::TAU * smoothstep(x);
            out[(0, k)] += radius * (th.cos() - 1.0);
            if o > 1 {
                out[(1, k)] += radius * th.sin();
            }
        }
    }
    out
}

/// Band-limited jitter: sinusoids of 12–40 cycles per trajectory, amplitude `amp`, vanishing at
/// the ends.
pub fn jitter(path: &DMatrix<f64>, amp: f64, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let (o, n) = path.shape();
    let params: Vec<(f64, f64, f64)> = (0..4 * o)
        .map(|_| {
            (
                rng.random_range(12.0..40.0),
                rng.random_range(0.0..std::f64::consts::TAU),
                rng.random_range(0.3..1.0) * amp,
            )
        })
        .collect();
    let mut out = path.clone();
    for (k, u) in unit_times(n).into_iter().enumerate() {
        let window = (std::f64::consts::PI * u).sin().sqrt();
        for d in 0..o {
            for (f, ph, a) in &params[4 * d..4 * d + 4] {
                out[(d, k)] += window * a * (std::f64::consts::TAU * f * u + ph).sin();
            }
        }
    }
    out
}

/// Stretches `path` by `factor` perpendicular to the line from its start to its end (the
/// endpoints stay); `factor < 1` squashes.
pub fn stretch_across(path: &DMatrix<f64>, factor: f64) -> DMatrix<f64> {
    let n = path.ncols();
    let s = path.column(0).into_owned();
    let axis = path.column(n - 1) - &s;
    if axis.norm() < 1e-9 {
        return path * 1.0;
    }
    let a = axis.normalize();
    let mut out = path.clone();
    for k in 0..n {
        let r = path.column(k) - &s;
        let along = &a * a.dot(&r);
        let across = &r - &along;
        out.set_column(k, &(&s + along + across * factor));
    }
    out
}

/// Rotates a 2-D (or the first two dimensions of a higher) path by `angle` about `center`.
pub fn rotate(path: &DMatrix<f64>, center: &DVector<f64>, angle: f64) -> DMatrix<f64> {
    let (c, s) = (angle.cos(), angle.sin());
    let mut out = path.clone();
    if path.nrows() < 2 {
        return out;
    }
    for k in 0..path.ncols() {
        let (x, y) = (path[(0, k)] - center[0], path[(1, k)] - center[1]);
        out[(0, k)] = center[0] + c * x - s * y;
        out[(1, k)] = center[1] + s * x + c * y;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dvector;

    fn arc(n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(2, n, |d, k| {
            let u = k as f64 / (n - 1) as f64 * std::f64::consts::PI;
            if d == 0 { -u.cos() } else { u.sin() }
        })
    }

    #[test]
    fn similarity_map_hits_the_new_endpoints() {
        let p = arc(50);
        let (s1, e1) = (dvector![3.0, 1.0], dvector![3.0, 5.0]);
        let m = similarity_map(
            &p,
            (&p.column(0).into(), &p.column(49).into()),
            (&s1, &e1),
            3.0,
        )
        .unwrap();
        assert!((m.column(0) - &s1).norm() < 1e-12 && (m.column(49) - &e1).norm() < 1e-12);
        // distances scale uniformly
        let k = (m.column(10) - m.column(20)).norm() / (p.column(10) - p.column(20)).norm();
        assert!((k - 2.0).abs() < 1e-9);
    }

    #[test]
    fn distortions_keep_endpoints() {
        let p = arc(80);
        let (s, e) = (p.column(0).into_owned(), p.column(79).into_owned());
        let mut rng = rand::SeedableRng::seed_from_u64(1);
        for (i, q) in [
            flatten(&p, 0.5),
            oversmooth(&p, 0.1),
            bump(&p, 0.4, 0.05, &dvector![0.3, 0.2]),
            add_loop(&p, 0.5, 0.2, 0.3),
            jitter(&p, 0.05, &mut rng),
            stretch_across(&p, 2.0),
            low_frequency_warp(&p, 0.05, &mut rng),
        ]
        .iter()
        .enumerate()
        {
            let (a, b) = ((q.column(0) - &s).norm(), (q.column(79) - &e).norm());
            assert!(
                a < 1e-7 && b < 1e-7,
                "distortion {i}: endpoint moved by {a:e}, {b:e}"
            );
        }
        let v = meet_via(&p, 0.3, &dvector![0.0, 2.0], 0.15);
        // exact at the bump's centre; linear interpolation between samples costs ~1e-3 here
        assert!((at(&v, 0.3) - dvector![0.0, 2.0]).norm() < 5e-3);
    }
}

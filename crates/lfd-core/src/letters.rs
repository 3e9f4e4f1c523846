//! autolfd's own handwriting demonstrations: seeded, human-like, from stroke definitions
//! written for this project.
//!
//! Each letter is one pen stroke through hand-placed key points in a box of about `[-10, 10]²`
//! (the scale of the public 2-D letters, plotted as cm). A demonstration is made by
//! 1. jittering the key points (shape variability between writers),
//! 2. a centripetal Catmull-Rom curve through them,
//! 3. a speed profile that starts and ends at rest (minimum jerk over the stroke's "effort") and
//!    slows in tight turns,
//! 4. a smooth monotone time warp (timing variability),
//! 5. an affine change (per-axis amplitude, small rotation and shear) and a smooth
//!    low-frequency spatial warp,
//! 6. a slight tremor (a few sinusoids at 6–10 Hz, up to ~0.15 mm, fading at the ends),
//!
//! sampled at 200 points over 2 s; velocities are central differences, as in the public data.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::error::{LfdError, Result};
use crate::trajectory::{Trajectory, min_jerk};

/// Key points of each letter's single stroke.
const STROKES: &[(char, &[[f64; 2]])] = &[
    (
        'A',
        &[
            [-8.0, -9.0],
            [-3.5, 1.0],
            [0.0, 9.0],
            [3.5, 1.0],
            [7.0, -8.0],
            [5.0, -3.5],
            [-3.5, -2.5],
        ],
    ),
    (
        'B',
        &[
            [-6.0, -9.0],
            [-6.0, 9.0],
            [0.0, 9.0],
            [4.0, 6.5],
            [1.0, 1.0],
            [-5.0, 0.5],
            [2.0, 0.0],
            [6.0, -4.0],
            [2.0, -8.5],
            [-3.0, -7.0],
        ],
    ),
    (
        'C',
        &[
            [7.0, 6.0],
            [2.0, 9.0],
            [-4.0, 8.0],
            [-8.0, 2.0],
            [-7.0, -5.0],
            [-2.0, -9.0],
            [4.0, -8.0],
            [7.0, -5.0],
        ],
    ),
    (
        'D',
        &[
            [-6.0, 9.0],
            [-6.0, 0.0],
            [-6.0, -9.0],
            [1.0, -8.0],
            [6.0, -3.0],
            [6.0, 3.0],
            [1.0, 8.0],
            [-3.0, 7.0],
        ],
    ),
    (
        'E',
        &[
            [6.0, 8.0],
            [0.0, 9.0],
            [-5.0, 6.0],
            [-2.0, 1.0],
            [-6.0, -3.0],
            [-4.0, -8.0],
            [2.0, -9.0],
            [7.0, -6.0],
        ],
    ),
    (
        'G',
        &[
            [7.0, 6.0],
            [3.0, 9.0],
            [-3.0, 9.0],
            [-7.0, 5.0],
            [-8.0, 0.0],
            [-6.0, -6.0],
            [-1.0, -9.0],
            [4.0, -8.0],
            [7.0, -4.0],
            [7.5, 0.0],
            [2.0, 0.5],
        ],
    ),
    (
        'J',
        &[
            [-3.0, 9.0],
            [4.0, 9.0],
            [4.0, 2.0],
            [4.0, -4.0],
            [2.0, -8.5],
            [-2.0, -9.0],
            [-5.0, -5.0],
        ],
    ),
    (
        'L',
        &[
            [-5.0, 9.0],
            [-5.5, 0.0],
            [-5.0, -8.5],
            [0.0, -9.0],
            [7.0, -8.5],
        ],
    ),
    (
        'M',
        &[
            [-8.0, -9.0],
            [-7.0, 9.0],
            [0.0, -3.0],
            [7.0, 9.0],
            [8.0, -9.0],
        ],
    ),
    ('N', &[[-7.0, -9.0], [-7.0, 9.0], [7.0, -9.0], [7.0, 9.0]]),
    (
        'P',
        &[
            [-6.0, -9.0],
            [-6.0, 9.0],
            [1.0, 9.0],
            [5.0, 6.0],
            [3.0, 1.0],
            [-5.0, 0.0],
        ],
    ),
    (
        'R',
        &[
            [-6.0, -9.0],
            [-6.0, 9.0],
            [1.0, 9.0],
            [5.0, 6.0],
            [3.0, 1.0],
            [-5.0, 0.0],
            [1.0, -2.0],
            [7.0, -9.0],
        ],
    ),
    (
        'S',
        &[
            [6.0, 7.0],
            [1.0, 9.0],
            [-5.0, 7.0],
            [-5.0, 2.0],
            [5.0, -2.0],
            [5.0, -7.0],
            [-1.0, -9.0],
            [-7.0, -7.0],
        ],
    ),
    (
        'U',
        &[
            [-7.0, 9.0],
            [-7.0, -3.0],
            [-4.0, -8.0],
            [0.0, -9.0],
            [4.0, -8.0],
            [7.0, -3.0],
            [7.5, 6.5],
        ],
    ),
    (
        'V',
        &[
            [-7.0, 9.0],
            [-3.5, 0.0],
            [0.0, -9.0],
            [3.5, 0.0],
            [7.0, 7.0],
        ],
    ),
    (
        'W',
        &[
            [-9.0, 9.0],
            [-5.0, -9.0],
            [0.0, 4.0],
            [5.0, -9.0],
            [9.0, 7.0],
        ],
    ),
    ('Z', &[[-7.0, 8.0], [7.0, 8.5], [-7.0, -8.5], [7.0, -8.0]]),
    (
        'O',
        &[
            [1.0, 9.0],
            [-5.0, 7.0],
            [-8.0, 0.0],
            [-5.0, -7.5],
            [1.0, -9.0],
            [6.5, -5.5],
            [8.0, 1.0],
            [5.0, 7.5],
            [-1.0, 8.0],
        ],
    ),
    ('1', &[[-4.0, 5.0], [0.0, 9.0], [0.5, 0.0], [0.5, -9.0]]),
    (
        '2',
        &[
            [-6.0, 6.0],
            [-2.0, 9.0],
            [4.0, 8.0],
            [5.0, 3.0],
            [-6.0, -9.0],
            [7.0, -9.0],
        ],
    ),
    (
        '3',
        &[
            [-6.0, 7.0],
            [0.0, 9.0],
            [5.0, 6.0],
            [0.0, 1.0],
            [5.0, -4.0],
            [0.0, -9.0],
            [-6.0, -7.0],
        ],
    ),
    ('4', &[[3.0, -9.0], [3.0, 9.0], [-7.0, -3.0], [7.0, -3.0]]),
    (
        '5',
        &[
            [6.0, 9.0],
            [-5.0, 9.0],
            [-6.0, 1.0],
            [2.0, 2.0],
            [6.0, -3.0],
            [2.0, -9.0],
            [-6.0, -7.0],
        ],
    ),
    (
        '6',
        &[
            [5.0, 8.0],
            [-1.0, 9.0],
            [-6.0, 2.0],
            [-5.0, -7.0],
            [1.0, -9.0],
            [5.0, -5.0],
            [3.0, 0.0],
            [-3.0, 0.0],
            [-5.5, -3.0],
        ],
    ),
    ('7', &[[-6.0, 9.0], [6.0, 9.0], [2.0, 0.0], [-2.0, -9.0]]),
    (
        '9',
        &[
            [5.0, 5.0],
            [0.0, 9.0],
            [-5.0, 5.0],
            [0.0, 1.0],
            [5.0, 5.0],
            [5.0, -3.0],
            [2.0, -9.0],
            [-4.0, -8.0],
        ],
    ),
];

/// The characters autolfd can write: 18 capital letters and 8 digits, each one stroke.
pub fn available_letters() -> Vec<char> {
    STROKES.iter().map(|(c, _)| *c).collect()
}

/// How demonstrations are sampled and how much they vary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Handwriting {
    /// Samples per demonstration (default 200).
    pub n_samples: usize,
    /// Duration in seconds (default 2).
    pub duration: f64,
    /// Scales every source of variability; 0 gives the clean template (default 1).
    pub variability: f64,
}

impl Default for Handwriting {
    fn default() -> Self {
        Handwriting {
            n_samples: 200,
            duration: 2.0,
            variability: 1.0,
        }
    }
}

fn stroke(letter: char) -> Result<&'static [[f64; 2]]> {
    let up = letter.to_ascii_uppercase();
    STROKES
        .iter()
        .find(|(c, _)| *c == up)
        .map(|(_, s)| *s)
        .ok_or_else(|| {
            let have: String = available_letters().into_iter().collect();
            LfdError::Invalid(format!(
                "no handwriting strokes for letter {letter:?}; available: {have}"
            ))
        })
}

impl Handwriting {
    /// `count` demonstrations of `letter`, the same for the same `seed`.
    pub fn demos(&self, letter: char, count: usize, seed: u64) -> Result<Vec<Trajectory>> {
        let keys = stroke(letter)?;
        if self.n_samples < 3 || self.duration.is_nan() || self.duration <= 0.0 {
            return Err(LfdError::Invalid(format!(
                "handwriting needs >= 3 samples and a positive duration, got {} and {}",
                self.n_samples, self.duration
            )));
        }
        let mut rng =
            ChaCha8Rng::seed_from_u64(seed ^ ((letter.to_ascii_uppercase() as u64) << 32));
        (0..count).map(|_| self.one(keys, &mut rng)).collect()
    }

    /// The noise-free template of `letter`.
    pub fn template(&self, letter: char) -> Result<Trajectory> {
        let clean = Handwriting {
            variability: 0.0,
            ..*self
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        clean.one(stroke(letter)?, &mut rng)
    }

    fn one(&self, keys: &[[f64; 2]], rng: &mut ChaCha8Rng) -> Result<Trajectory> {
        let v = self.variability;
        let normal = |rng: &mut ChaCha8Rng, sd: f64| {
            Normal::new(0.0, sd.max(1e-300))
                .map(|d| d.sample(rng))
                .unwrap_or(0.0)
        };
        // 1. key-point jitter
        let jittered: Vec<[f64; 2]> = keys
            .iter()
            .map(|p| [p[0] + v * normal(rng, 0.35), p[1] + v * normal(rng, 0.35)])
            .collect();
        // 2. dense curve and its arc length
        let dense = catmull_rom(&jittered, 64);
        let (arc, effort) = arc_and_effort(&dense, 1.5 + v * normal(rng, 0.2).abs());
        // 4. time warp parameters, |a| + |b| < 0.6 keeps it monotone
        let a = v * rng.random_range(-0.3..0.3);
        let b = v * rng.random_range(-0.2..0.2);
        // 5. affine and smooth spatial warp
        let sx = 1.0 + v * normal(rng, 0.07);
        let sy = 1.0 + v * normal(rng, 0.07);
        let rot = v * normal(rng, 0.06);
        let shear = v * normal(rng, 0.05);
        let warp: Vec<([f64; 2], f64, f64, usize)> = (0..3)
            .map(|i| {
                let ang = rng.random_range(0.0..std::f64::consts::TAU);
                let k = rng.random_range(0.08..0.2);
                (
                    [k * ang.cos(), k * ang.sin()],
                    rng.random_range(0.0..std::f64::consts::TAU),
                    v * normal(rng, 0.4),
                    i % 2,
                )
            })
            .collect();
        // 6. tremor: (frequency Hz, phase, amplitude) per axis
        let tremor: Vec<[(f64, f64, f64); 2]> = (0..3)
            .map(|_| {
                let mut axis = || {
                    (
                        rng.random_range(6.0..10.0),
                        rng.random_range(0.0..std::f64::consts::TAU),
                        v * rng.random_range(0.0..0.015),
                    )
                };
                [axis(), axis()]
            })
            .collect();

        let n = self.n_samples;
        let times = Trajectory::uniform_times(0.0, self.duration, n);
        let mut pos = DMatrix::zeros(2, n);
        let (cr, sr) = (rot.cos(), rot.sin());
        for (k, &t) in times.iter().enumerate() {
            let u = t / self.duration;
            let tau = std::f64::consts::TAU;
            let uw = u + a * (tau * u).sin() / tau + b * (2.0 * tau * u).sin() / (2.0 * tau);
            // 3. minimum-jerk progress in effort, then back to arc length
            let progress = min_jerk(uw);
            let [x, y] = point_at_effort(&dense, &arc, &effort, progress);
            let (mut px, mut py) = (sx * (x + shear * y), sy * y);
            (px, py) = (cr * px - sr * py, sr * px + cr * py);
            for (kv, ph, amp, axis) in &warp {
                let d = amp * (kv[0] * x + kv[1] * y + ph).sin();
                if *axis == 0 {
                    px += d;
                } else {
                    py += d;
                }
            }
            // tremor fades in and out: the pen rests at both ends
            let envelope = (std::f64::consts::PI * u).sin().powi(2);
            for [tx, ty] in &tremor {
                px += envelope * tx.2 * (tau * tx.0 * t + tx.1).sin();
                py += envelope * ty.2 * (tau * ty.0 * t + ty.1).sin();
            }
            pos[(0, k)] = px;
            pos[(1, k)] = py;
        }
        Trajectory::from_positions(times, pos)
    }
}

/// `count` default demonstrations of `letter` (200 samples over 2 s) for `seed`.
pub fn letter_demos(letter: char, count: usize, seed: u64) -> Result<Vec<Trajectory>> {
    Handwriting::default().demos(letter, count, seed)
}

/// Centripetal Catmull-Rom through `keys`, `per_segment` samples a segment.
fn catmull_rom(keys: &[[f64; 2]], per_segment: usize) -> Vec<[f64; 2]> {
    let n = keys.len();
    let get = |i: isize| -> [f64; 2] {
        if i < 0 {
            let (a, b) = (keys[0], keys[1]);
            [2.0 * a[0] - b[0], 2.0 * a[1] - b[1]]
        } else if i as usize >= n {
            let (a, b) = (keys[n - 1], keys[n - 2]);
            [2.0 * a[0] - b[0], 2.0 * a[1] - b[1]]
        } else {
            keys[i as usize]
        }
    };
    let knot = |a: [f64; 2], b: [f64; 2]| ((b[0] - a[0]).hypot(b[1] - a[1])).sqrt().max(1e-6);
    let mut out = Vec::with_capacity((n - 1) * per_segment + 1);
    for s in 0..n - 1 {
        let p = [
            get(s as isize - 1),
            get(s as isize),
            get(s as isize + 1),
            get(s as isize + 2),
        ];
        let t0 = 0.0;
        let t1 = t0 + knot(p[0], p[1]);
        let t2 = t1 + knot(p[1], p[2]);
        let t3 = t2 + knot(p[2], p[3]);
        for j in 0..per_segment {
            let t = t1 + (t2 - t1) * j as f64 / per_segment as f64;
            let lerp = |a: [f64; 2], b: [f64; 2], ta: f64, tb: f64| {
                let w = (t - ta) / (tb - ta);
                [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
            };
            let a1 = lerp(p[0], p[1], t0, t1);
            let a2 = lerp(p[1], p[2], t1, t2);
            let a3 = lerp(p[2], p[3], t2, t3);
            let b1 = lerp(a1, a2, t0, t2);
            let b2 = lerp(a2, a3, t1, t3);
            out.push(lerp(b1, b2, t1, t2));
        }
    }
    out.push(keys[n - 1]);
    out
}

/// Cumulative arc length and cumulative effort (arc length weighted up in tight turns),
/// both normalised to end at 1.
fn arc_and_effort(dense: &[[f64; 2]], turn_weight: f64) -> (Vec<f64>, Vec<f64>) {
    let m = dense.len();
    let mut arc = vec![0.0; m];
    let mut effort = vec![0.0; m];
    for i in 1..m {
        let d = (dense[i][0] - dense[i - 1][0]).hypot(dense[i][1] - dense[i - 1][1]);
        let turn = if i + 1 < m {
            let a = (dense[i][1] - dense[i - 1][1]).atan2(dense[i][0] - dense[i - 1][0]);
            let b = (dense[i + 1][1] - dense[i][1]).atan2(dense[i + 1][0] - dense[i][0]);
            let mut da = (b - a).abs();
            if da > std::f64::consts::PI {
                da = std::f64::consts::TAU - da;
            }
            da
        } else {
            0.0
        };
        arc[i] = arc[i - 1] + d;
        effort[i] = effort[i - 1] + d + turn_weight * turn;
    }
    let (la, le) = (arc[m - 1].max(1e-12), effort[m - 1].max(1e-12));
    arc.iter_mut().for_each(|a| *a /= la);
    effort.iter_mut().for_each(|e| *e /= le);
    (arc, effort)
}

fn point_at_effort(dense: &[[f64; 2]], _arc: &[f64], effort: &[f64], e: f64) -> [f64; 2] {
    let i = effort.partition_point(|&x| x < e).clamp(1, dense.len() - 1);
    let (e0, e1) = (effort[i - 1], effort[i]);
    let w = if e1 > e0 {
        ((e - e0) / (e1 - e0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (a, b) = (dense[i - 1], dense[i]);
    [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demos_are_seeded_and_vary() {
        let a = letter_demos('A', 10, 7).unwrap();
        let b = letter_demos('A', 10, 7).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 10);
        assert_eq!(a[0].len(), 200);
        assert!((a[0].duration() - 2.0).abs() < 1e-12);
        let diff = (a[0].positions() - a[1].positions()).abs().max();
        assert!(diff > 0.2, "two demos should differ, max diff {diff}");
    }

    #[test]
    fn every_letter_has_the_public_scale_and_starts_at_rest() {
        for c in available_letters() {
            for d in letter_demos(c, 3, 1).unwrap() {
                let p = d.positions();
                assert!(p.max() < 13.0 && p.min() > -13.0, "{c}: out of scale");
                assert!(d.extent() > 10.0, "{c}: too small");
                let speed = d
                    .velocities()
                    .column_iter()
                    .map(|v| v.norm())
                    .fold(0.0, f64::max);
                assert!(speed > 15.0 && speed < 130.0, "{c}: peak speed {speed}");
                assert!(d.velocity(0).norm() < 2.0, "{c}: should start near rest");
            }
        }
    }

    #[test]
    fn unknown_letter_is_an_error() {
        assert!(letter_demos('?', 1, 0).is_err());
    }
}

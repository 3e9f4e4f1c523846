//! Triplets `<demo, positive, negative>` for the letter-writing task, labelled by how each
//! sample was *generated* (see the crate README for the full list). No score of any kind is
//! used to decide a label.

use std::collections::{BTreeMap, HashMap};

use lfd_core::Trajectory;
use lfd_core::letters::Handwriting;
use nalgebra::{DMatrix, DVector};
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Result, SiameseError};
use crate::frame::{DemoFrame, FrameKind};
use crate::shape;

/// How a split's triplets are drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TripletConfig {
    /// Letters whose demonstrations are used.
    pub letters: Vec<char>,
    /// Number of triplets.
    pub count: usize,
    /// Points a trajectory is resampled to for the encoder.
    pub n_points: usize,
    /// Demonstrations generated per letter.
    pub demos_per_letter: usize,
    /// Seed of the handwriting generator.
    pub demo_seed: u64,
    /// Start and end displacements, as fractions `(min, max)` of the letter's size.
    pub offset: (f64, f64),
    /// Probability that a triplet also has a via-point.
    pub via_probability: f64,
    /// Fraction of graded triplets (the same distortion, milder as positive, stronger as negative).
    pub graded_fraction: f64,
    /// Fraction of the graded triplets that are graded GP-DMP pairs instead (two `Theta`s; the
    /// one whose DMP reproduces its own demonstration better is the positive).
    pub dmp_graded_fraction: f64,
    /// Rotate each whole triplet by a random angle (the encoder then ignores orientation).
    pub rotate: bool,
    /// How members are placed before encoding (weights trained on the set must use the same).
    #[serde(default)]
    pub frame: FrameKind,
    /// The multiplier of members' accelerations when they are encoded with them (for weights
    /// with `EncoderConfig::accelerations`); `None`: positions and velocities only.
    #[serde(default)]
    pub acceleration_weight: Option<f64>,
    /// Fraction of triplets whose anchor is a GMR reference mean of [`GMR_DEMOS`] of the
    /// letter's demos instead of one demo (what a KMP case compares with).
    #[serde(default)]
    pub gmr_anchor_fraction: f64,
    /// Fraction of the plain positives that are `endpoint_warp`s: the demo left in place, its
    /// start and end moved onto the new ones by tapers over 35–70 % of the duration (how KMP
    /// with a wide kernel adapts).
    #[serde(default)]
    pub endpoint_warp_fraction: f64,
    /// Fraction of the plain negatives that are `shrunk`: the demo left in place, pulled toward
    /// a point near its centre by 20–60 %, the desired points then met (how KMP with a large
    /// `lambda` fails: the reference pulled toward the prior mean, the pinned points kept).
    #[serde(default)]
    pub shrunk_fraction: f64,
    /// Fraction of the plain negatives that are `kmp_shape_lost`: KMP on a GMR reference of
    /// [`GMR_DEMOS`] demos (the anchor's own, or a run holding the anchor's demo) adapted at a
    /// `Theta` whose KMP cannot reproduce that reference (KMP's own failure, as
    /// `dmp_shape_lost` is the DMP's).
    #[serde(default)]
    pub kmp_lost_fraction: f64,
    /// Largest factor by which the start–end map may scale the demo (and its inverse the
    /// smallest): new endpoints are redrawn, up to [`SETTING_DRAWS`] times, until the map
    /// scales within it. `0` leaves every draw (a short start–end baseline, as in B, D or O,
    /// then gives similarity-map positives scaled 0.4–3 times).
    #[serde(default)]
    pub max_map_scale: f64,
    /// Fraction of the graded triplets that are graded blends instead: a plain negative (any
    /// failure kind) blended into the triplet's shape-preserving adaptation at two weights, the
    /// smaller weight as positive, so the cost rises along the way from a good adaptation to
    /// every failure, not only along the seven parametric distortions.
    #[serde(default)]
    pub blend_graded_fraction: f64,
    /// How the GP-DMP behind `dmp_shape_lost` and `graded_dmp` carries its forcing term to new
    /// endpoints (labels are unchanged: at its own endpoints either scaling reproduces alike).
    #[serde(default)]
    pub dmp_scaling: lfd_core::ForcingScaling,
    /// Seed of this split.
    pub seed: u64,
}

impl TripletConfig {
    /// The defaults for letters: 100 points, 10 demos a letter, offsets up to 25 % of the size,
    /// half the triplets with a via-point, a quarter graded, no graded GP-DMP pairs (measured,
    /// not in the shipped recipe: see the crate README), rotated, in the plain demo frame
    /// (endpoint alignment was measured and not shipped: see the crate README).
    pub fn letters(letters: &[char], count: usize, seed: u64) -> Self {
        TripletConfig {
            letters: letters.to_vec(),
            count,
            n_points: 100,
            demos_per_letter: 10,
            demo_seed: 1000,
            offset: (0.0, 0.25),
            via_probability: 0.5,
            graded_fraction: 0.25,
            dmp_graded_fraction: 0.0,
            rotate: true,
            frame: FrameKind::Demo,
            acceleration_weight: None,
            gmr_anchor_fraction: 0.0,
            endpoint_warp_fraction: 0.0,
            shrunk_fraction: 0.0,
            kmp_lost_fraction: 0.0,
            max_map_scale: 0.0,
            blend_graded_fraction: 0.0,
            dmp_scaling: lfd_core::ForcingScaling::PerAxis,
            seed,
        }
    }
}

/// One triplet, each member encoded in the demo's frame (`2·O x N`, row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct Triplet {
    /// The demonstration.
    pub anchor: Vec<f32>,
    /// A shape-preserving adaptation.
    pub positive: Vec<f32>,
    /// A distorted adaptation to the same constraints.
    pub negative: Vec<f32>,
    /// How the positive was made.
    pub positive_kind: &'static str,
    /// How the negative was made.
    pub negative_kind: &'static str,
    /// The letter.
    pub letter: char,
}

/// Positive kind of a graded triplet: the milder of two severities of one distortion.
pub const GRADED_MILDER: &str = "graded_milder";
/// Positive kind of a graded GP-DMP pair: the `Theta` that reproduces its own demo better.
pub const DMP_MILDER: &str = "dmp_milder";

impl Triplet {
    /// Whether the positive is a shape-preserving adaptation, not merely the milder of two
    /// distortions ([`GRADED_MILDER`], [`DMP_MILDER`]).
    pub fn positive_preserves_shape(&self) -> bool {
        ![GRADED_MILDER, DMP_MILDER].contains(&self.positive_kind)
    }
}

/// A split of triplets.
#[derive(Clone, Debug)]
pub struct TripletSet {
    /// The triplets.
    pub triplets: Vec<Triplet>,
    /// Points per trajectory.
    pub n_points: usize,
    /// Position dimension.
    pub dim: usize,
    /// How members were placed before encoding.
    pub frame: FrameKind,
}

impl TripletSet {
    /// SHA-256 of every number in the set, hex: identifies the training data in weights' metadata.
    pub fn hash(&self) -> String {
        let mut h = Sha256::new();
        for t in &self.triplets {
            for v in t.anchor.iter().chain(&t.positive).chain(&t.negative) {
                h.update(v.to_le_bytes());
            }
        }
        format!("{:x}", h.finalize())
    }

    /// Number of triplets of each negative kind.
    pub fn negative_kinds(&self) -> Vec<(String, usize)> {
        let mut m: HashMap<&str, usize> = HashMap::new();
        for t in &self.triplets {
            *m.entry(t.negative_kind).or_default() += 1;
        }
        let mut v: Vec<(String, usize)> = m.into_iter().map(|(k, c)| (k.to_string(), c)).collect();
        v.sort();
        v
    }
}

/// The constraints of one generated adaptation.
struct Setting {
    s0: DVector<f64>,
    e0: DVector<f64>,
    s1: DVector<f64>,
    e1: DVector<f64>,
    via: Option<(f64, DVector<f64>)>,
    size: f64,
}

/// Draws of new endpoints a setting makes to respect [`TripletConfig::max_map_scale`] before it
/// keeps the last one.
pub const SETTING_DRAWS: usize = 64;

fn random_offset(rng: &mut ChaCha8Rng, o: usize, lo: f64, hi: f64) -> DVector<f64> {
    let dir = DVector::from_fn(o, |_, _| rng.random_range(-1.0..1.0));
    let dir = if dir.norm() < 1e-6 {
        DVector::from_element(o, 1.0)
    } else {
        dir
    };
    dir.normalize() * rng.random_range(lo..hi.max(lo + 1e-9))
}

impl Setting {
    fn draw(anchor: &DMatrix<f64>, config: &TripletConfig, rng: &mut ChaCha8Rng) -> Setting {
        let (o, n) = anchor.shape();
        let s0 = anchor.column(0).into_owned();
        let e0 = anchor.column(n - 1).into_owned();
        let size = anchor
            .row_iter()
            .map(|r| r.max() - r.min())
            .fold(0.0, f64::max);
        let (lo, hi) = (config.offset.0 * size, config.offset.1 * size);
        let mut s1 = &s0 + random_offset(rng, o, lo, hi);
        let mut e1 = &e0 + random_offset(rng, o, lo, hi);
        if config.max_map_scale > 0.0 {
            let base = (&e0 - &s0).norm();
            let bounded = |s1: &DVector<f64>, e1: &DVector<f64>| {
                let scale = (e1 - s1).norm() / base;
                scale <= config.max_map_scale && scale * config.max_map_scale >= 1.0
            };
            for _ in 1..SETTING_DRAWS {
                if bounded(&s1, &e1) {
                    break;
                }
                s1 = &s0 + random_offset(rng, o, lo, hi);
                e1 = &e0 + random_offset(rng, o, lo, hi);
            }
        }
        let via = rng.random_bool(config.via_probability).then(|| {
            let u = rng.random_range(0.3..0.7);
            let mapped = shape::endpoint_map(anchor, (&s0, &e0), (&s1, &e1));
            let p = shape::at(&mapped, u) + random_offset(rng, o, 0.0, 0.12 * size);
            (u, p)
        });
        Setting {
            s0,
            e0,
            s1,
            e1,
            via,
            size,
        }
    }

    /// `path` mapped onto the new endpoints and through the via-point with a wide warp.
    fn map(&self, path: &DMatrix<f64>, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
        let n = path.ncols();
        let (ps, pe) = (path.column(0).into_owned(), path.column(n - 1).into_owned());
        let m = shape::endpoint_map(path, (&ps, &pe), (&self.s1, &self.e1));
        self.through_via(&m, rng.random_range(0.12..0.2))
    }

    fn through_via(&self, path: &DMatrix<f64>, sigma: f64) -> DMatrix<f64> {
        match &self.via {
            Some((u, p)) => shape::meet_via(path, *u, p, sigma),
            None => path.clone(),
        }
    }
}

const DISTORTIONS: [&str; 7] = [
    "flattened",
    "oversmoothed",
    "loop",
    "kink",
    "jitter",
    "stretched",
    "squashed",
];

/// Applies distortion `kind` at `severity` in `[0, 1]` to an adaptation `base`, then re-meets
/// the via-point widely so that constraints stay met and only the shape differs.
fn distort(
    kind: &str,
    severity: f64,
    base: &DMatrix<f64>,
    s: &Setting,
    rng: &mut ChaCha8Rng,
) -> DMatrix<f64> {
    let o = base.nrows();
    let sev = severity.clamp(0.0, 1.0);
    let out = match kind {
        "flattened" => shape::flatten(base, 0.9 * sev),
        "oversmoothed" => shape::oversmooth(base, 0.15 * sev),
        "loop" => shape::add_loop(
            base,
            rng.random_range(0.2..0.8),
            rng.random_range(0.08..0.2),
            0.3 * sev * s.size,
        ),
        "kink" => {
            let d = random_offset(rng, o, 0.4 * sev * s.size, 0.4 * sev * s.size + 1e-9);
            shape::bump(
                base,
                rng.random_range(0.15..0.85),
                rng.random_range(0.01..0.03),
                &d,
            )
        }
        "jitter" => shape::jitter(base, 0.05 * sev * s.size, rng),
        "stretched" => shape::stretch_across(base, 1.0 + 1.6 * sev),
        "squashed" => shape::stretch_across(base, 1.0 / (1.0 + 2.0 * sev)),
        other => unreachable!("unknown distortion {other}"),
    };
    s.through_via(&out, 0.15)
}

/// True with probability `fraction`, for an optional part of the recipe: the random stream is
/// only touched when `fraction > 0`, so recipes without that part keep their triplets.
fn optional_draw(rng: &mut ChaCha8Rng, fraction: f64) -> bool {
    fraction > 0.0 && rng.random_bool(fraction.min(1.0))
}

/// Demonstrations behind one GMR reference anchor (as in the letters' KMP experiments).
pub const GMR_DEMOS: usize = 5;

/// `Theta`s drawn log-uniformly per GMR run, to find where KMP loses its own reference.
const KMP_THETA_DRAWS: usize = 8;

/// One GMR reference of [`GMR_DEMOS`] consecutive demos of a letter.
struct GmrRun {
    /// The reference at [`lfd_core::gmr::DEFAULT_REFERENCE_POINTS`], as the KMP cases use.
    reference: lfd_core::gmr::Reference,
    /// Of [`KMP_THETA_DRAWS`] seeded draws, the `Theta`s at which KMP's reproduction of this
    /// reference misses by more than [`SHAPE_LOST`] (only when the recipe has KMP negatives).
    lost: Vec<lfd_core::Theta>,
}

/// Where a split's demonstrations come from.
#[derive(Clone, Debug, Default)]
pub enum DemoSource {
    /// The project's seeded handwriting: [`TripletConfig::demos_per_letter`] demos of each
    /// letter from [`TripletConfig::demo_seed`].
    #[default]
    Handwriting,
    /// Recorded demonstrations of each letter (`train letters --demos DIR`), at least two each.
    Recorded(BTreeMap<char, Vec<Trajectory>>),
}

struct Pools {
    demos: BTreeMap<char, Vec<Trajectory>>,
    /// GMR references of consecutive runs of [`GMR_DEMOS`] demos, per letter (only when the
    /// config asks for GMR anchors or KMP negatives); run `k` holds demos `k .. k + GMR_DEMOS`.
    runs: BTreeMap<char, Vec<GmrRun>>,
}

impl Pools {
    fn new(config: &TripletConfig, extra: &[char], source: &DemoSource) -> Result<Pools> {
        let mut demos = BTreeMap::new();
        for &c in config.letters.iter().chain(extra) {
            let d = match source {
                DemoSource::Handwriting => Handwriting::default().demos(
                    c,
                    config.demos_per_letter.max(2),
                    config.demo_seed,
                )?,
                DemoSource::Recorded(recorded) => match recorded.get(&c) {
                    Some(d) if d.len() >= 2 => d.clone(),
                    Some(d) => {
                        return Err(SiameseError::Invalid(format!(
                            "letter {c}: triplets need at least 2 demonstrations, {} given",
                            d.len()
                        )));
                    }
                    None => {
                        return Err(SiameseError::Invalid(format!(
                            "no recorded demonstrations of letter {c}"
                        )));
                    }
                },
            };
            demos.insert(c, d);
        }
        let mut runs = BTreeMap::new();
        if config.gmr_anchor_fraction > 0.0 || config.kmp_lost_fraction > 0.0 {
            for &c in &config.letters {
                let d: &Vec<Trajectory> = &demos[&c];
                let h = GMR_DEMOS.min(d.len());
                let references = (0..=(d.len() - h))
                    .map(|k| {
                        lfd_core::gmr::reference_from_demos(
                            &d[k..k + h],
                            &lfd_core::gmm::GmmConfig::default(),
                            lfd_core::gmr::DEFAULT_REFERENCE_POINTS,
                        )
                    })
                    .collect::<lfd_core::Result<Vec<_>>>()?;
                let lost: Vec<Vec<lfd_core::Theta>> = if config.kmp_lost_fraction > 0.0 {
                    references
                        .par_iter()
                        .enumerate()
                        .map(|(k, r)| {
                            let seed = config.seed ^ (u64::from(c) << 32) ^ k as u64;
                            kmp_lost_thetas(r, &mut ChaCha8Rng::seed_from_u64(seed))
                        })
                        .collect()
                } else {
                    vec![Vec::new(); references.len()]
                };
                let m = references
                    .into_iter()
                    .zip(lost)
                    .map(|(reference, lost)| GmrRun { reference, lost })
                    .collect();
                runs.insert(c, m);
            }
        }
        Ok(Pools { demos, runs })
    }
}

/// Generates a split from the project's handwriting. `other_letters` provides the "another
/// letter" negatives (usually all letters, so that held-out splits still see familiar
/// impostors).
pub fn generate(config: &TripletConfig, other_letters: &[char]) -> Result<TripletSet> {
    generate_from(config, other_letters, &DemoSource::Handwriting)
}

/// [`generate`] with the demonstrations taken from `source`.
pub fn generate_from(
    config: &TripletConfig,
    other_letters: &[char],
    source: &DemoSource,
) -> Result<TripletSet> {
    if config.letters.is_empty() || config.n_points < 8 {
        return Err(SiameseError::Invalid(
            "triplets need letters and at least 8 points".into(),
        ));
    }
    let pools = Pools::new(config, other_letters, source)?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut triplets = Vec::with_capacity(config.count);
    let mut deferred: Vec<KmpNegative> = Vec::new();
    let mut dim = 0;
    while triplets.len() < config.count {
        let letter = *config.letters.choose(&mut rng).expect("non-empty");
        let demos = &pools.demos[&letter];
        let i = rng.random_range(0..demos.len());
        let mut j = rng.random_range(0..demos.len() - 1);
        if j >= i {
            j += 1;
        }
        let runs = pools
            .runs
            .get(&letter)
            .map(Vec::as_slice)
            .unwrap_or_default();
        let (source, run) = if optional_draw(&mut rng, config.gmr_anchor_fraction) {
            let run = runs.choose(&mut rng).expect("at least one reference");
            (&run.reference.mean, Some(run))
        } else {
            // the run whose first demo is the anchor's, or the last one (it holds the anchor)
            (&demos[i], runs.get(i.min(runs.len().saturating_sub(1))))
        };
        let times = source.times().to_vec();
        let angle = if config.rotate {
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
        } else {
            0.0
        };
        let centre = source.positions().column_sum() / source.len() as f64;
        let prep = |t: &Trajectory| -> DMatrix<f64> {
            let r = t
                .resample(times.len())
                .map(|r| r.positions().clone())
                .unwrap_or_else(|_| t.positions().clone());
            shape::rotate(&r, &centre, angle)
        };
        let anchor = prep(source);
        let setting = Setting::draw(&anchor, config, &mut rng);
        let base = setting.map(&anchor, &mut rng);

        let dmp_input = DmpInput {
            demo: source,
            centre: &centre,
            angle,
            scaling: config.dmp_scaling,
        };
        let graded = rng.random_bool(config.graded_fraction);
        let dmp_pair = if graded && rng.random_bool(config.dmp_graded_fraction) {
            DmpFamily::new(&dmp_input).and_then(|f| f.graded_pair(&setting, &mut rng))
        } else {
            None
        };
        let (pos, pos_kind, neg, neg_kind): (DMatrix<f64>, &'static str, Negative, &'static str) =
            if let Some((p, n)) = dmp_pair {
                (p, DMP_MILDER, Negative::Path(n), "graded_dmp")
            } else if graded && optional_draw(&mut rng, config.blend_graded_fraction) {
                let good = setting.through_via(&base, 0.15);
                let (failure, kind) = negative(
                    &base, &anchor, &setting, letter, &pools, &prep, &dmp_input, config, &mut rng,
                );
                let a = rng.random_range(0.0..0.45);
                let b = rng.random_range((a + 0.35)..1.0);
                let blend = |w: f64| &good + (&failure - &good) * w;
                (
                    blend(a),
                    GRADED_MILDER,
                    Negative::Path(blend(b)),
                    blend_kind(kind),
                )
            } else if graded {
                let kind = *DISTORTIONS.choose(&mut rng).expect("non-empty");
                let a = rng.random_range(0.0..0.45);
                let b = rng.random_range((a + 0.35)..1.0);
                let mut r2 = rng.clone();
                let p = distort(kind, a, &base, &setting, &mut rng);
                // the same random placement at both severities
                let n = distort(kind, b, &base, &setting, &mut r2);
                (p, GRADED_MILDER, Negative::Path(n), graded_kind(kind))
            } else {
                let kind = if optional_draw(&mut rng, config.endpoint_warp_fraction) {
                    3
                } else {
                    rng.random_range(0..3)
                };
                let (p, pk) = match kind {
                    0 => (
                        shape::time_warp(&base, rng.random_range(-0.15..0.15)),
                        "mapped_demo",
                    ),
                    1 => (setting.map(&prep(&demos[j]), &mut rng), "other_demo"),
                    3 => {
                        // wide tapers (the abrupt negatives jump within 1–12 % of the time)
                        let p = shape::snap_from_start(
                            &anchor,
                            &setting.s1,
                            rng.random_range(0.35..0.7),
                        );
                        let p = shape::snap_to_end(&p, &setting.e1, rng.random_range(0.35..0.7));
                        (setting.through_via(&p, 0.15), "endpoint_warp")
                    }
                    _ => {
                        let w = shape::low_frequency_warp(&base, 0.03 * setting.size, &mut rng);
                        (setting.through_via(&w, 0.15), "low_frequency_warp")
                    }
                };
                let lost_theta = match run {
                    Some(r) if optional_draw(&mut rng, config.kmp_lost_fraction) => {
                        r.lost.choose(&mut rng).copied()
                    }
                    _ => None,
                };
                if let (Some(run), Some(theta)) = (run, lost_theta) {
                    (p, pk, Negative::Kmp(run, theta), "kmp_shape_lost")
                } else {
                    let (n, nk) = negative(
                        &base, &anchor, &setting, letter, &pools, &prep, &dmp_input, config,
                        &mut rng,
                    );
                    (p, pk, Negative::Path(n), nk)
                }
            };
        let demo_traj = Trajectory::from_positions(times.clone(), anchor.clone())?;
        let frame = DemoFrame::new(&demo_traj, config.frame)?
            .with_accelerations(config.acceleration_weight);
        let enc = |p: DMatrix<f64>| -> Result<Vec<f32>> {
            let t = Trajectory::from_positions(times.clone(), p)?;
            frame.encode(&t, config.n_points)
        };
        dim = anchor.nrows();
        let negative = match neg {
            Negative::Path(n) => enc(n)?,
            Negative::Kmp(run, theta) => {
                let at = (&centre, angle);
                let job =
                    KmpNegative::new(triplets.len(), run, theta, &setting, at, &times, &frame);
                deferred.push(job);
                Vec::new()
            }
        };
        triplets.push(Triplet {
            anchor: frame.encode(&demo_traj, config.n_points)?,
            positive: enc(pos)?,
            negative,
            positive_kind: pos_kind,
            negative_kind: neg_kind,
            letter,
        });
    }
    let encoded = deferred
        .par_iter()
        .map(|job| job.encode(config.n_points))
        .collect::<Result<Vec<_>>>()?;
    for (job, negative) in deferred.iter().zip(encoded) {
        triplets[job.index].negative = negative;
    }
    Ok(TripletSet {
        triplets,
        n_points: config.n_points,
        dim,
        frame: config.frame,
    })
}

/// The unrotated demonstration a triplet's anchor was made from, and its rotation.
struct DmpInput<'a> {
    demo: &'a Trajectory,
    centre: &'a DVector<f64>,
    angle: f64,
    scaling: lfd_core::ForcingScaling,
}

/// A point of a triplet rotated by `angle` about `centre`, back in the demo's own frame.
fn unrotate(p: &DVector<f64>, centre: &DVector<f64>, angle: f64) -> DVector<f64> {
    let m = DMatrix::from_column_slice(p.len(), 1, p.as_slice());
    shape::rotate(&m, centre, -angle).column(0).into_owned()
}

impl DmpInput<'_> {
    /// A point of the rotated triplet back in the demo's own frame.
    fn unrotate(&self, p: &DVector<f64>) -> DVector<f64> {
        unrotate(p, self.centre, self.angle)
    }
}

/// A `Theta` drawn log-uniformly over `bounds`.
fn log_uniform_theta(bounds: &lfd_core::ThetaBounds, rng: &mut ChaCha8Rng) -> lfd_core::Theta {
    let draw =
        |rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)| rng.random_range(lo.ln()..hi.ln()).exp();
    lfd_core::Theta::new(draw(rng, bounds.k_h), draw(rng, bounds.lambda))
}

/// RMS distance, as a fraction of the demo's RMS radius, by which a GP-DMP at some `Theta` may
/// miss its own demonstration (reproduced with the demo's own start and goal) and still count
/// as carrying the demo's shape; a `dmp_shape_lost` negative misses by more.
const SHAPE_LOST: f64 = 0.15;

/// A graded DMP pair needs the negative's reproduction error at least this many times the
/// positive's, and at least [`GRADED_DMP_GAP`] above it.
const GRADED_DMP_RATIO: f64 = 2.0;
/// See [`GRADED_DMP_RATIO`] (a fraction of the demo's RMS radius).
const GRADED_DMP_GAP: f64 = 0.02;

/// The GP-DMP of a triplet's demonstration, as a family of adaptations indexed by `Theta`.
///
/// Its labels come from how well the primitive at a `Theta` reproduces *its own demonstration*
/// (with the demo's own start and goal: a property of the fitted primitive, the "DMP
/// reproduction" of the crate README), never from comparing an adapted sample with the demo.
struct DmpFamily<'a> {
    input: &'a DmpInput<'a>,
    dmp: lfd_core::GpDmp,
    radius: f64,
}

impl<'a> DmpFamily<'a> {
    fn new(input: &'a DmpInput<'a>) -> Option<Self> {
        let dmp = lfd_core::GpDmp::fit_scaled(input.demo, input.scaling).ok()?;
        let radius = input.demo.rms_radius();
        (radius > 0.0).then_some(DmpFamily { input, dmp, radius })
    }

    /// A `Theta` drawn log-uniformly over the primitive's bounds.
    fn draw(&self, rng: &mut ChaCha8Rng) -> lfd_core::Theta {
        log_uniform_theta(&self.dmp.bounds(), rng)
    }

    /// RMS distance between the demo and its own reproduction at `theta`, over the RMS radius.
    fn reproduction_error(&self, theta: lfd_core::Theta) -> Option<f64> {
        let demo = self.input.demo.positions();
        let n = demo.ncols();
        let (start, goal) = (demo.column(0).into_owned(), demo.column(n - 1).into_owned());
        let reproduced = self.dmp.adapt(theta, &start, &goal).ok()?;
        let q = reproduced.positions();
        if q.shape() != demo.shape() {
            return None;
        }
        let e = ((q - demo).norm_squared() / n as f64).sqrt() / self.radius;
        e.is_finite().then_some(e)
    }

    /// The primitive at `theta` adapted to the setting's endpoints (and warped through its via).
    fn adapted(&self, theta: lfd_core::Theta, s: &Setting) -> Option<DMatrix<f64>> {
        let input = self.input;
        let adapted = self
            .dmp
            .adapt(theta, &input.unrotate(&s.s1), &input.unrotate(&s.e1))
            .ok()?;
        let path = shape::rotate(adapted.positions(), input.centre, input.angle);
        Some(s.through_via(&path, 0.15))
    }

    /// The DMP's own failure: an adaptation at a `Theta` whose reproduction of the demo misses
    /// by more than [`SHAPE_LOST`] (averaged away by a large `lambda`, smoothed away by a small
    /// `k_h`). `None` if no draw qualifies.
    fn shape_lost(&self, s: &Setting, rng: &mut ChaCha8Rng) -> Option<DMatrix<f64>> {
        for _ in 0..6 {
            let theta = self.draw(rng);
            if self.reproduction_error(theta)? > SHAPE_LOST {
                return self.adapted(theta, s);
            }
        }
        None
    }

    /// Two adaptations to the same setting at two `Theta`s, the one that reproduces the demo
    /// better first; only where the other misses clearly more (ratio and gap above).
    fn graded_pair(
        &self,
        s: &Setting,
        rng: &mut ChaCha8Rng,
    ) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
        for _ in 0..6 {
            let (a, b) = (self.draw(rng), self.draw(rng));
            let (ea, eb) = (self.reproduction_error(a)?, self.reproduction_error(b)?);
            let ((better, e_better), (worse, e_worse)) = if ea <= eb {
                ((a, ea), (b, eb))
            } else {
                ((b, eb), (a, ea))
            };
            if e_worse >= GRADED_DMP_RATIO * e_better && e_worse - e_better >= GRADED_DMP_GAP {
                return Some((self.adapted(better, s)?, self.adapted(worse, s)?));
            }
        }
        None
    }
}

/// RMS distance between `reference`'s mean and KMP's reproduction of it at `theta` (pinned at
/// the reference's own start and end), over the mean's RMS radius.
///
/// As with [`DmpFamily`], this is a property of the primitive at a `Theta` (a large `lambda`
/// pulls the reference toward KMP's zero prior mean, a small `k_h` smooths it away), never a
/// comparison of an adapted sample with the demo.
fn kmp_reproduction_error(
    reference: &lfd_core::gmr::Reference,
    theta: lfd_core::Theta,
) -> Option<f64> {
    let mean = &reference.mean;
    let own_points = lfd_core::Constraints::start_end(mean.start(), mean.end());
    let own = lfd_core::kmp::Kmp::new(reference, &own_points, Default::default()).ok()?;
    let reproduced = own.predict(theta).ok()?;
    let (q, m) = (reproduced.positions(), mean.positions());
    if q.shape() != m.shape() {
        return None;
    }
    let e = ((q - m).norm_squared() / m.ncols() as f64).sqrt() / mean.rms_radius();
    e.is_finite().then_some(e)
}

/// The `Theta`s, of [`KMP_THETA_DRAWS`] log-uniform draws, at which KMP loses `reference`.
fn kmp_lost_thetas(
    reference: &lfd_core::gmr::Reference,
    rng: &mut ChaCha8Rng,
) -> Vec<lfd_core::Theta> {
    (0..KMP_THETA_DRAWS)
        .map(|_| log_uniform_theta(&lfd_core::ThetaBounds::DEFAULT, rng))
        .filter(|&t| kmp_reproduction_error(reference, t).is_some_and(|e| e > SHAPE_LOST))
        .collect()
}

/// A triplet's negative as drawn: a path, or KMP on a GMR run at a `Theta`, solved later as a
/// [`KmpNegative`].
enum Negative<'a> {
    Path(DMatrix<f64>),
    Kmp(&'a GmrRun, lfd_core::Theta),
}

/// A `kmp_shape_lost` negative still to be computed: KMP solves are the slow part of a split,
/// so they run in parallel after the (sequential, seeded) draws.
struct KmpNegative<'a> {
    /// Index of its triplet.
    index: usize,
    reference: &'a lfd_core::gmr::Reference,
    theta: lfd_core::Theta,
    /// The setting's desired points in the reference's (unrotated) frame.
    points: lfd_core::Constraints,
    centre: DVector<f64>,
    angle: f64,
    /// The triplet's times and frame, to encode the result like the other members.
    times: Vec<f64>,
    frame: DemoFrame,
}

impl<'a> KmpNegative<'a> {
    fn new(
        index: usize,
        run: &'a GmrRun,
        theta: lfd_core::Theta,
        s: &Setting,
        (centre, angle): (&DVector<f64>, f64),
        times: &[f64],
        frame: &DemoFrame,
    ) -> Self {
        let mean = &run.reference.mean;
        let via = s.via.iter().map(|(u, p)| lfd_core::ViaPoint {
            t: mean.start_time() + u * mean.duration(),
            point: lfd_core::Waypoint::position(unrotate(p, centre, angle)),
        });
        let points = lfd_core::Constraints {
            start: Some(lfd_core::Waypoint::position(unrotate(&s.s1, centre, angle))),
            via: via.collect(),
            end: Some(lfd_core::Waypoint::position(unrotate(&s.e1, centre, angle))),
        };
        KmpNegative {
            index,
            reference: &run.reference,
            theta,
            points,
            centre: centre.clone(),
            angle,
            times: times.to_vec(),
            frame: frame.clone(),
        }
    }

    /// KMP at `theta` through the desired points, rotated like the triplet, at the triplet's
    /// times.
    fn path(&self) -> Result<DMatrix<f64>> {
        let kmp = lfd_core::kmp::Kmp::new(self.reference, &self.points, Default::default())?;
        let adapted = kmp.predict(self.theta)?.resample(self.times.len())?;
        Ok(shape::rotate(adapted.positions(), &self.centre, self.angle))
    }

    fn encode(&self, n_points: usize) -> Result<Vec<f32>> {
        let t = Trajectory::from_positions(self.times.clone(), self.path()?)?;
        self.frame.encode(&t, n_points)
    }
}

fn graded_kind(kind: &str) -> &'static str {
    match kind {
        "flattened" => "graded_flattened",
        "oversmoothed" => "graded_oversmoothed",
        "loop" => "graded_loop",
        "kink" => "graded_kink",
        "jitter" => "graded_jitter",
        "stretched" => "graded_stretched",
        _ => "graded_squashed",
    }
}

/// Negative kind of a graded blend toward a plain negative of `kind`.
fn blend_kind(kind: &str) -> &'static str {
    match kind {
        "other_letter" => "blend_other_letter",
        "abrupt_end" => "blend_abrupt_end",
        "abrupt_start" => "blend_abrupt_start",
        "narrow_via" => "blend_narrow_via",
        "spiked_points" => "blend_spiked_points",
        "dmp_shape_lost" => "blend_dmp_shape_lost",
        "shrunk" => "blend_shrunk",
        _ => "blend_distortion",
    }
}

#[allow(clippy::too_many_arguments)]
fn negative(
    base: &DMatrix<f64>,
    anchor: &DMatrix<f64>,
    s: &Setting,
    letter: char,
    pools: &Pools,
    prep: &dyn Fn(&Trajectory) -> DMatrix<f64>,
    dmp_input: &DmpInput,
    config: &TripletConfig,
    rng: &mut ChaCha8Rng,
) -> (DMatrix<f64>, &'static str) {
    while optional_draw(rng, config.shrunk_fraction) {
        let o = anchor.nrows();
        let centre =
            anchor.column_sum() / anchor.ncols() as f64 + random_offset(rng, o, 0.0, 0.5 * s.size);
        let shrunk = shape::shrink_toward(anchor, &centre, rng.random_range(0.4..0.8));
        let n = shrunk.ncols();
        // where the shrunk letter's ends already sit near the new ones it is close to a
        // similarity map (a positive), not this failure
        let correction = (&s.s1 - shrunk.column(0))
            .norm()
            .max((&s.e1 - shrunk.column(n - 1)).norm());
        if correction >= 0.15 * s.size {
            let pinned = shape::repin(&shrunk, &s.s1, &s.e1);
            return (s.through_via(&pinned, 0.15), "shrunk");
        }
    }
    loop {
        match rng.random_range(0..13) {
            0 | 1 => {
                let others: Vec<char> = pools
                    .demos
                    .keys()
                    .copied()
                    .filter(|&c| c != letter)
                    .collect();
                if let Some(&c) = others.choose(rng) {
                    let d = &pools.demos[&c];
                    let pick = &d[rng.random_range(0..d.len())];
                    return (s.map(&prep(pick), rng), "other_letter");
                }
            }
            2 => {
                // the demo moved rigidly to one new endpoint, the other met by an abrupt jump
                // (KMP with a narrow kernel fails like this)
                let frac = rng.random_range(0.01..0.12);
                if rng.random_bool(0.5) {
                    let translated_end = &s.e0 + (&s.s1 - &s.s0);
                    if (&translated_end - &s.e1).norm() < 0.08 * s.size {
                        continue;
                    }
                    let reached =
                        shape::endpoint_map(anchor, (&s.s0, &s.e0), (&s.s1, &translated_end));
                    let reached = s.through_via(&reached, 0.15);
                    return (shape::snap_to_end(&reached, &s.e1, frac), "abrupt_end");
                }
                let translated_start = &s.s0 + (&s.e1 - &s.e0);
                if (&translated_start - &s.s1).norm() < 0.08 * s.size {
                    continue;
                }
                let reached =
                    shape::endpoint_map(anchor, (&s.s0, &s.e0), (&translated_start, &s.e1));
                let reached = s.through_via(&reached, 0.15);
                return (
                    shape::snap_from_start(&reached, &s.s1, frac),
                    "abrupt_start",
                );
            }
            12 => {
                if let Some(p) = DmpFamily::new(dmp_input).and_then(|f| f.shape_lost(s, rng)) {
                    return (p, "dmp_shape_lost");
                }
            }
            11 => {
                // the demo's shape kept as it is, every desired point reached by a spike one to
                // a few samples wide (KMP with a very narrow kernel)
                let w = rng.random_range(0.004..0.02);
                let mut p = shape::snap_from_start(anchor, &s.s1, w);
                p = shape::snap_to_end(&p, &s.e1, w);
                if let Some((u, target)) = &s.via {
                    p = shape::meet_via(&p, *u, target, w / 2.0);
                }
                if (&s.s1 - &s.s0).norm().max((&s.e1 - &s.e0).norm()) < 0.05 * s.size {
                    continue;
                }
                return (p, "spiked_points");
            }
            3 if s.via.is_some() => {
                // the via-point met by a narrow warp: a kink at the via
                let n = anchor.ncols();
                let (ps, pe) = (
                    anchor.column(0).into_owned(),
                    anchor.column(n - 1).into_owned(),
                );
                let m = shape::endpoint_map(anchor, (&ps, &pe), (&s.s1, &s.e1));
                let (u, p) = s.via.as_ref().expect("checked");
                if (shape::at(&m, *u) - p).norm() < 0.08 * s.size {
                    continue;
                }
                return (
                    shape::meet_via(&m, *u, p, rng.random_range(0.01..0.03)),
                    "narrow_via",
                );
            }
            k => {
                let kind = DISTORTIONS[(k - 3) % DISTORTIONS.len()];
                let sev = rng.random_range(0.35..1.0);
                let name = match kind {
                    "flattened" => "flattened",
                    "oversmoothed" => "oversmoothed",
                    "loop" => "loop",
                    "kink" => "kink",
                    "jitter" => "jitter",
                    "stretched" => "stretched",
                    _ => "squashed",
                };
                return (distort(kind, sev, base, s, rng), name);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kmp_negatives_are_labelled_by_kmp_s_own_reproduction_and_meet_the_desired_points() {
        let demos = Handwriting::default().demos('B', 10, 1000).unwrap();
        let reference = lfd_core::gmr::reference_from_demos(
            &demos[..GMR_DEMOS],
            &Default::default(),
            lfd_core::gmr::DEFAULT_REFERENCE_POINTS,
        )
        .unwrap();
        // a narrow kernel with a tiny lambda interpolates the reference; a wide kernel with a
        // large lambda pulls it toward the zero prior mean
        let kept = kmp_reproduction_error(&reference, lfd_core::Theta::new(1e6, 1e-6)).unwrap();
        let lost = kmp_reproduction_error(&reference, lfd_core::Theta::new(1.0, 1e3)).unwrap();
        assert!(kept < SHAPE_LOST && lost > SHAPE_LOST, "{kept} vs {lost}");
        let run = GmrRun {
            lost: kmp_lost_thetas(&reference, &mut ChaCha8Rng::seed_from_u64(1)),
            reference,
        };
        assert!(!run.lost.is_empty());

        let mean = run.reference.mean.positions().clone();
        let (centre, angle) = (mean.column_sum() / mean.ncols() as f64, 0.7);
        let anchor = shape::rotate(&mean, &centre, angle);
        let times = run.reference.mean.times().to_vec();
        let demo = Trajectory::from_positions(times.clone(), anchor.clone()).unwrap();
        let frame = DemoFrame::new(&demo, FrameKind::Demo).unwrap();
        let config = TripletConfig::letters(&['B'], 1, 0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for k in 0..4 {
            let s = Setting::draw(&anchor, &config, &mut rng);
            let theta = run.lost[k % run.lost.len()];
            let job = KmpNegative::new(0, &run, theta, &s, (&centre, angle), &times, &frame);
            let p = job.path().unwrap();
            let n = p.ncols();
            let tol = 1e-3 * s.size;
            assert!((p.column(0) - &s.s1).norm() < tol, "start");
            assert!((p.column(n - 1) - &s.e1).norm() < tol, "end");
            if let Some((u, target)) = &s.via {
                assert!((shape::at(&p, *u) - target).norm() < 0.02 * s.size, "via");
            }
            assert_eq!(job.encode(100).unwrap().len(), 4 * 100);
        }
    }

    #[test]
    fn a_bounded_map_scale_redraws_endpoints_that_would_rescale_the_letter() {
        let scale_of = |s: &Setting| (&s.e1 - &s.s1).norm() / (&s.e0 - &s.s0).norm();
        for letter in ['B', 'O'] {
            let demo = Handwriting::default().demos(letter, 1, 1000).unwrap();
            let anchor = demo[0].positions().clone();
            let mut config = TripletConfig::letters(&[letter], 1, 0);
            let within = |config: &TripletConfig| {
                let mut rng = ChaCha8Rng::seed_from_u64(2);
                (0..200)
                    .filter(|_| {
                        let scale = scale_of(&Setting::draw(&anchor, config, &mut rng));
                        (1.0 / 1.5..=1.5).contains(&scale)
                    })
                    .count()
            };
            let free = within(&config);
            config.max_map_scale = 1.5;
            let bounded = within(&config);
            // a short start–end baseline: most free draws rescale the letter by more
            assert!(
                free < 120 && bounded >= 198,
                "{letter}: {free} vs {bounded} of 200"
            );
        }
    }
}

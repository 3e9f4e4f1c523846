//! Triplets `<demo, positive, negative>` for the letter-writing task, labelled by how each
//! sample was *generated* (see the crate README for the full list). No score of any kind is
//! used to decide a label.

mod config;
mod distortion;
mod dmp;
mod kind;
mod kmp;
mod negative;
mod set;
mod setting;
mod source;

use lfd_core::Trajectory;
use nalgebra::DMatrix;
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

pub use config::TripletConfig;
use config::optional_draw;
pub use distortion::Distortion;
use distortion::distort;
use dmp::{DmpFamily, DmpInput};
pub use kind::{Failure, NegativeKind, PositiveKind};
use kmp::{KmpNegative, Negative};
use negative::negative;
pub use set::{Triplet, TripletSet};
pub use setting::SETTING_DRAWS;
use setting::Setting;
use source::Pools;
pub use source::{DemoSource, GMR_DEMOS};

use crate::error::{Result, SiameseError};
use crate::frame::DemoFrame;
use crate::shape;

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
        let (pos, pos_kind, neg, neg_kind): (DMatrix<f64>, PositiveKind, Negative, NegativeKind) =
            if let Some((p, n)) = dmp_pair {
                (
                    p,
                    PositiveKind::DmpMilder,
                    Negative::Path(n),
                    NegativeKind::GradedDmp,
                )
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
                    PositiveKind::GradedMilder,
                    Negative::Path(blend(b)),
                    NegativeKind::Blend(kind),
                )
            } else if graded {
                let kind = *Distortion::ALL.choose(&mut rng).expect("non-empty");
                let a = rng.random_range(0.0..0.45);
                let b = rng.random_range((a + 0.35)..1.0);
                let mut r2 = rng.clone();
                let p = distort(kind, a, &base, &setting, &mut rng);
                // the same random placement at both severities
                let n = distort(kind, b, &base, &setting, &mut r2);
                (
                    p,
                    PositiveKind::GradedMilder,
                    Negative::Path(n),
                    NegativeKind::Graded(kind),
                )
            } else {
                let kind = if optional_draw(&mut rng, config.endpoint_warp_fraction) {
                    3
                } else {
                    rng.random_range(0..3)
                };
                let (p, pk) = match kind {
                    0 => (
                        shape::time_warp(&base, rng.random_range(-0.15..0.15)),
                        PositiveKind::MappedDemo,
                    ),
                    1 => (
                        setting.map(&prep(&demos[j]), &mut rng),
                        PositiveKind::OtherDemo,
                    ),
                    3 => {
                        // wide tapers (the abrupt negatives jump within 1–12 % of the time)
                        let p = shape::snap_from_start(
                            &anchor,
                            &setting.s1,
                            rng.random_range(0.35..0.7),
                        );
                        let p = shape::snap_to_end(&p, &setting.e1, rng.random_range(0.35..0.7));
                        (setting.through_via(&p, 0.15), PositiveKind::EndpointWarp)
                    }
                    _ => {
                        let w = shape::low_frequency_warp(&base, 0.03 * setting.size, &mut rng);
                        (
                            setting.through_via(&w, 0.15),
                            PositiveKind::LowFrequencyWarp,
                        )
                    }
                };
                let lost_theta = match run {
                    Some(r) if optional_draw(&mut rng, config.kmp_lost_fraction) => {
                        r.lost.choose(&mut rng).copied()
                    }
                    _ => None,
                };
                let collapse_theta = match run {
                    Some(_) if optional_draw(&mut rng, config.kmp_collapse_fraction) => {
                        Some(kmp::KMP_COLLAPSE.sample_log_uniform(&mut rng))
                    }
                    _ => None,
                };
                if let (Some(run), Some(theta)) = (run, lost_theta) {
                    (
                        p,
                        pk,
                        Negative::Kmp(run, theta),
                        NegativeKind::Plain(Failure::KmpShapeLost),
                    )
                } else if let (Some(run), Some(theta)) = (run, collapse_theta) {
                    (
                        p,
                        pk,
                        Negative::Kmp(run, theta),
                        NegativeKind::Plain(Failure::KmpCollapse),
                    )
                } else {
                    let (n, nk) = negative(
                        &base, &anchor, &setting, letter, &pools, &prep, &dmp_input, config,
                        &mut rng,
                    );
                    (p, pk, Negative::Path(n), NegativeKind::Plain(nk))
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

#[cfg(test)]
mod tests {
    use lfd_core::letters::Handwriting;

    use super::dmp::SHAPE_LOST;
    use super::kmp::{GmrRun, kmp_lost_thetas, kmp_reproduction_error};
    use super::*;
    use crate::frame::FrameKind;

    /// The collapse corner's label holds by construction: every draw of it loses the letter's
    /// own reference by more than the shape-lost threshold, for letters of different shapes.
    #[test]
    fn every_collapse_theta_loses_the_reference() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for letter in ['B', 'C', 'S', 'W'] {
            let demos = Handwriting::default().demos(letter, 10, 1000).unwrap();
            let reference = lfd_core::gmr::reference_from_demos(
                &demos[..GMR_DEMOS],
                &Default::default(),
                lfd_core::gmr::DEFAULT_REFERENCE_POINTS,
            )
            .unwrap();
            for _ in 0..8 {
                let theta = super::kmp::KMP_COLLAPSE.sample_log_uniform(&mut rng);
                let e = kmp_reproduction_error(&reference, theta).unwrap();
                assert!(e > SHAPE_LOST, "{letter} at {theta:?}: {e}");
            }
        }
    }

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

//! Where a split's demonstrations come from, and the pools of demonstrations and GMR runs drawn
//! from.

use std::collections::BTreeMap;

use lfd_core::Trajectory;
use lfd_core::letters::Handwriting;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::config::TripletConfig;
use super::kmp::{GmrRun, kmp_lost_thetas};
use crate::error::{Result, SiameseError};

/// Demonstrations behind one GMR reference anchor (as in the letters' KMP experiments).
pub const GMR_DEMOS: usize = 5;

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

pub(crate) struct Pools {
    pub(crate) demos: BTreeMap<char, Vec<Trajectory>>,
    /// GMR references of consecutive runs of [`GMR_DEMOS`] demos, per letter (only when the
    /// config asks for GMR anchors or KMP negatives); run `k` holds demos `k .. k + GMR_DEMOS`.
    pub(crate) runs: BTreeMap<char, Vec<GmrRun>>,
}

impl Pools {
    pub(crate) fn new(
        config: &TripletConfig,
        extra: &[char],
        source: &DemoSource,
    ) -> Result<Pools> {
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
        if config.gmr_anchor_fraction > 0.0
            || config.kmp_lost_fraction > 0.0
            || config.kmp_collapse_fraction > 0.0
        {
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

//! Physics-labelled triplets for a task-specific encoder: `<demo, an adaptation that succeeded
//! in simulation, one that failed under the same constraints>`. The label is what the contacts
//! did, not how the sample was drawn; both members of a pair share their setting, so the encoder
//! can only tell them apart by what made one of them work.

use lfd_core::Trajectory;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use siamese::triplets::{NegativeKind, PositiveKind};
use siamese::{DemoFrame, Triplet, TripletSet};

use crate::error::{HarnessError, Result};

/// One adaptation executed in physics.
#[derive(Clone, Debug)]
pub struct LabelledRun {
    /// Index of the setting (the constraints) it was adapted to.
    pub setting: usize,
    /// The executed trajectory.
    pub adapted: Trajectory,
    /// Whether the task succeeded.
    pub success: bool,
    /// The outcome class (`success`, `rim_contact`, `lost_contact` …).
    pub class: &'static str,
}

/// Every (succeeded, failed) pair of a setting, at most `per_setting` of them (a seeded
/// choice), encoded in the demo's frame at `n_points`. `task` tags the triplets (`letter`).
pub fn triplets(
    demo: &Trajectory,
    runs: &[LabelledRun],
    n_points: usize,
    per_setting: usize,
    task: char,
    seed: u64,
) -> Result<TripletSet> {
    let frame = DemoFrame::of(demo)?;
    let anchor = frame.encode(demo, n_points)?;
    let mut settings: Vec<usize> = runs.iter().map(|r| r.setting).collect();
    settings.sort_unstable();
    settings.dedup();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for s in settings {
        let good: Vec<&LabelledRun> = runs
            .iter()
            .filter(|r| r.setting == s && r.success)
            .collect();
        let bad: Vec<&LabelledRun> = runs
            .iter()
            .filter(|r| r.setting == s && !r.success)
            .collect();
        let mut pairs: Vec<(usize, usize)> = (0..good.len())
            .flat_map(|g| (0..bad.len()).map(move |b| (g, b)))
            .collect();
        pairs.shuffle(&mut rng);
        pairs.truncate(per_setting);
        for (g, b) in pairs {
            out.push(Triplet {
                anchor: anchor.clone(),
                positive: frame.encode(&good[g].adapted, n_points)?,
                negative: frame.encode(&bad[b].adapted, n_points)?,
                positive_kind: PositiveKind::PhysicsSuccess,
                negative_kind: NegativeKind::Physics(bad[b].class),
                letter: task,
            });
        }
    }
    if out.is_empty() {
        return Err(HarnessError::Invalid(
            "no setting had both a success and a failure: no physics-labelled triplets; \
             draw more settings or more Theta per setting"
                .into(),
        ));
    }
    Ok(TripletSet {
        triplets: out,
        n_points,
        dim: demo.dim(),
        frame: siamese::FrameKind::Demo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn path(offset: f64) -> Trajectory {
        let times: Vec<f64> = (0..50).map(|k| k as f64 * 0.02).collect();
        let p = DMatrix::from_fn(3, 50, |d, k| (k as f64 * 0.1 + d as f64).sin() + offset);
        Trajectory::from_positions(times, p).unwrap()
    }

    fn run(setting: usize, success: bool, offset: f64) -> LabelledRun {
        LabelledRun {
            setting,
            adapted: path(offset),
            success,
            class: if success { "success" } else { "rim_contact" },
        }
    }

    #[test]
    fn pairs_come_from_one_setting_and_respect_the_cap() {
        let demo = path(0.0);
        let runs = vec![
            run(0, true, 0.1),
            run(0, true, 0.2),
            run(0, false, 0.5),
            run(0, false, 0.6),
            run(0, false, 0.7),
            // only successes: no pair
            run(1, true, 0.3),
            // one of each
            run(2, true, 0.05),
            run(2, false, 0.9),
        ];
        let set = triplets(&demo, &runs, 20, 4, 'p', 0).unwrap();
        // setting 0: 2 x 3 = 6 pairs capped at 4; setting 2: 1
        assert_eq!(set.triplets.len(), 5);
        let frame = DemoFrame::of(&demo).unwrap();
        let enc = |t: &Trajectory| frame.encode(t, 20).unwrap();
        let successes: Vec<Vec<f32>> = [0.1, 0.2, 0.05].iter().map(|&o| enc(&path(o))).collect();
        let failures: Vec<Vec<f32>> = [0.5, 0.6, 0.7, 0.9]
            .iter()
            .map(|&o| enc(&path(o)))
            .collect();
        for t in &set.triplets {
            assert_eq!(t.anchor, enc(&demo));
            assert!(successes.contains(&t.positive));
            assert!(failures.contains(&t.negative));
            assert_eq!(t.negative_kind, NegativeKind::Physics("rim_contact"));
        }
        // the same seed picks the same pairs
        assert_eq!(
            set.hash(),
            triplets(&demo, &runs, 20, 4, 'p', 0).unwrap().hash()
        );
        // no setting with both outcomes: a clear error
        assert!(triplets(&demo, &runs[5..6], 20, 4, 'p', 0).is_err());
    }
}

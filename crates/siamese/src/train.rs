//! Training with the triplet loss `Σ max(0, margin + ||S(a) - S(p)|| - ||S(a) - S(n)||)`,
//! AdamW, seeded shuffling, early stopping on validation triplet accuracy (the best epoch's
//! weights are kept).

use candle_core::{D, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::encoder::Encoder;
use crate::error::Result;
use crate::triplets::{Triplet, TripletSet};

/// Optimiser and schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Upper bound on epochs.
    pub epochs: usize,
    /// Triplets per step (the paper: 200).
    pub batch: usize,
    /// Peak AdamW learning rate; it follows a cosine from this down to 5 % over `epochs`.
    pub learning_rate: f64,
    /// Triplet-loss margin (the paper: 0.5).
    pub margin: f64,
    /// Stop after this many epochs without a better validation accuracy.
    pub patience: usize,
    /// Seed of the shuffling.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 20,
            batch: 200,
            learning_rate: 5e-4,
            margin: 0.5,
            patience: 5,
            seed: 0,
        }
    }
}

/// What one epoch gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochReport {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Training triplet accuracy (on a fixed subset).
    pub train_accuracy: f64,
    /// Validation triplet accuracy.
    pub validation_accuracy: f64,
}

/// Progress events for a caller's progress bar.
pub enum Progress<'a> {
    /// A step finished: (step within the epoch, steps per epoch).
    Step(usize, usize),
    /// An epoch finished.
    Epoch(&'a EpochReport),
}

/// Embedding-distance gaps `d(a, n) - d(a, p)` of every triplet (positive means correct).
pub fn gaps(encoder: &Encoder, set: &[Triplet]) -> Result<Vec<f64>> {
    let mut out = Vec::with_capacity(set.len());
    for chunk in set.chunks(500) {
        let (dp, dn) = distances(encoder, chunk)?;
        let dp = dp.to_vec1::<f32>()?;
        let dn = dn.to_vec1::<f32>()?;
        out.extend(dp.iter().zip(&dn).map(|(p, n)| (*n - *p) as f64));
    }
    Ok(out)
}

/// Fraction of triplets whose positive is closer to the anchor than the negative.
pub fn accuracy(encoder: &Encoder, set: &[Triplet]) -> Result<f64> {
    let g = gaps(encoder, set)?;
    Ok(g.iter().filter(|&&x| x > 0.0).count() as f64 / g.len().max(1) as f64)
}

fn distances(encoder: &Encoder, chunk: &[Triplet]) -> Result<(Tensor, Tensor)> {
    let b = chunk.len();
    let inputs: Vec<&[f32]> = chunk
        .iter()
        .map(|t| t.anchor.as_slice())
        .chain(chunk.iter().map(|t| t.positive.as_slice()))
        .chain(chunk.iter().map(|t| t.negative.as_slice()))
        .collect();
    let e = encoder.forward(&encoder.batch(&inputs)?)?;
    let (a, p, n) = (
        e.narrow(0, 0, b)?,
        e.narrow(0, b, b)?,
        e.narrow(0, 2 * b, b)?,
    );
    let dist = |x: &Tensor, y: &Tensor| -> Result<Tensor> {
        Ok(((x - y)?.sqr()?.sum(D::Minus1)? + 1e-9)?.sqrt()?)
    };
    Ok((dist(&a, &p)?, dist(&a, &n)?))
}

/// Trains `encoder` in place; returns the per-epoch reports and the best validation accuracy.
pub fn train(
    encoder: &Encoder,
    train: &TripletSet,
    validation: &TripletSet,
    config: &TrainConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Vec<EpochReport>, f64)> {
    let mut opt = AdamW::new(
        encoder.vars(),
        ParamsAdamW {
            lr: config.learning_rate,
            weight_decay: 1e-4,
            ..Default::default()
        },
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut order: Vec<usize> = (0..train.triplets.len()).collect();
    let probe: Vec<Triplet> = train.triplets.iter().take(2000).cloned().collect();
    let mut reports = Vec::new();
    let mut best = (f64::NEG_INFINITY, 0usize);
    let mut best_weights: Vec<Tensor> = Vec::new();
    let steps = order.len().div_ceil(config.batch);
    for epoch in 1..=config.epochs {
        let progress_frac = (epoch - 1) as f64 / config.epochs.max(1) as f64;
        let cosine = 0.5 * (1.0 + (std::f64::consts::PI * progress_frac).cos());
        opt.set_learning_rate(config.learning_rate * (0.05 + 0.95 * cosine));
        order.shuffle(&mut rng);
        let mut total = 0.0;
        for (s, idx) in order.chunks(config.batch).enumerate() {
            let chunk: Vec<Triplet> = idx.iter().map(|&i| train.triplets[i].clone()).collect();
            let (dp, dn) = distances(encoder, &chunk)?;
            let loss = ((dp - dn)? + config.margin)?.relu()?.mean_all()?;
            opt.backward_step(&loss)?;
            total += loss.to_scalar::<f32>()? as f64;
            progress(Progress::Step(s + 1, steps));
        }
        let report = EpochReport {
            epoch,
            train_loss: total / steps as f64,
            train_accuracy: accuracy(encoder, &probe)?,
            validation_accuracy: accuracy(encoder, &validation.triplets)?,
        };
        progress(Progress::Epoch(&report));
        if report.validation_accuracy > best.0 {
            best = (report.validation_accuracy, epoch);
            best_weights = encoder
                .vars()
                .iter()
                .map(|v| v.as_tensor().copy())
                .collect::<candle_core::Result<_>>()?;
        }
        reports.push(report);
        if epoch - best.1 >= config.patience {
            break;
        }
    }
    for (v, w) in encoder.vars().iter().zip(&best_weights) {
        v.set(w)?;
    }
    Ok((reports, best.0))
}

//! Training with the triplet loss `Σ max(0, margin + ||S(a) - S(p)|| - ||S(a) - S(n)||)`
//! (optionally plus `pull · ||S(a) - S(p)||`, see [`TripletLoss`]), AdamW, seeded shuffling,
//! early stopping on validation triplet accuracy (the best epoch's weights are kept).

use gemm::Parallelism;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::encoder::Encoder;
use crate::error::Result;
use crate::network::{self, Cache, Wrt};
use crate::triplets::{Triplet, TripletSet};

/// Optimizer and schedule.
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
    /// Weight of the positive pull `pull · ||S(a) - S(p)||` added to the loss of every triplet
    /// whose positive preserves the shape (0: the paper's loss). See [`TripletLoss`].
    #[serde(default)]
    pub positive_pull: f64,
    /// Stop after this many epochs without a better validation accuracy.
    pub patience: usize,
    /// Weights kept are the average of this many epochs' weights ending at the best epoch
    /// (0 or 1: the best epoch's own). The network has no normalisation layers, so an average
    /// of weights is a network like any other.
    pub average_epochs: usize,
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
            positive_pull: 0.0,
            patience: 5,
            average_epochs: 1,
            seed: 0,
        }
    }
}

impl TrainConfig {
    /// The loss this configuration trains with.
    pub fn loss(&self) -> TripletLoss {
        TripletLoss {
            margin: self.margin,
            positive_pull: self.positive_pull,
        }
    }
}

/// The loss of one triplet, `max(0, margin + d(a, p) - d(a, n)) + positive_pull · d(a, p)`,
/// the pull only where the positive preserves the shape
/// ([`Triplet::positive_preserves_shape`]; a graded triplet's milder distortion is not drawn in).
///
/// The hinge alone stops caring once a negative is `margin` farther than the positive, so the
/// distance of a good adaptation from its demo — the floor a tuner can reach — is whatever the
/// network left it at; the pull keeps drawing positives in after the margin is met, which
/// widens the ratio `d(a, n) / d(a, p)` that a tuner's relative cut measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TripletLoss {
    /// Hinge margin (the paper: 0.5).
    pub margin: f64,
    /// Weight of `d(a, p)` where the positive preserves the shape (0: the paper's loss).
    pub positive_pull: f64,
}

impl TripletLoss {
    /// The paper's loss: margin 0.5, no pull.
    pub const PAPER: TripletLoss = TripletLoss {
        margin: 0.5,
        positive_pull: 0.0,
    };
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

/// AdamW with decoupled weight decay and bias-corrected moments (Loshchilov & Hutter).
pub struct AdamW {
    /// Step size.
    pub learning_rate: f64,
    /// Decoupled weight decay per unit learning rate.
    pub weight_decay: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    step: i32,
    first: Vec<Vec<f32>>,
    second: Vec<Vec<f32>>,
}

impl AdamW {
    /// Moments for parameters shaped like `parameters`; betas 0.9 / 0.999, eps 1e-8.
    pub fn new(parameters: &[Vec<f32>], learning_rate: f64, weight_decay: f64) -> Self {
        let zeros: Vec<Vec<f32>> = parameters.iter().map(|p| vec![0.0; p.len()]).collect();
        AdamW {
            learning_rate,
            weight_decay,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            step: 0,
            first: zeros.clone(),
            second: zeros,
        }
    }

    /// One update of `parameters` from their gradients.
    pub fn step(&mut self, parameters: &mut [Vec<f32>], gradients: &[Vec<f32>]) {
        self.step += 1;
        let (b1, b2) = (self.beta1 as f32, self.beta2 as f32);
        let scale_m = (1.0 / (1.0 - self.beta1.powi(self.step))) as f32;
        let scale_v = (1.0 / (1.0 - self.beta2.powi(self.step))) as f32;
        let decay = (1.0 - self.learning_rate * self.weight_decay) as f32;
        let (lr, eps) = (self.learning_rate as f32, self.eps as f32);
        for (((theta, g), m), v) in parameters
            .iter_mut()
            .zip(gradients)
            .zip(&mut self.first)
            .zip(&mut self.second)
        {
            for (((t, g), m), v) in theta.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * g * g;
                *t = *t * decay - lr * (*m * scale_m) / ((*v * scale_v).sqrt() + eps);
            }
        }
    }
}

/// Anchors, positives and negatives of `chunk`, laid end to end in that order.
fn stack<'a>(chunk: &[&'a Triplet]) -> Vec<&'a [f32]> {
    chunk
        .iter()
        .map(|t| t.anchor.as_slice())
        .chain(chunk.iter().map(|t| t.positive.as_slice()))
        .chain(chunk.iter().map(|t| t.negative.as_slice()))
        .collect()
}

/// Anchor–positive and anchor–negative distances of the `b` triplets in `embeddings`
/// (`[3b][h]`: anchors, positives, negatives).
fn distances(embeddings: &[f32], b: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
    let row = |k: usize| &embeddings[k * h..(k + 1) * h];
    let dist = |x: &[f32], y: &[f32]| {
        (x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum::<f32>() + 1e-9).sqrt()
    };
    (0..b)
        .map(|i| (dist(row(i), row(b + i)), dist(row(i), row(2 * b + i))))
        .unzip()
}

/// `weight ·` the summed [`TripletLoss`] of `b` triplets and its gradient with respect to the
/// embeddings; `pulled[i]` says whether triplet `i`'s positive is pulled.
fn triplet_loss(
    embeddings: &[f32],
    b: usize,
    h: usize,
    loss: TripletLoss,
    pulled: &[bool],
    weight: f32,
) -> (f32, Vec<f32>) {
    let (dp, dn) = distances(embeddings, b, h);
    let margin = loss.margin as f32;
    let mut grad = vec![0.0f32; embeddings.len()];
    let mut total = 0.0f32;
    for i in 0..b {
        let pull = if pulled[i] {
            loss.positive_pull as f32
        } else {
            0.0
        };
        let violation = dp[i] - dn[i] + margin;
        let active = violation > 0.0;
        if !active && pull == 0.0 {
            continue;
        }
        // d(loss)/d(dp) and d(loss)/d(dn)
        let (wp, wn) = if active {
            total += violation;
            (1.0 + pull, 1.0)
        } else {
            (pull, 0.0)
        };
        total += pull * dp[i];
        for j in 0..h {
            let (a, p, n) = (
                embeddings[i * h + j],
                embeddings[(b + i) * h + j],
                embeddings[(2 * b + i) * h + j],
            );
            let (gp, gn) = (weight * wp * (a - p) / dp[i], weight * wn * (a - n) / dn[i]);
            grad[i * h + j] += gp - gn;
            grad[(b + i) * h + j] -= gp;
            grad[(2 * b + i) * h + j] += gn;
        }
    }
    (total * weight, grad)
}

/// Triplets a batch is split into for the parallel backward pass: a fixed size, so the sum of
/// the parts — and so the trained weights — do not depend on how many threads run them.
pub const CHUNK: usize = 50;

/// The mean `loss` of `batch` and its gradient with respect to every parameter (in
/// [`crate::network::PARAMETER_NAMES`] order, the network's layout).
pub fn loss_and_gradients(
    encoder: &Encoder,
    batch: &[&Triplet],
    loss: TripletLoss,
) -> Result<(f32, Vec<Vec<f32>>)> {
    batch_gradients(encoder, batch, loss, &mut Vec::new())
}

/// [`loss_and_gradients`] with one reusable [`Cache`] per chunk of [`CHUNK`] triplets; chunks run
/// in parallel and their gradients are summed in chunk order.
fn batch_gradients(
    encoder: &Encoder,
    batch: &[&Triplet],
    loss: TripletLoss,
    caches: &mut Vec<Cache>,
) -> Result<(f32, Vec<Vec<f32>>)> {
    let geometry = *encoder.geometry();
    if let Some(t) = batch.iter().find(|t| {
        [&t.anchor, &t.positive, &t.negative]
            .iter()
            .any(|x| x.len() != geometry.input_len())
    }) {
        return Err(crate::SiameseError::Invalid(format!(
            "a triplet of letter {} does not fit the encoder's {} x {} input",
            t.letter,
            2 * encoder.config.dim,
            encoder.config.n_points
        )));
    }
    let chunks: Vec<&[&Triplet]> = batch.chunks(CHUNK).collect();
    caches.resize_with(chunks.len().max(caches.len()), Cache::default);
    let weight = 1.0 / batch.len().max(1) as f32;
    let h = encoder.config.embedding;
    let params = encoder.parameters();
    let parts: Vec<(f32, Vec<Vec<f32>>)> = chunks
        .par_iter()
        .zip(caches.par_iter_mut())
        .map(|(chunk, cache)| {
            let x: Vec<f32> = stack(chunk).concat();
            let n = 3 * chunk.len();
            let e = network::forward(&geometry, params, &x, n, Parallelism::None, cache);
            let pulled: Vec<bool> = chunk.iter().map(|t| t.positive_preserves_shape()).collect();
            let (loss, g) = triplet_loss(&e, chunk.len(), h, loss, &pulled, weight);
            let grads = network::backward(
                &geometry,
                params,
                cache,
                &g,
                Wrt::Parameters,
                Parallelism::None,
            );
            (loss, grads)
        })
        .collect();
    let mut parts = parts.into_iter();
    let (mut loss, mut grads) = parts.next().unwrap_or_default();
    for (l, g) in parts {
        loss += l;
        for (total, part) in grads.iter_mut().zip(&g) {
            for (t, p) in total.iter_mut().zip(part) {
                *t += p;
            }
        }
    }
    Ok((loss, grads))
}

/// An optimizer with the buffers its steps reuse.
pub struct Trainer {
    /// The optimizer (its learning rate follows the schedule).
    pub optimizer: AdamW,
    caches: Vec<Cache>,
}

impl Trainer {
    /// A trainer for `encoder`'s parameters.
    pub fn new(encoder: &Encoder, learning_rate: f64, weight_decay: f64) -> Self {
        Trainer {
            optimizer: AdamW::new(encoder.parameters(), learning_rate, weight_decay),
            caches: Vec::new(),
        }
    }

    /// One optimizer step on a batch of triplets; returns the batch's loss before the step.
    pub fn step(
        &mut self,
        encoder: &mut Encoder,
        batch: &[&Triplet],
        loss: TripletLoss,
    ) -> Result<f32> {
        let (loss, grads) = batch_gradients(encoder, batch, loss, &mut self.caches)?;
        if grads.is_empty() {
            return Ok(loss);
        }
        self.optimizer.step(encoder.parameters_mut(), &grads);
        Ok(loss)
    }
}

/// Embedding-distance gaps `d(a, n) - d(a, p)` of every triplet (positive means correct).
pub fn gaps(encoder: &Encoder, set: &[Triplet]) -> Result<Vec<f64>> {
    let mut out = Vec::with_capacity(set.len());
    for chunk in set.chunks(500) {
        let refs: Vec<&Triplet> = chunk.iter().collect();
        let e = encoder.embed_batch(&stack(&refs))?;
        let (dp, dn) = distances(&e, chunk.len(), encoder.embedding_len());
        out.extend(dp.iter().zip(&dn).map(|(p, n)| (*n - *p) as f64));
    }
    Ok(out)
}

/// Medians over the triplets of `set` whose positive preserves the shape of the anchor–positive
/// distance and of the ratio `d(a, n) / d(a, p)`: how far a good adaptation sits from its
/// demo, and how many times farther a bad one does.
pub fn distance_medians(encoder: &Encoder, set: &[Triplet]) -> Result<(f64, f64)> {
    let kept: Vec<&Triplet> = set
        .iter()
        .filter(|t| t.positive_preserves_shape())
        .collect();
    let (mut positive, mut ratio) = (Vec::with_capacity(kept.len()), Vec::new());
    for chunk in kept.chunks(500) {
        let e = encoder.embed_batch(&stack(chunk))?;
        let (dp, dn) = distances(&e, chunk.len(), encoder.embedding_len());
        positive.extend(dp.iter().map(|&p| p as f64));
        ratio.extend(dp.iter().zip(&dn).map(|(p, n)| (*n / *p) as f64));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    Ok((median(&mut positive), median(&mut ratio)))
}

/// Fraction of triplets whose positive is closer to the anchor than the negative.
pub fn accuracy(encoder: &Encoder, set: &[Triplet]) -> Result<f64> {
    let g = gaps(encoder, set)?;
    Ok(g.iter().filter(|&&x| x > 0.0).count() as f64 / g.len().max(1) as f64)
}

/// Trains `encoder` in place; returns the per-epoch reports and the best validation accuracy.
pub fn train(
    encoder: &mut Encoder,
    train: &TripletSet,
    validation: &TripletSet,
    config: &TrainConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Vec<EpochReport>, f64)> {
    let mut trainer = Trainer::new(encoder, config.learning_rate, 1e-4);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut order: Vec<usize> = (0..train.triplets.len()).collect();
    let probe: Vec<Triplet> = train.triplets.iter().take(2000).cloned().collect();
    let mut reports = Vec::new();
    let mut best = (f64::NEG_INFINITY, 0usize);
    let mut best_weights = encoder.clone();
    let mut recent: std::collections::VecDeque<Encoder> = std::collections::VecDeque::new();
    let steps = order.len().div_ceil(config.batch);
    for epoch in 1..=config.epochs {
        let progress_frac = (epoch - 1) as f64 / config.epochs.max(1) as f64;
        let cosine = 0.5 * (1.0 + (std::f64::consts::PI * progress_frac).cos());
        trainer.optimizer.learning_rate = config.learning_rate * (0.05 + 0.95 * cosine);
        order.shuffle(&mut rng);
        let mut total = 0.0;
        for (s, idx) in order.chunks(config.batch).enumerate() {
            let chunk: Vec<&Triplet> = idx.iter().map(|&i| &train.triplets[i]).collect();
            total += trainer.step(encoder, &chunk, config.loss())? as f64;
            progress(Progress::Step(s + 1, steps));
        }
        let report = EpochReport {
            epoch,
            train_loss: total / steps as f64,
            train_accuracy: accuracy(encoder, &probe)?,
            validation_accuracy: accuracy(encoder, &validation.triplets)?,
        };
        progress(Progress::Epoch(&report));
        recent.push_back(encoder.clone());
        if recent.len() > config.average_epochs.max(1) {
            recent.pop_front();
        }
        if report.validation_accuracy > best.0 {
            best = (report.validation_accuracy, epoch);
            best_weights = average_weights(&recent);
        }
        reports.push(report);
        if epoch - best.1 >= config.patience {
            break;
        }
    }
    *encoder = best_weights;
    // an average is a different network from the best epoch's: report its own accuracy
    let best_accuracy = if config.average_epochs > 1 {
        accuracy(encoder, &validation.triplets)?
    } else {
        best.0
    };
    Ok((reports, best_accuracy))
}

/// The element-wise mean of the encoders' parameters (all of one architecture).
fn average_weights(encoders: &std::collections::VecDeque<Encoder>) -> Encoder {
    let mut mean = encoders.back().expect("at least one encoder").clone();
    if encoders.len() > 1 {
        let w = 1.0 / encoders.len() as f32;
        for (k, p) in mean.parameters_mut().iter_mut().enumerate() {
            for (i, v) in p.iter_mut().enumerate() {
                *v = encoders.iter().map(|e| e.parameters()[k][i]).sum::<f32>() * w;
            }
        }
    }
    mean
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EncoderConfig;

    #[test]
    fn averaged_weights_are_the_element_wise_mean() {
        let a = Encoder::new(EncoderConfig::letters(), 1).unwrap();
        let b = Encoder::new(EncoderConfig::letters(), 2).unwrap();
        let one = average_weights(&[a.clone()].into());
        assert_eq!(one.parameters(), a.parameters());
        let mean = average_weights(&[a.clone(), b.clone()].into());
        for ((m, x), y) in mean
            .parameters()
            .iter()
            .zip(a.parameters())
            .zip(b.parameters())
        {
            for ((&m, &x), &y) in m.iter().zip(x).zip(y) {
                assert!((m - 0.5 * (x + y)).abs() <= 1e-6 * (1.0 + x.abs() + y.abs()));
            }
        }
        assert_ne!(mean.parameters(), a.parameters());
    }
}

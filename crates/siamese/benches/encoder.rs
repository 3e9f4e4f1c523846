//! `encoder_forward` (one trajectory, learned cost) and `train_step_200` (one AdamW step on a
//! 200-triplet batch). Peer: `../shared/anchors/python/bench_siamese.py` (PyTorch CPU).

use criterion::{Criterion, criterion_group, criterion_main};
use lfd_core::letters::letter_demos;
use siamese::train::{Trainer, TripletLoss};
use siamese::triplets::{TripletConfig, generate};
use siamese::{Encoder, EncoderConfig, LearnedMetric, Triplet};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let enc = Encoder::new(EncoderConfig::letters(), 0).expect("encoder");
    let demos = letter_demos('G', 2, 0).expect("letters");
    let metric = LearnedMetric::new(&enc, &demos[0]).expect("metric");
    c.bench_function("encoder_forward", |b| {
        b.iter(|| metric.cost(black_box(&demos[1])).expect("cost"))
    });
    c.bench_function("learned_cost_and_gradient", |b| {
        b.iter(|| {
            metric
                .cost_and_gradient(black_box(&demos[1]))
                .expect("grad")
        })
    });
    let set = generate(
        &TripletConfig::letters(&['B', 'C', 'S'], 200, 1),
        &['B', 'C', 'S'],
    )
    .expect("triplets");
    let mut trained = enc.clone();
    let mut trainer = Trainer::new(&trained, 5e-4, 1e-4);
    let batch: Vec<&Triplet> = set.triplets.iter().collect();
    c.bench_function("train_step_200", |b| {
        b.iter(|| {
            trainer
                .step(&mut trained, black_box(&batch), TripletLoss::PAPER)
                .expect("step")
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);

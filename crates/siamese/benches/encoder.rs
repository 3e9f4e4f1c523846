//! `encoder_forward` (one trajectory, learned cost) and `train_step_200` (one AdamW step on a
//! 200-triplet batch). Peer: `../shared/anchors/python/bench_siamese.py` (PyTorch CPU).

use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use criterion::{Criterion, criterion_group, criterion_main};
use lfd_core::letters::letter_demos;
use siamese::triplets::{TripletConfig, generate};
use siamese::{Encoder, EncoderConfig, LearnedMetric};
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
    let mut opt = AdamW::new(enc.vars(), ParamsAdamW::default()).expect("adamw");
    c.bench_function("train_step_200", |b| {
        b.iter(|| {
            let inputs: Vec<&[f32]> = set
                .triplets
                .iter()
                .map(|t| t.anchor.as_slice())
                .chain(set.triplets.iter().map(|t| t.positive.as_slice()))
                .chain(set.triplets.iter().map(|t| t.negative.as_slice()))
                .collect();
            let e = enc
                .forward(&enc.batch(&inputs).expect("batch"))
                .expect("forward");
            let n = set.triplets.len();
            let (a, p, q) = (
                e.narrow(0, 0, n).unwrap(),
                e.narrow(0, n, n).unwrap(),
                e.narrow(0, 2 * n, n).unwrap(),
            );
            let dp = (&a - &p)
                .unwrap()
                .sqr()
                .unwrap()
                .sum(1)
                .unwrap()
                .sqrt()
                .unwrap();
            let dn = (&a - &q)
                .unwrap()
                .sqr()
                .unwrap()
                .sum(1)
                .unwrap()
                .sqrt()
                .unwrap();
            let loss = ((dp - dn).unwrap() + 0.5)
                .unwrap()
                .relu()
                .unwrap()
                .mean_all()
                .unwrap();
            opt.backward_step(&loss).expect("step");
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);

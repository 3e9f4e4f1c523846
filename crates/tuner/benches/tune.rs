//! `auto_dmp_gd_30` (30 exact-gradient updates, learned metric, letter A) and
//! `auto_kmp_bo_100` (100 BO evaluations, learned metric, letter G with start, via and end).
//! Peer: `../shared/anchors/python/bench_bo.py` (bayes_opt, 100 KMP evaluations).
//! The optimizer alone on a free objective, beside egobox: `peers/benches/bo.rs`.

use criterion::{Criterion, criterion_group, criterion_main};
use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, DEFAULT_REFERENCE_POINTS};
use lfd_core::kmp::KmpConfig;
use lfd_core::letters::letter_demos;
use lfd_core::{Constraints, GpDmp, ThetaBounds, ViaPoint, Waypoint};
use nalgebra::dvector;
use siamese::Encoder;
use tuner::{BoConfig, FittedPrimitive, GdConfig, MetricKind, Objective};

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/models/letters.safetensors");
    let enc = Encoder::load(&path, 2).expect("weights").0;
    let demo = letter_demos('A', 10, 0).expect("letters").remove(0);
    let dmp = FittedPrimitive::from_dmp(
        GpDmp::fit(&demo).expect("dmp"),
        &Constraints::start_end(dvector![-5.0, -12.0], dvector![1.0, -1.0]),
    )
    .expect("dmp");
    let obj = Objective::new(&dmp, MetricKind::Learned, Some(&enc)).expect("objective");
    let bounds = ThetaBounds::DEFAULT;
    c.bench_function("auto_dmp_gd_30", |b| {
        b.iter(|| tuner::gradient_descent(&obj, &bounds, &GdConfig::default()).expect("gd"))
    });
    c.bench_function("auto_dmp_bo_100", |b| {
        b.iter(|| tuner::bayesian_optimization(&obj, &bounds, &BoConfig::default()).expect("bo"))
    });

    let demos = letter_demos('G', 5, 0).expect("letters");
    for (name, n) in [
        ("auto_kmp_bo_100_n200", 200),
        ("auto_kmp_bo_100", DEFAULT_REFERENCE_POINTS),
    ] {
        let r = gmr::reference_from_demos(&demos, &GmmConfig::default(), n).expect("gmr");
        let cons = Constraints {
            start: Some(Waypoint::position(dvector![8.0, 10.0])),
            via: vec![ViaPoint {
                t: 1.0,
                point: Waypoint::position(dvector![-8.0, -4.0]),
            }],
            end: Some(Waypoint::position(dvector![3.0, -1.0])),
        };
        let kmp = FittedPrimitive::kmp(&r, &cons, KmpConfig::default()).expect("kmp");
        let obj = Objective::new(&kmp, MetricKind::Learned, Some(&enc)).expect("objective");
        c.bench_function(name, |b| {
            b.iter(|| {
                tuner::bayesian_optimization(&obj, &bounds, &BoConfig::default()).expect("bo")
            })
        });
        if n == 200 {
            // one evaluation at a time: what the default batch of two buys on two cores
            let sequential = BoConfig {
                batch: 1,
                ..BoConfig::default()
            };
            c.bench_function("auto_kmp_bo_100_n200_sequential", |b| {
                b.iter(|| tuner::bayesian_optimization(&obj, &bounds, &sequential).expect("bo"))
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);

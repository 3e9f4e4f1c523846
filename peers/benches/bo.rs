//! `bo_branin_100` (the tuner's Bayesian optimizer alone, a free objective) beside
//! `egobox_branin_100`, egobox-ego 0.42 configured as the tuner used it before it had its own loop.

use autolfd_peers::{BRANIN_BOX, branin};
use criterion::{Criterion, criterion_group, criterion_main};

const BRANIN_SETTINGS: tuner::bo::Settings = tuner::bo::Settings {
    evaluations: 100,
    initial: 10,
    seed: 0,
    batch: 1,
    first: None,
};

/// egobox with the settings the tuner used (5 EI starts, 3 fit starts of 20 evaluations).
fn egobox_branin() -> f64 {
    use egobox_ego::{CorrelationSpec, EgorBuilder, InfillStrategy, RegressionSpec};
    let f = |x: &ndarray::ArrayView2<f64>| -> ndarray::Array2<f64> {
        ndarray::Array2::from_shape_fn((x.nrows(), 1), |(i, _)| branin([x[[i, 0]], x[[i, 1]]]))
    };
    let xlimits = ndarray::array![[-5.0, 10.0], [0.0, 15.0]];
    EgorBuilder::optimize(f)
        .configure(|c| {
            c.n_doe(10)
                .max_iters(90)
                .seed(0)
                .infill_strategy(InfillStrategy::EI)
                .n_start(5)
                .configure_gp(|gp| {
                    gp.regression_spec(RegressionSpec::CONSTANT)
                        .correlation_spec(CorrelationSpec::MATERN52)
                        .n_start(3)
                        .max_eval(20)
                })
        })
        .min_within(&xlimits)
        .expect("egobox")
        .run()
        .expect("egobox")
        .y_opt[0]
}

fn bench(c: &mut Criterion) {
    c.bench_function("bo_branin_100", |b| {
        b.iter(|| tuner::bo::minimise(branin, BRANIN_BOX, BRANIN_SETTINGS))
    });
    c.bench_function("egobox_branin_100", |b| b.iter(egobox_branin));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);

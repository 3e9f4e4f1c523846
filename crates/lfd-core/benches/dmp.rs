//! `dmp_adapt` and `dmp_adapt_with_derivatives`: one adaptation of a 200-point 2-D letter,
//! GP solve plus rollout. Peer: `../shared/anchors/python/bench_dmp.py` (numpy_dmp_gp/adapt).

use criterion::{Criterion, criterion_group, criterion_main};
use lfd_core::letters::letter_demos;
use lfd_core::{GpDmp, Theta};
use nalgebra::dvector;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let demo = letter_demos('G', 1, 0).expect("letters").remove(0);
    let dmp = GpDmp::fit(&demo).expect("fit");
    // the peer's constants: k_h = 2000, lambda = 1e-4
    let theta = Theta::new(2000.0, 1e-4);
    let (s, g) = (dvector![9.5, 7.0], dvector![6.0, 3.5]);
    c.bench_function("dmp_adapt", |b| {
        b.iter(|| dmp.adapt(black_box(theta), &s, &g).expect("adapt"))
    });
    c.bench_function("dmp_adapt_with_derivatives", |b| {
        b.iter(|| {
            dmp.adapt_with_derivatives(black_box(theta), &s, &g)
                .expect("adapt")
        })
    });
    // the constrained DMP at the peer's constants: the top sixth of the adaptation's y range
    // cut off over the middle of the skill
    let free = dmp.adapt(theta, &s, &g).expect("adapt");
    let row = free.positions().row(1);
    let top = row.max() - 0.15 * (row.max() - row.min());
    let limits = lfd_core::Limits::parse_bounds(
        &format!("y<={top}@0.3:1.7"),
        lfd_core::Quantity::Position,
        2,
    )
    .expect("limits");
    let limited = dmp
        .adapt_limited(theta, &s, &g, &limits, false)
        .expect("limited");
    eprintln!("dmp_adapt_limited: {:?}", limited.enforcement);
    c.bench_function("dmp_adapt_limited", |b| {
        b.iter(|| {
            dmp.adapt_limited(black_box(theta), &s, &g, &limits, false)
                .expect("limited")
        })
    });
    // the default Theta (a low-rank Gram matrix), a mid value (dense) and a narrow kernel
    // (an envelope); `dmp_adapt` itself is the peer's constants
    for (name, theta) in [
        ("dmp_adapt_theta_6_1", Theta::DEFAULT),
        ("dmp_adapt_theta_200_1e-2", Theta::new(200.0, 1e-2)),
        ("dmp_adapt_theta_2e4_1e-2", Theta::new(2e4, 1e-2)),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| dmp.adapt(black_box(theta), &s, &g).expect("adapt"))
        });
    }
    let m = dmp.phase().len();
    let a = faer::Mat::<f64>::from_fn(m, m, |i, j| {
        if i == j {
            2.0
        } else {
            1.0 / (1.0 + (i as f64 - j as f64).abs())
        }
    });
    c.bench_function("faer_llt_199", |b| {
        b.iter(|| black_box(&a).llt(faer::Side::Lower).expect("spd"))
    });
    c.bench_function("dmp_fit", |b| {
        b.iter(|| GpDmp::fit(black_box(&demo)).expect("fit"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

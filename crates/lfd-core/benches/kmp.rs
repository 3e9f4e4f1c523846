//! `kmp_predict` (N = 200 points of `[x, y, vx, vy]`: an 800 x 800 system, 3 constraints, as the
//! peer), `kmp_predict_n400` (1600 x 1600) and `gmm_gmr`
//! (5 demos x 200 points, 8 components, GMR on 400 times). Peer:
//! `../shared/anchors/python/bench_gmr_kmp.py`.

use criterion::{Criterion, criterion_group, criterion_main};
use lfd_core::gmm::{Gmm, GmmConfig};
use lfd_core::gmr;
use lfd_core::kmp::{Kmp, KmpConfig};
use lfd_core::letters::letter_demos;
use lfd_core::{Constraints, Theta, Trajectory, ViaPoint, Waypoint};
use nalgebra::dvector;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let demos = letter_demos('G', 5, 0).expect("letters");
    let grid = Trajectory::uniform_times(0.005, 2.0, 400);
    c.bench_function("gmm_gmr", |b| {
        b.iter(|| {
            let gmm = Gmm::fit_demos(black_box(&demos), &GmmConfig::default()).expect("gmm");
            gmr::regress(&gmm, &grid).expect("gmr")
        })
    });
    let gmm = Gmm::fit_demos(&demos, &GmmConfig::default()).expect("gmm");
    let reference = gmr::regress(&gmm, &grid).expect("gmr");
    let constraints = Constraints {
        start: Some(Waypoint::position(dvector![8.0, 10.0])),
        via: vec![ViaPoint {
            t: 1.2,
            point: Waypoint::position(dvector![8.0, -4.0]),
        }],
        end: Some(Waypoint::position(dvector![-3.0, 1.0])),
    };
    let theta = Theta::new(200.0, 1.0);
    let kmp = Kmp::new(&reference, &constraints, KmpConfig::default()).expect("kmp");
    c.bench_function("kmp_predict_n400", |b| {
        b.iter(|| kmp.predict(black_box(theta)).expect("predict"))
    });
    // the peer's size: N = 200 (an 800 x 800 system, O = 2)
    let grid200 = Trajectory::uniform_times(0.005, 2.0, 200);
    let reference200 = gmr::regress(&gmm, &grid200).expect("gmr");
    let kmp = Kmp::new(&reference200, &constraints, KmpConfig::default()).expect("kmp");
    c.bench_function("kmp_predict", |b| {
        b.iter(|| kmp.predict(black_box(theta)).expect("predict"))
    });
    // the default Theta (low rank), a mid value and a narrow kernel (envelopes); `kmp_predict`
    // itself is the peer's (200, 1)
    for (name, theta) in [
        ("kmp_predict_theta_6_1", Theta::DEFAULT),
        ("kmp_predict_theta_30_1", Theta::new(30.0, 1.0)),
        ("kmp_predict_theta_2e4_1e-2", Theta::new(2e4, 1e-2)),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| kmp.predict(black_box(theta)).expect("predict"))
        });
    }
    let dense = kmp
        .clone()
        .with_solve_options(lfd_core::linalg::SolveOptions::DENSE);
    c.bench_function("kmp_predict_dense", |b| {
        b.iter(|| dense.predict(black_box(theta)).expect("predict"))
    });
    // LC-KMP at the peer's size and Theta: a lower bound on x and an upper one on y over the
    // middle of the skill, each cutting a tenth to a sixth of the prediction's range (2 x 1401
    // candidate rows on the 1 kHz check grid; the working set is printed once)
    let free = kmp.predict(theta).expect("predict");
    let limits = lfd_core::Limits::parse_bounds(
        &format!(
            "x>={},y<={}@0.3:1.7",
            axis_cut(&free, 0, 0.15, false),
            axis_cut(&free, 1, 0.1, true)
        ),
        lfd_core::Quantity::Position,
        2,
    )
    .expect("limits");
    let limited = kmp.predict_limited(theta, &limits, false).expect("limited");
    eprintln!("kmp_predict_limited: {:?}", limited.enforcement);
    c.bench_function("kmp_predict_limited", |b| {
        b.iter(|| {
            kmp.predict_limited(black_box(theta), &limits, false)
                .expect("limited")
        })
    });
    c.bench_function("kmp_predict_with_derivatives", |b| {
        b.iter(|| {
            kmp.predict_with_derivatives(black_box(theta))
                .expect("predict")
        })
    });
}

/// The value `share` of `traj`'s range of axis `axis` in from its top (`top`) or bottom.
fn axis_cut(traj: &Trajectory, axis: usize, share: f64, top: bool) -> f64 {
    let row = traj.positions().row(axis);
    let (lo, hi) = (row.min(), row.max());
    if top {
        hi - share * (hi - lo)
    } else {
        lo + share * (hi - lo)
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);

//! The plain negatives: what a failed adaptation to the same constraints looks like.

use lfd_core::Trajectory;
use nalgebra::DMatrix;
use rand::Rng;
use rand::seq::IndexedRandom;
use rand_chacha::ChaCha8Rng;

use super::config::{TripletConfig, optional_draw};
use super::distortion::{Distortion, distort};
use super::dmp::{DmpFamily, DmpInput};
use super::kind::Failure;
use super::setting::{Setting, random_offset};
use super::source::Pools;
use crate::shape;

#[allow(clippy::too_many_arguments)]
pub(crate) fn negative(
    base: &DMatrix<f64>,
    anchor: &DMatrix<f64>,
    s: &Setting,
    letter: char,
    pools: &Pools,
    prep: &dyn Fn(&Trajectory) -> DMatrix<f64>,
    dmp_input: &DmpInput,
    config: &TripletConfig,
    rng: &mut ChaCha8Rng,
) -> (DMatrix<f64>, Failure) {
    while optional_draw(rng, config.shrunk_fraction) {
        let o = anchor.nrows();
        let centre =
            anchor.column_sum() / anchor.ncols() as f64 + random_offset(rng, o, 0.0, 0.5 * s.size);
        let shrunk = shape::shrink_toward(anchor, &centre, rng.random_range(0.4..0.8));
        let n = shrunk.ncols();
        // where the shrunk letter's ends already sit near the new ones it is close to a
        // similarity map (a positive), not this failure
        let correction = (&s.s1 - shrunk.column(0))
            .norm()
            .max((&s.e1 - shrunk.column(n - 1)).norm());
        if correction >= 0.15 * s.size {
            let pinned = shape::repin(&shrunk, &s.s1, &s.e1);
            return (s.through_via(&pinned, 0.15), Failure::Shrunk);
        }
    }
    loop {
        match rng.random_range(0..13) {
            0 | 1 => {
                let others: Vec<char> = pools
                    .demos
                    .keys()
                    .copied()
                    .filter(|&c| c != letter)
                    .collect();
                if let Some(&c) = others.choose(rng) {
                    let d = &pools.demos[&c];
                    let pick = &d[rng.random_range(0..d.len())];
                    return (s.map(&prep(pick), rng), Failure::OtherLetter);
                }
            }
            2 => {
                // the demo moved rigidly to one new endpoint, the other met by an abrupt jump
                // (KMP with a narrow kernel fails like this)
                let frac = rng.random_range(0.01..0.12);
                if rng.random_bool(0.5) {
                    let translated_end = &s.e0 + (&s.s1 - &s.s0);
                    if (&translated_end - &s.e1).norm() < 0.08 * s.size {
                        continue;
                    }
                    let reached =
                        shape::endpoint_map(anchor, (&s.s0, &s.e0), (&s.s1, &translated_end));
                    let reached = s.through_via(&reached, 0.15);
                    return (
                        shape::snap_to_end(&reached, &s.e1, frac),
                        Failure::AbruptEnd,
                    );
                }
                let translated_start = &s.s0 + (&s.e1 - &s.e0);
                if (&translated_start - &s.s1).norm() < 0.08 * s.size {
                    continue;
                }
                let reached =
                    shape::endpoint_map(anchor, (&s.s0, &s.e0), (&translated_start, &s.e1));
                let reached = s.through_via(&reached, 0.15);
                return (
                    shape::snap_from_start(&reached, &s.s1, frac),
                    Failure::AbruptStart,
                );
            }
            12 => {
                if let Some(p) = DmpFamily::new(dmp_input).and_then(|f| f.shape_lost(s, rng)) {
                    return (p, Failure::DmpShapeLost);
                }
            }
            11 => {
                // the demo's shape kept as it is, every desired point reached by a spike one to
                // a few samples wide (KMP with a very narrow kernel)
                let w = rng.random_range(0.004..0.02);
                let mut p = shape::snap_from_start(anchor, &s.s1, w);
                p = shape::snap_to_end(&p, &s.e1, w);
                if let Some((u, target)) = &s.via {
                    p = shape::meet_via(&p, *u, target, w / 2.0);
                }
                if (&s.s1 - &s.s0).norm().max((&s.e1 - &s.e0).norm()) < 0.05 * s.size {
                    continue;
                }
                return (p, Failure::SpikedPoints);
            }
            3 if s.via.is_some() => {
                // the via-point met by a narrow warp: a kink at the via
                let n = anchor.ncols();
                let (ps, pe) = (
                    anchor.column(0).into_owned(),
                    anchor.column(n - 1).into_owned(),
                );
                let m = shape::endpoint_map(anchor, (&ps, &pe), (&s.s1, &s.e1));
                let (u, p) = s.via.as_ref().expect("checked");
                if (shape::at(&m, *u) - p).norm() < 0.08 * s.size {
                    continue;
                }
                return (
                    shape::meet_via(&m, *u, p, rng.random_range(0.01..0.03)),
                    Failure::NarrowVia,
                );
            }
            k => {
                let kind = Distortion::ALL[(k - 3) % Distortion::ALL.len()];
                let sev = rng.random_range(0.35..1.0);
                return (distort(kind, sev, base, s, rng), Failure::Distorted(kind));
            }
        }
    }
}

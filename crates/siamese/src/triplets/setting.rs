//! The constraints of one generated adaptation: old and new endpoints, an optional via-point,
//! and the similarity map that carries a path onto them.

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::TripletConfig;
use crate::shape;

/// The constraints of one generated adaptation.
pub(crate) struct Setting {
    pub(crate) s0: DVector<f64>,
    pub(crate) e0: DVector<f64>,
    pub(crate) s1: DVector<f64>,
    pub(crate) e1: DVector<f64>,
    pub(crate) via: Option<(f64, DVector<f64>)>,
    pub(crate) size: f64,
}

/// Draws of new endpoints a setting makes to respect [`TripletConfig::max_map_scale`] before it
/// keeps the last one.
pub const SETTING_DRAWS: usize = 64;

pub(crate) fn random_offset(rng: &mut ChaCha8Rng, o: usize, lo: f64, hi: f64) -> DVector<f64> {
    let dir = DVector::from_fn(o, |_, _| rng.random_range(-1.0..1.0));
    let dir = if dir.norm() < 1e-6 {
        DVector::from_element(o, 1.0)
    } else {
        dir
    };
    dir.normalize() * rng.random_range(lo..hi.max(lo + 1e-9))
}

impl Setting {
    pub(crate) fn draw(
        anchor: &DMatrix<f64>,
        config: &TripletConfig,
        rng: &mut ChaCha8Rng,
    ) -> Setting {
        let (o, n) = anchor.shape();
        let s0 = anchor.column(0).into_owned();
        let e0 = anchor.column(n - 1).into_owned();
        let size = anchor
            .row_iter()
            .map(|r| r.max() - r.min())
            .fold(0.0, f64::max);
        let (lo, hi) = (config.offset.0 * size, config.offset.1 * size);
        let mut s1 = &s0 + random_offset(rng, o, lo, hi);
        let mut e1 = &e0 + random_offset(rng, o, lo, hi);
        if config.max_map_scale > 0.0 {
            let base = (&e0 - &s0).norm();
            let bounded = |s1: &DVector<f64>, e1: &DVector<f64>| {
                let scale = (e1 - s1).norm() / base;
                scale <= config.max_map_scale && scale * config.max_map_scale >= 1.0
            };
            for _ in 1..SETTING_DRAWS {
                if bounded(&s1, &e1) {
                    break;
                }
                s1 = &s0 + random_offset(rng, o, lo, hi);
                e1 = &e0 + random_offset(rng, o, lo, hi);
            }
        }
        let via = rng.random_bool(config.via_probability).then(|| {
            let u = rng.random_range(0.3..0.7);
            let mapped = shape::endpoint_map(anchor, (&s0, &e0), (&s1, &e1));
            let p = shape::at(&mapped, u) + random_offset(rng, o, 0.0, 0.12 * size);
            (u, p)
        });
        Setting {
            s0,
            e0,
            s1,
            e1,
            via,
            size,
        }
    }

    /// `path` mapped onto the new endpoints and through the via-point with a wide warp.
    pub(crate) fn map(&self, path: &DMatrix<f64>, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
        let n = path.ncols();
        let (ps, pe) = (path.column(0).into_owned(), path.column(n - 1).into_owned());
        let m = shape::endpoint_map(path, (&ps, &pe), (&self.s1, &self.e1));
        self.through_via(&m, rng.random_range(0.12..0.2))
    }

    pub(crate) fn through_via(&self, path: &DMatrix<f64>, sigma: f64) -> DMatrix<f64> {
        match &self.via {
            Some((u, p)) => shape::meet_via(path, *u, p, sigma),
            None => path.clone(),
        }
    }
}

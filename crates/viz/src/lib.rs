//! viz: what autolfd shows — trajectory figures ([`plot`], PNG or SVG with plotters) and Rerun
//! recordings of simulated runs ([`record`], behind the `rerun` feature). It draws what the
//! libraries computed and decides nothing.

mod error;
pub mod plot;
pub mod record;

pub use error::{Result, VizError};

//! viz: what autolfd shows — trajectory figures ([`plot`], [`experiments`], [`task`]; PNG or SVG
//! with plotters), Rerun recordings of simulated runs ([`record`], behind the `rerun` feature)
//! and progress bars ([`progress`]). It draws what the
//! libraries computed and decides nothing.

mod error;
pub mod experiments;
pub mod plot;
pub mod progress;
pub mod record;
pub mod task;

pub use error::{Result, VizError};

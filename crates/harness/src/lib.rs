//! The evaluation library of autolfd: everything between a task's physics (`sim`) and the
//! command line — tune-then-execute runs of any [`sim::Task`] ([`run`]), the optimiser choice
//! and reference plans ([`tuning`]), physics-labelled triplets ([`physics_labels`]), the
//! letter experiments' cases and verdicts ([`experiments`]) and the statistics reports quote
//! ([`stats`]).

pub mod error;
pub mod experiments;
pub mod physics_labels;
pub mod run;
pub mod stats;
pub mod suite;
pub mod tuning;

pub use error::{HarnessError, Result};
pub use run::{TaskDemos, TaskRun, baseline, run_setting};
pub use tuning::{Optimiser, Plan};

//! The evaluation library of autolfd: everything between a task's physics (`sim`) and the
//! command line — tune-then-execute runs of any [`sim::Task`] ([`run`]), the optimizer choice
//! and reference plans ([`tuning`]), the attainable ceiling of a task's settings ([`ceiling`]), scenario suites ([`suite`]), the letter experiments E1
//! ([`experiments`]) and E2–E4 ([`tuning_experiments`]), letter-level cross-validation on
//! recorded letters ([`cross_validation`]), training the letter encoder
//! ([`letter_training`]) and a task's encoder on physics labels ([`physics_labels`],
//! [`physics_training`]), loading weights for a trajectory dimension ([`models`]) and the
//! statistics reports quote ([`stats`]).

pub mod ceiling;
pub mod cross_validation;
pub mod demos;
pub mod error;
pub mod experiments;
pub mod human_cv;
pub mod letter_training;
pub mod models;
pub mod physics_labels;
pub mod physics_training;
pub mod run;
pub mod simulate;
pub mod stats;
pub mod suite;
pub mod tuning;
pub mod tuning_experiments;

pub use error::{HarnessError, Result};
pub use run::{TaskDemos, TaskRun, baseline, run_setting};
pub use tuner::{Optimizer, OptimizerKind};
pub use tuning::Plan;

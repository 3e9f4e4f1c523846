//! tuner: choose `Theta = [k_h, lambda]` automatically.
//!
//! An [`Objective`] adapts a [`FittedPrimitive`] (DMP or KMP) at a `Theta` and scores the
//! result with a [`MetricKind`] — the learned metric, MSE, MLE or Fréchet — with its exact
//! gradient where one exists (`dL/dmu*` times `dmu*/dTheta`, no finite differences). Tuning runs
//! in log space inside [`lfd_core::ThetaBounds`] by [`gradient_descent`] or
//! [`bayesian_optimization`] (Matérn 5/2 GP, expected improvement; [`bo`]).

// Numerical code indexes several arrays with one loop variable; ranges read clearer there.
#![allow(clippy::needless_range_loop)]

pub mod bo;
mod error;
mod objective;
mod optimize;
mod primitive;

pub use error::{Result, TuneError};
pub use objective::{CONSTRAINT_WEIGHT, Costs, MetricKind, Objective};
pub use optimize::{
    BoConfig, Evaluation, GdConfig, Optimizer, OptimizerKind, TuneReport, bayesian_optimization,
    gradient_descent,
};
pub use primitive::{FittedPrimitive, LIMIT_TOLERANCE, PrimitiveKind};

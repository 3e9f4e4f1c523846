//! Symmetric positive-definite solves for the primitives' kernel systems `K + D`.
//!
//! [`dense`] factors any SPD matrix (faer's Cholesky, about 4x nalgebra's here). [`structured`]
//! recognises the two shapes a squared-exponential kernel takes at the ends of the `k_h` range —
//! numerically low rank for wide kernels, numerically banded for narrow ones — and solves those
//! in far fewer operations, to a stated bound on the relative error, falling back to the dense
//! factor in between. nalgebra stays the public currency of the crate.

pub mod dense;
pub mod envelope;
pub mod low_rank;
mod small;
pub mod structured;
pub mod system;

pub use dense::{FlushSubnormals, MAX_DENSE_SYSTEM, SpdFactor, square_buffer};
pub use structured::{SolveOptions, SolverKind, StructuredSolve};
pub use system::KernelSystem;

//! lfd-core: the mathematics of autolfd's learning from demonstrations.
//!
//! Trajectories and demonstrations ([`trajectory`], [`io`], [`letters`]), movement primitives
//! ([`dmp`]: DMP with a GP forcing term; [`gmm`], [`gmr`], [`kmp`]), the constraints they adapt to
//! ([`constraints`]), the task frames they adapt in ([`frame`]), their hyperparameters ([`theta`]) and the classic metrics ([`metrics`]).
//! Pure maths: the only I/O is reading and writing demonstrations ([`io`]).

// Numerical code indexes several arrays with one loop variable; ranges read clearer there.
#![allow(clippy::needless_range_loop)]

pub mod constrained;
pub mod constraints;
pub mod dmp;
pub mod error;
pub mod frame;
pub mod gmm;
pub mod gmr;
pub mod gp;
pub mod io;
pub mod kmp;
pub mod letters;
pub mod limits;
pub mod linalg;
pub mod metrics;
pub mod pose;
pub mod theta;
pub mod trajectory;

pub use constrained::{Enforcement, Limited};
pub use constraints::{ConstraintErrors, Constraints, ViaPoint, Waypoint};
pub use dmp::{DmpParams, ForcingScaling, GpDmp, ThetaDerivatives, TrajectoryTangent};
pub use error::{LfdError, Result};
pub use frame::TaskFrame;
pub use limits::{Limit, Limits, Quantity, Violation};
pub use theta::{Theta, ThetaBounds};
pub use trajectory::Trajectory;

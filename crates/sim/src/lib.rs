//! Physics for autolfd: a 7-DoF arm loaded from URDF into rapier3d tracks adapted trajectories
//! with its peg or pusher, and tasks are scored by what the contacts do.
//!
//! [`arm`] is the arm's kinematic model in our own maths, [`ik`] its inverse kinematics,
//! [`world`] the rapier world with settings that make tight contacts right, [`convert`] the one
//! place where nalgebra meets rapier's glam types.

pub mod arm;
pub mod controller;
pub mod convert;
pub mod error;
pub mod ik;
pub mod peg;
pub mod peg_demo;
pub mod peg_run;
pub mod perturbation;
pub mod physics_labels;
pub mod push;
pub mod push_demo;
pub mod push_run;
pub mod reach;
pub mod scenario;
pub mod suite;
pub mod task_frame;
pub mod tuning;
pub mod world;

pub use error::{Result, SimError};
/// rapier, re-exported so that recorders read shapes with the same version.
pub use rapier3d;

//! Physics for autolfd: a 7-DoF arm loaded from URDF into rapier3d tracks adapted trajectories
//! with its peg or pusher, and tasks are scored by what the contacts do.
//!
//! [`arm`] is the arm's kinematic model in our own maths, [`ik`] its inverse kinematics,
//! [`world`] the rapier world with settings that make tight contacts right, [`description`]
//! the URDF with its meshes found, [`mesh`] meshes the project writes itself, [`tool`] what the
//! arm holds, [`visual`] what it looks like (for drawing), [`convert`] the one place where nalgebra meets rapier's glam types. A task is one
//! module implementing [`task::Task`] ([`peg`], [`push`]); tuning and scoring a run is the
//! `harness` crate's, so this crate depends on `lfd-core` and rapier only.

pub mod arm;
pub mod controller;
pub mod convert;
pub mod description;
pub mod error;
pub mod fields;
pub mod iiwa14;
pub mod ik;
pub mod mesh;
pub mod obstacle;
pub mod peg;
pub mod perturbation;
pub mod push;
pub mod reach;
pub mod robot;
pub mod scenario;
pub mod suite;
pub mod task;
pub mod task_frame;
pub mod tool;
pub mod visual;
pub mod world;

pub use error::{Result, SimError};
/// rapier, re-exported so that recorders read shapes with the same version.
pub use rapier3d;
pub use scenario::ScenarioFile;
pub use task::{Primitive, Task, TaskOutcome};

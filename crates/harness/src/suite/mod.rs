//! Scenario suites: randomised settings of every task (`sim::suite`) run for every metric and
//! optimizer, in parallel — the plan ([`plan`]), the jobs and records ([`job`]), their
//! execution ([`execute`]), the journal a long run resumes from ([`journal`], [`journaled`]) and what the
//! records say ([`report`]). `cargo xtask regress` is this module with flags, progress and files
//! around it.

pub mod execute;
pub mod job;
pub mod journal;
pub mod journaled;
pub mod plan;
pub mod report;

pub use execute::{Encoders, Executed, Scenarios, execute_all};
pub use job::{Job, JobKind, Record, TaskKind, Weights, physics_weights_name, random_thetas};
pub use journal::Journal;
pub use journaled::{JournalAt, JournalEvent, read_records, run_journaled, shard};
pub use plan::{PlanOptions, plan};

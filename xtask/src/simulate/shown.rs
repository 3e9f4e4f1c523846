//! [`Shown`]: what `sim` shows of a task beyond what every task shares; each task implements
//! it in its own module.

use std::path::{Path, PathBuf};

use anyhow::Result;
use harness::TaskRun;

/// What a recording shows of a setting besides the arm: boxes, and named desired points.
pub type SceneMarks = (viz::record::StaticBoxes, Vec<(&'static str, [f64; 3])>);

/// What `sim` shows of a task beyond what every task shares.
pub trait Shown: sim::Task {
    /// Loads the scenario file at `path`, its `package://` meshes searched in `package_paths`
    /// too.
    fn load(path: &Path, package_paths: &[PathBuf]) -> Result<Self>;
    /// The scenario's seed, to read or to override.
    fn seed_mut(&mut self) -> &mut u64;
    /// The scenario's settings, to run a selection of them.
    fn settings_mut(&mut self) -> &mut Vec<Self::Setting>;
    /// What a recording shows of `setting` besides the arm.
    fn marks(&self, setting: &Self::Setting) -> SceneMarks;
    /// Writes the figures of `runs` (demonstrated in the world as `demos`) into `dir`.
    fn figures(
        &self,
        dir: &Path,
        demos: &[lfd_core::Trajectory],
        runs: &[TaskRun<Self::Outcome>],
    ) -> Result<()>;
    /// The fields of a run's JSON object that describe this task's outcome.
    fn outcome_json(run: &TaskRun<Self::Outcome>) -> serde_json::Value;
    /// Prints `runs` as a table.
    fn print_table(runs: &[TaskRun<Self::Outcome>]) -> Result<()>;
}

/// The table as a fixed box of a recording.
pub fn table_box() -> (&'static str, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    (
        "table",
        vec![sim::world::TABLE_CENTRE],
        vec![sim::world::TABLE_HALF_EXTENTS],
    )
}

//! A suite's units of work and what each measured: the tasks, the weights a learned metric
//! uses, [`Job`], [`Record`], and the plan that lists a suite's jobs.

use lfd_core::{Theta, ThetaBounds};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sim::perturbation::Perturbation;
use sim::suite::SetKind;
use sim::task_frame::FrameChoice;
use tuner::MetricKind;

use crate::tuning::Plan;

/// The tasks a suite runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskKind {
    /// Peg-in-hole.
    Peg,
    /// Pushing.
    Push,
    /// Peg-in-hole into tilted holes (a suite whose peg scenario turns the tool): poses adapted.
    #[serde(rename = "peg_tilted")]
    PegTilted,
}

impl TaskKind {
    /// `peg`, `push` or `peg_tilted`.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::Peg => "peg",
            TaskKind::Push => "push",
            TaskKind::PegTilted => "peg_tilted",
        }
    }

    /// The classic metric the paper compares with on this task.
    pub fn baseline(self) -> MetricKind {
        match self {
            TaskKind::Peg | TaskKind::PegTilted => MetricKind::Mse,
            TaskKind::Push => MetricKind::Mle,
        }
    }
}

/// Which weights a learned-metric job tunes with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weights {
    /// The letter-trained encoder, scored over the coordinate planes.
    Letters,
    /// The task's physics-labelled encoder.
    Physics,
}

impl Weights {
    /// `letters` or `physics`.
    pub fn name(self) -> &'static str {
        match self {
            Weights::Letters => "letters",
            Weights::Physics => "physics",
        }
    }
}

/// One unit of work.
#[derive(Clone, Debug)]
pub struct Job {
    /// The task.
    pub task: TaskKind,
    /// Index of the setting in its scenario.
    pub setting: usize,
    /// The coordinates the primitive adapts in.
    pub frame: FrameChoice,
    /// The metric tuned (or scored, for untuned plans).
    pub metric: MetricKind,
    /// Which weights a learned metric uses.
    pub weights: Weights,
    /// `bo`, `gd`, a fixed `Theta` or the shape-preserving map.
    pub plan: Plan,
    /// What the record says the job was.
    pub kind: JobKind,
    /// Faults the job's scene runs under.
    pub perturbation: Perturbation,
}

/// Why a job runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobKind {
    /// A metric tuned `Theta`: the rates.
    Tuned,
    /// A random `Theta`: the AUCs.
    Random,
    /// A reference no metric chose (shape-preserving map, reference grid): the ceiling.
    Reference,
    /// A tuned job executed under a declared perturbation (`--perturb`): robustness.
    Perturbed,
}

impl JobKind {
    /// `tuned`, `random`, `reference` or `perturbed`.
    pub fn name(self) -> &'static str {
        match self {
            JobKind::Tuned => "tuned",
            JobKind::Random => "random",
            JobKind::Reference => "reference",
            JobKind::Perturbed => "perturbed",
        }
    }
}

/// What one job measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Record {
    /// The arm (its URDF's file stem).
    #[serde(default = "panda7")]
    pub robot: String,
    /// The task.
    pub task: TaskKind,
    /// The suite set.
    pub set: SetKind,
    /// The setting's name.
    pub setting: String,
    /// The coordinates the primitive adapted in.
    #[serde(default = "world_frame")]
    pub frame: FrameChoice,
    /// `tuned`, `random`, `reference` or `perturbed`.
    pub kind: String,
    /// The metric tuned.
    pub metric: MetricKind,
    /// `letters` or `physics` for learned-metric jobs, `-` otherwise.
    pub weights: String,
    /// `bo`, `gd`, `fixed` or `shape_map`.
    pub optimizer: tuner::OptimizerKind,
    /// The executed `Theta` (none for the shape-preserving map).
    pub theta: Option<Theta>,
    /// Whether the task succeeded.
    pub success: bool,
    /// The outcome class.
    pub class: String,
    /// How far the task ended from its goal (m): peg, the tip's lateral distance from the hole's
    /// axis at its top; push, the block's final distance from the target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task_error: Option<f64>,
    /// RMS distance of the simulated tip from its target while the path ran (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_rms: Option<f64>,
    /// What stopped the episode early (IK, the velocity limits, a blow-up), if anything.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abort: Option<String>,
    /// Push: distance of the executed path from the contact via-point (m).
    #[serde(default)]
    pub via_error: Option<f64>,
    /// The perturbation the scene ran under (absent: nominal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perturbation: Option<String>,
    /// Learned cost of the executed trajectory with the letter weights.
    pub learned: Option<f64>,
    /// Learned cost with the physics weights, where loaded.
    pub learned_physics: Option<f64>,
    /// MSE (peg) or MLE (push) of the executed trajectory.
    pub baseline: f64,
    /// Discrete Fréchet distance to the reference.
    pub frechet: f64,
    /// Wall time of the job (s).
    pub wall_seconds: f64,
}

/// Records written before the robot was recorded ran the repository's arm.
fn panda7() -> String {
    "panda7".into()
}

/// Records written before task frames existed adapted in the world.
fn world_frame() -> FrameChoice {
    FrameChoice::World
}

/// File name of a task's physics-labelled weights.
pub fn physics_weights_name(task: TaskKind) -> String {
    format!("{}-physics.safetensors", task.name())
}

/// `count` log-uniform random `Theta` in the default bounds for one setting, seeded.
pub fn random_thetas(seed: u64, task: TaskKind, setting: usize, count: usize) -> Vec<Theta> {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (setting as u64) << 8 ^ (task as u64) << 32 ^ 0x7e7a);
    (0..count)
        .map(|_| ThetaBounds::DEFAULT.sample_log_uniform(&mut rng))
        .collect()
}

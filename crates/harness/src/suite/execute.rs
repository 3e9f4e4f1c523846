//! Executing a suite's jobs: the drawn scenarios with their demonstrations per frame, the
//! encoders, and one generic run per job scored by every metric.

use lfd_core::{Theta, Trajectory, metrics};
use rayon::prelude::*;
use sim::TaskOutcome as _;
use sim::peg::PegScenario;
use sim::push::PushScenario;
use sim::suite::{SetKind, Suite};
use sim::task_frame::FrameChoice;
use tuner::MetricKind;

use super::job::{Job, Record, TaskKind, Weights};
use crate::error::{HarnessError, Result};
use crate::run::TaskDemos;
use crate::tuning::learned_cost;

/// The drawn scenarios of one set, with what their runs compare against in each frame.
pub struct Scenarios {
    set: SetKind,
    peg: PegScenario,
    push: Option<PushScenario>,
    /// Per frame drawn: the peg and the pushing demonstrations in its coordinates.
    frames: Vec<(FrameChoice, TaskDemos, Option<TaskDemos>)>,
}

impl Scenarios {
    /// Draws `set` of `suite`, with the demonstrations in each of `frames`.
    pub fn draw(suite: &Suite, set: SetKind, frames: &[FrameChoice]) -> Result<Self> {
        let (peg, _) = suite.peg_scenario(set)?;
        let push = suite.push_scenario(set)?;
        let frames = frames
            .iter()
            .map(|&f| {
                let push = push.as_ref().map(|p| TaskDemos::new(p, f)).transpose()?;
                Ok((f, TaskDemos::new(&peg, f)?, push))
            })
            .collect::<Result<_>>()?;
        Ok(Scenarios {
            set,
            peg,
            push,
            frames,
        })
    }

    /// Which peg task the suite's peg scenario is: tilted holes adapt poses.
    pub fn peg_kind(&self) -> TaskKind {
        if self.peg.adapts_poses() {
            TaskKind::PegTilted
        } else {
            TaskKind::Peg
        }
    }

    /// Number of settings of `task` (none for a task the suite does not run).
    pub fn settings(&self, task: TaskKind) -> usize {
        match task {
            TaskKind::Peg | TaskKind::PegTilted if task == self.peg_kind() => {
                self.peg.settings.len()
            }
            TaskKind::Peg | TaskKind::PegTilted => 0,
            TaskKind::Push => self.push.as_ref().map_or(0, |p| p.settings.len()),
        }
    }

    fn frame(&self, frame: FrameChoice) -> Result<&(FrameChoice, TaskDemos, Option<TaskDemos>)> {
        self.frames.iter().find(|f| f.0 == frame).ok_or_else(|| {
            HarnessError::Invalid(format!("the {} frame was not drawn", frame.name()))
        })
    }

    /// What the metrics of `task` compare with in `frame`: the demonstration or the GMR mean.
    pub fn reference(&self, task: TaskKind, frame: FrameChoice) -> Result<&Trajectory> {
        let (_, peg, push) = self.frame(frame)?;
        Ok(match task {
            TaskKind::Peg | TaskKind::PegTilted => peg.target(),
            TaskKind::Push => push_part(push.as_ref())?.target(),
        })
    }
}

/// The letter encoder and, where trained, each task's physics-labelled encoder.
pub struct Encoders {
    letters: siamese::Encoder,
    peg_physics: Option<siamese::Encoder>,
    push_physics: Option<siamese::Encoder>,
}

impl Encoders {
    /// The letter encoder and each task's physics-labelled one where there is one.
    pub fn new(
        letters: siamese::Encoder,
        peg_physics: Option<siamese::Encoder>,
        push_physics: Option<siamese::Encoder>,
    ) -> Self {
        Encoders {
            letters,
            peg_physics,
            push_physics,
        }
    }

    /// The physics-labelled encoder of `task`, if one was loaded.
    pub fn physics(&self, task: TaskKind) -> Option<&siamese::Encoder> {
        match task {
            TaskKind::Peg => self.peg_physics.as_ref(),
            TaskKind::Push => self.push_physics.as_ref(),
            // trained on upright holes with the tool held: not for poses
            TaskKind::PegTilted => None,
        }
    }

    /// The encoder a job with `weights` on `task` tunes with.
    pub fn get(&self, task: TaskKind, weights: Weights) -> Option<&siamese::Encoder> {
        match weights {
            Weights::Letters => Some(&self.letters),
            Weights::Physics => self.physics(task),
        }
    }
}

/// The suite's pushing part, or the error for a suite without `[push]`.
fn push_part<T>(push: Option<&T>) -> Result<&T> {
    push.ok_or_else(|| HarnessError::Invalid("the suite has no [push] table".into()))
}

/// One executed job.
pub struct Executed {
    /// What it measured.
    pub record: Record,
    /// The executed trajectory in the coordinates it was adapted in.
    pub adapted: Trajectory,
    /// Its outcome class.
    pub class: &'static str,
}

/// Runs `jobs` in parallel on `threads` workers (all cores by default), in job order; `done`
/// with each job's index and result as it finishes.
/// `done`'s error type is the caller's (a journal's write error, say); a job's error converts
/// into it.
pub fn execute_all<E: From<HarnessError> + Send>(
    scenarios: &Scenarios,
    jobs: &[Job],
    encoders: &Encoders,
    threads: Option<usize>,
    done: &(dyn Fn(usize, &Executed) -> std::result::Result<(), E> + Sync),
) -> std::result::Result<Vec<Executed>, E> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| HarnessError::Invalid(format!("starting the worker threads: {e}")))?;
    let results: Vec<std::result::Result<Executed, E>> = pool.install(|| {
        jobs.par_iter()
            .enumerate()
            .map(|(k, job)| {
                let executed = execute(scenarios, job, encoders)?;
                done(k, &executed)?;
                Ok(executed)
            })
            .collect()
    });
    results.into_iter().collect()
}

/// Adapts as one job says, executes it and scores it with every metric.
fn execute(scenarios: &Scenarios, job: &Job, encoders: &Encoders) -> Result<Executed> {
    let started = std::time::Instant::now();
    let encoder = encoders.get(job.task, job.weights).ok_or_else(|| {
        HarnessError::Invalid(format!(
            "no physics-labelled weights for the {} task",
            job.task.name()
        ))
    })?;
    let (_, peg_demos, push_demos) = scenarios.frame(job.frame)?;
    let run = match job.task {
        TaskKind::Peg | TaskKind::PegTilted => run_job(&scenarios.peg, peg_demos, job, encoder)?,
        TaskKind::Push => run_job(
            push_part(scenarios.push.as_ref())?,
            push_part(push_demos.as_ref())?,
            job,
            encoder,
        )?,
    };
    let JobRun {
        setting,
        optimizer,
        theta,
        success,
        class,
        task_error,
        tracking_rms,
        abort,
        baseline,
        learned: tuned_learned,
        via_error,
        adapted,
    } = run;
    let reference = scenarios.reference(job.task, job.frame)?;
    // The run already scored the trajectory with the job's own weights; score it with the other.
    let (learned, learned_physics) = match job.weights {
        Weights::Letters => (
            tuned_learned,
            learned_cost(encoders.physics(job.task), reference, &adapted)?,
        ),
        Weights::Physics => (
            learned_cost(Some(&encoders.letters), reference, &adapted)?,
            tuned_learned,
        ),
    };
    let robot = match job.task {
        TaskKind::Peg | TaskKind::PegTilted => &scenarios.peg.robot,
        TaskKind::Push => &push_part(scenarios.push.as_ref())?.robot,
    };
    let record = Record {
        robot: robot.name(),
        task: job.task,
        set: scenarios.set,
        setting,
        frame: job.frame,
        kind: job.kind.name().into(),
        metric: job.metric,
        weights: if job.metric == MetricKind::Learned {
            job.weights.name().into()
        } else {
            "-".into()
        },
        optimizer,
        theta,
        success,
        class: class.into(),
        task_error: task_error.is_finite().then_some(task_error),
        tracking_rms: tracking_rms.is_finite().then_some(tracking_rms),
        abort,
        via_error,
        perturbation: (!job.perturbation.is_none()).then(|| job.perturbation.name()),
        learned,
        learned_physics,
        baseline,
        frechet: metrics::frechet(&adapted, reference)?,
        wall_seconds: started.elapsed().as_secs_f64(),
    };
    Ok(Executed {
        record,
        adapted,
        class,
    })
}

/// What a job's run gave, whatever its task.
struct JobRun {
    setting: String,
    optimizer: tuner::OptimizerKind,
    theta: Option<Theta>,
    success: bool,
    class: &'static str,
    task_error: f64,
    tracking_rms: f64,
    abort: Option<String>,
    baseline: f64,
    learned: Option<f64>,
    via_error: Option<f64>,
    adapted: Trajectory,
}

/// Runs `job` on `task` (its scene under the job's perturbation).
fn run_job<T: sim::Task>(
    task: &T,
    demos: &TaskDemos,
    job: &Job,
    encoder: &siamese::Encoder,
) -> Result<JobRun> {
    let setting = &task.settings()[job.setting];
    let name = T::setting_name(setting);
    let run = crate::run::run_setting(
        &task.perturbed(job.perturbation),
        demos,
        setting,
        job.metric,
        &job.plan,
        Some(encoder),
        |_| {},
    )
    .map_err(|e| HarnessError::Setting {
        task: T::NAME,
        setting: name.to_string(),
        source: Box::new(e),
    })?;
    Ok(JobRun {
        setting: run.setting,
        optimizer: run.optimizer,
        theta: run.tuning.map(|t| t.best_theta),
        success: run.outcome.success(),
        class: run.outcome.class_name(),
        task_error: run.outcome.task_error(),
        tracking_rms: run.outcome.tracking_rms(),
        abort: run.outcome.abort().map(str::to_string),
        baseline: run.baseline_cost,
        learned: run.learned_cost,
        via_error: run.constraint_errors.via.first().copied(),
        adapted: run.adapted_in_frame,
    })
}

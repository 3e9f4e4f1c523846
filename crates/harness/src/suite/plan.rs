//! The job list of a suite: which combinations run on which settings.

use sim::perturbation::Perturbation;
use sim::task_frame::FrameChoice;
use tuner::MetricKind;

use super::execute::{Encoders, Scenarios};
use super::job::{Job, JobKind, TaskKind, Weights, random_thetas};
use crate::tuning::{Plan, reference_plans};
use tuner::Optimizer;

/// What a suite runs besides its tuned jobs.
#[derive(Clone, Debug)]
pub struct PlanOptions {
    /// The optimizers every tuned combination runs with (in order).
    pub optimizers: Vec<Optimizer>,
    /// Random-`Theta` runs per setting (for the AUCs).
    pub random_thetas: usize,
    /// Whether every tuned job also runs under each declared perturbation.
    pub perturb: bool,
    /// The suite's seed (random `Theta`, tip-target noise).
    pub seed: u64,
}

/// The job list of a suite in `frames`: per frame, task and setting, the learned metric with
/// every available weights and the task's baseline tuned by each optimizer (each followed by
/// its perturbed runs when asked), then the random-`Theta` runs, then the references.
pub fn plan(
    scenarios: &Scenarios,
    encoders: &Encoders,
    frames: &[FrameChoice],
    options: &PlanOptions,
) -> Vec<Job> {
    let references = reference_plans();
    let mut jobs = Vec::new();
    for &frame in frames {
        for task in [TaskKind::Peg, TaskKind::PegTilted, TaskKind::Push] {
            if scenarios.settings(task) == 0 {
                continue;
            }
            let mut learned = vec![(MetricKind::Learned, Weights::Letters)];
            if encoders.physics(task).is_some() {
                learned.push((MetricKind::Learned, Weights::Physics));
            }
            learned.push((task.baseline(), Weights::Letters));
            for setting in 0..scenarios.settings(task) {
                let job = |metric, weights, plan, kind| Job {
                    task,
                    setting,
                    frame,
                    metric,
                    weights,
                    plan,
                    kind,
                    perturbation: Perturbation::NONE,
                };
                for &(metric, weights) in &learned {
                    for optimizer in &options.optimizers {
                        let plan = Plan::Adapt(*optimizer);
                        jobs.push(job(metric, weights, plan, JobKind::Tuned));
                        if options.perturb {
                            for perturbation in sim::perturbation::declared(options.seed) {
                                jobs.push(Job {
                                    perturbation,
                                    ..job(metric, weights, plan, JobKind::Perturbed)
                                });
                            }
                        }
                    }
                }
                for theta in random_thetas(options.seed, task, setting, options.random_thetas) {
                    let plan = Plan::Adapt(Optimizer::Fixed(theta));
                    jobs.push(job(
                        MetricKind::Learned,
                        Weights::Letters,
                        plan,
                        JobKind::Random,
                    ));
                }
                for plan in &references {
                    jobs.push(job(
                        MetricKind::Learned,
                        Weights::Letters,
                        *plan,
                        JobKind::Reference,
                    ));
                }
            }
        }
    }
    jobs
}

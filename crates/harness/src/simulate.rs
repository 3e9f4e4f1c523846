//! `sim <task>` as a library: a scenario file's settings, each tuned with the learned metric
//! and the task's classic one and executed in physics ([`tuned_runs`]), and the JSON report of
//! the runs and the settings' ceilings ([`report_json`]).

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{Value, json};
use sim::controller::{PhaseTracking, SceneFrame};
use sim::peg::{PegOutcome, PegScenario};
use sim::push::{PushOutcome, PushScenario};
use sim::{ScenarioFile, Task};
use tuner::{MetricKind, Optimizer};

use crate::ceiling::{Attainable, SettingCeiling, metric_rates};
use crate::error::{HarnessError, Result};
use crate::run::{TaskDemos, TaskRun, baseline, check_metric, run_setting};
use crate::tuning::Plan;

/// What `sim` reports of a task read from a scenario file.
pub trait Scenario: ScenarioFile {
    /// The fields of a run's JSON object that describe this task's outcome.
    fn outcome_json(run: &TaskRun<Self::Outcome>) -> Value;
    /// `runs` as the table `sim` prints, a line per run.
    fn table(runs: &[TaskRun<Self::Outcome>]) -> String;
}

impl Scenario for PegScenario {
    fn outcome_json(run: &TaskRun<PegOutcome>) -> Value {
        let o = &run.outcome;
        let mut value = json!({
            "insertion_depth": o.insertion_depth,
            "lateral_error": o.lateral_error,
            "axis_error": o.axis_error,
            "max_contact_force": o.max_contact_force,
            "protective_stop": o.protective_stop,
            "tracking_rms": o.tracking_rms,
            "tracking_phases": o.tracking_phases,
            "slowdown": o.slowdown,
            "abort": o.abort,
        });
        if let (Some(hit), Some(map)) = (&o.obstacle_contact, value.as_object_mut()) {
            map.insert("obstacle_contact".into(), json!(hit));
        }
        value
    }

    fn table(runs: &[TaskRun<PegOutcome>]) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<20} {:<8} {:<8} {:<12} {:>9} {:>9} {:>7} {:>9} {:>9} {:>9} {:>9} {:>10} {:>7}",
            "setting",
            "metric",
            "success",
            "class",
            "depth mm",
            "lat. mm",
            "axis °",
            "force N",
            "track mm",
            "desc. mm",
            "learned",
            "mse",
            "wall s"
        );
        for run in runs {
            let o = &run.outcome;
            let _ = writeln!(
                out,
                "{:<20} {:<8} {:<8} {:<12} {:>9.1} {:>9.2} {:>7.1} {:>9.0} {:>9.3} {:>9.3} {:>9.2} {:>10.2e} {:>7.2}",
                run.setting,
                run.metric.name(),
                if o.success { "yes" } else { "no" },
                o.class.name(),
                o.insertion_depth * 1e3,
                o.lateral_error * 1e3,
                o.axis_error,
                o.max_contact_force,
                o.tracking_rms * 1e3,
                PhaseTracking::rms_of(&o.tracking_phases, "descent").unwrap_or(f64::NAN) * 1e3,
                run.learned_cost.unwrap_or(f64::NAN),
                run.baseline_cost,
                run.tuning_seconds + run.physics_seconds
            );
        }
        out
    }
}

impl Scenario for PushScenario {
    fn outcome_json(run: &TaskRun<PushOutcome>) -> Value {
        let o = &run.outcome;
        json!({
            "target_error": o.target_error,
            "tilt": o.tilt,
            "contact_steps": o.contact_steps,
            "tracking_rms": o.tracking_rms,
            "tracking_phases": o.tracking_phases,
            "slowdown": o.slowdown,
            "constraint_errors": run.constraint_errors,
            "abort": o.abort,
        })
    }

    fn table(runs: &[TaskRun<PushOutcome>]) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<14} {:<8} {:<8} {:<13} {:>10} {:>8} {:>9} {:>8} {:>8} {:>9} {:>9} {:>9} {:>10} {:>7}",
            "setting",
            "metric",
            "success",
            "class",
            "target mm",
            "tilt °",
            "contacts",
            "via mm",
            "end mm",
            "track mm",
            "push mm",
            "learned",
            "mle",
            "wall s"
        );
        for r in runs {
            let o = &r.outcome;
            let e = &r.constraint_errors;
            let _ = writeln!(
                out,
                "{:<14} {:<8} {:<8} {:<13} {:>10.1} {:>8.1} {:>9} {:>8.1} {:>8.1} {:>9.3} {:>9.3} {:>9.2} {:>10.3e} {:>7.2}",
                r.setting,
                r.metric.name(),
                if o.success { "yes" } else { "no" },
                o.class.name(),
                o.target_error * 1e3,
                o.tilt.to_degrees(),
                o.contact_steps,
                e.via.first().copied().unwrap_or(f64::NAN) * 1e3,
                e.end.unwrap_or(f64::NAN) * 1e3,
                o.tracking_rms * 1e3,
                PhaseTracking::rms_of(&o.tracking_phases, "push").unwrap_or(f64::NAN) * 1e3,
                r.learned_cost.unwrap_or(f64::NAN),
                r.baseline_cost,
                r.tuning_seconds + r.physics_seconds
            );
        }
        out
    }
}

/// Keeps the settings of `task` that `names` name, in the scenario's order (all when `names`
/// is empty); a name the scenario (read from `path`) lacks is an error listing those it has.
pub fn select_settings<T: Scenario>(task: &mut T, names: &[String], path: &Path) -> Result<()> {
    if names.is_empty() {
        return Ok(());
    }
    let settings = task.settings_mut();
    let known: Vec<&str> = settings.iter().map(|s| T::setting_name(s)).collect();
    if let Some(unknown) = names.iter().find(|n| !known.contains(&n.as_str())) {
        return Err(HarnessError::Invalid(format!(
            "--setting {unknown}: {} has no such setting (it has {})",
            path.display(),
            known.join(", ")
        )));
    }
    settings.retain(|s| names.iter().any(|n| n == T::setting_name(s)));
    Ok(())
}

/// The metrics `sim` tunes `task` with: those asked for, or the learned metric and the task's
/// baseline; a metric the task cannot be compared with is refused before any run.
pub fn task_metrics<T: Task>(task: &T, asked: &[MetricKind]) -> Result<Vec<MetricKind>> {
    let metrics: Vec<MetricKind> = if asked.is_empty() {
        vec![MetricKind::Learned, baseline(task.primitive())]
    } else {
        asked.to_vec()
    };
    for &metric in &metrics {
        check_metric::<T>(task.primitive(), metric)
            .map_err(|e| HarnessError::Invalid(format!("--metric {}: {e}", metric.name())))?;
    }
    Ok(metrics)
}

/// What [`tuned_runs`] tells its observer, run by run (a run is named `setting/metric`).
pub enum RunEvent<'a, T: Task> {
    /// Run `name` of `setting` starts tuning.
    Begin(&'a str, &'a T::Setting),
    /// One physics step of run `name`.
    Frame(&'a str, &'a SceneFrame<'a>),
    /// Run `name` has finished.
    End(&'a str, &'a TaskRun<T::Outcome>),
}

/// Tunes every setting of `task` with each of `metrics` and executes the result; `observe`
/// sees each run begin, step and end (its error ends the runs).
pub fn tuned_runs<T: Task, E: From<HarnessError>>(
    task: &T,
    demos: &TaskDemos,
    metrics: &[MetricKind],
    optimizer: Optimizer,
    encoder: &siamese::Encoder,
    observe: &mut dyn FnMut(RunEvent<'_, T>) -> std::result::Result<(), E>,
) -> std::result::Result<Vec<TaskRun<T::Outcome>>, E> {
    let mut runs = Vec::new();
    for setting in task.settings() {
        let name = T::setting_name(setting);
        for &kind in metrics {
            let run_name = format!("{name}/{}", kind.name());
            observe(RunEvent::Begin(&run_name, setting))?;
            let mut failed = None;
            let run = run_setting(
                task,
                demos,
                setting,
                kind,
                &Plan::Adapt(optimizer),
                Some(encoder),
                |frame| {
                    if failed.is_none()
                        && let Err(e) = observe(RunEvent::Frame(&run_name, frame))
                    {
                        failed = Some(e);
                    }
                },
            )
            .map_err(|e| {
                HarnessError::Invalid(format!("setting `{name}` with {}: {e}", kind.name()))
            })?;
            if let Some(e) = failed {
                return Err(e);
            }
            observe(RunEvent::End(&run_name, &run))?;
            runs.push(run);
        }
    }
    Ok(runs)
}

/// A run as the `--json` report gives it: what every task's run holds, its outcome's fields,
/// and its costs under the learned metric and the classic one (`baseline`).
fn run_json<T: Scenario>(run: &TaskRun<T::Outcome>, baseline: &str) -> Value {
    use sim::TaskOutcome;
    let o = &run.outcome;
    let mut value = json!({
        "setting": run.setting,
        "metric": run.metric.name(),
        "optimizer": run.optimizer,
        "theta": run.tuning.as_ref().map(|t| t.best_theta),
        "initial_theta": run.tuning.as_ref().map(|t| t.initial_theta),
        "success": o.success(),
        "failure_class": if o.success() { None } else { Some(o.class_name()) },
        "class": o.class_name(),
        "costs": { "learned": run.learned_cost, baseline: run.baseline_cost },
        "tuned_cost": run.tuning.as_ref().map(|t| t.best_cost),
        "evaluations": run.tuning.as_ref().map_or(0, |t| t.history.len()),
        "tuning_seconds": run.tuning_seconds,
        "physics_seconds": run.physics_seconds,
        "wall_seconds": run.tuning_seconds + run.physics_seconds,
    });
    if let (Some(all), Value::Object(own)) = (value.as_object_mut(), T::outcome_json(run)) {
        all.extend(own);
    }
    value
}

/// One setting's ceiling as the report gives it.
fn ceiling_json(c: &SettingCeiling) -> Value {
    json!({
        "setting": c.setting,
        "attainable": c.attainable(),
        "shape_map": { "success": c.shape_map.0, "class": c.shape_map.1 },
        "grid_successes": c.grid_successes,
        "grid_size": c.grid_size,
    })
}

/// Where `sim` ran: the scenario file, its seed, the optimizer and the frame.
pub struct RunContext<'a> {
    /// The scenario file.
    pub scenario: &'a Path,
    /// The seed of the demonstrations and the optimizer.
    pub seed: u64,
    /// The optimizer.
    pub optimizer: Optimizer,
    /// The coordinates the primitive adapted in.
    pub frame: sim::task_frame::FrameChoice,
}

/// Each metric's successes over all settings and over the attainable ones.
pub fn rates<O: sim::TaskOutcome>(
    runs: &[TaskRun<O>],
    ceilings: &[SettingCeiling],
) -> std::collections::BTreeMap<String, crate::ceiling::MetricRate> {
    metric_rates(
        ceilings,
        runs.iter()
            .map(|r| (r.setting.as_str(), r.metric.name(), r.outcome.success())),
    )
}

/// The `sim --json` report: the runs, the settings' ceilings and the rates beside them.
pub fn report_json<T: Scenario>(
    task: &T,
    context: &RunContext,
    runs: &[TaskRun<T::Outcome>],
    ceilings: &[SettingCeiling],
    wall_seconds: f64,
) -> Value {
    let baseline = baseline(task.primitive()).name();
    json!({
        "scenario": context.scenario.display().to_string(),
        "seed": context.seed,
        "optimizer": context.optimizer.kind(),
        "frame": context.frame.name(),
        "runs": runs.iter().map(|r| run_json::<T>(r, baseline)).collect::<Vec<_>>(),
        "references": ceilings.iter().map(ceiling_json).collect::<Vec<_>>(),
        "attainable": Attainable::of(ceilings),
        "rates": rates(runs, ceilings),
        "wall_seconds": wall_seconds,
    })
}

/// The settings' ceilings and each metric's rates beside them, as `sim` prints them.
pub fn ceiling_table<O: sim::TaskOutcome>(
    runs: &[TaskRun<O>],
    ceilings: &[SettingCeiling],
) -> String {
    let mut out = String::new();
    for c in ceilings {
        let _ = writeln!(
            out,
            "reference  {:<20} shape map {:<13} grid {:>2}/{} succeed -> {}",
            c.setting,
            c.shape_map.1,
            c.grid_successes,
            c.grid_size,
            if c.attainable() {
                "attainable"
            } else {
                "not attainable"
            }
        );
    }
    let attainable = Attainable::of(ceilings);
    let _ = writeln!(
        out,
        "attainable {}/{} settings",
        attainable.attainable, attainable.settings
    );
    for (metric, r) in rates(runs, ceilings) {
        let _ = writeln!(
            out,
            "{metric:<20} {}/{} over all settings, {}/{} over the attainable ones",
            r.successes, r.runs, r.attainable_successes, r.attainable_runs
        );
    }
    out
}

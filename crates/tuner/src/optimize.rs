//! Gradient descent and Bayesian optimization over `[ln k_h, ln lambda]`.

use lfd_core::{Theta, ThetaBounds};
use serde::{Deserialize, Serialize};

use crate::{MetricKind, Objective, Result, TuneError};

/// Gradient descent settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GdConfig {
    /// Updates (the paper: about 30).
    pub iterations: usize,
    /// Step per unit of log-space gradient (default 0.5).
    pub learning_rate: f64,
    /// Largest step in log space (default 1.0, i.e. a factor e per update).
    pub max_step: f64,
    /// Adam instead of plain gradient descent (then `learning_rate` is Adam's step size).
    pub adam: bool,
    /// Backtracking (Armijo) line search: a step that does not lower the cost enough is halved,
    /// up to [`MAX_HALVINGS`] times, and only a descending step is taken; every trial is an
    /// evaluation in the history. Off: the paper's fixed-step descent.
    #[serde(default)]
    pub line_search: bool,
    /// Where to start.
    pub init: Theta,
}

impl Default for GdConfig {
    fn default() -> Self {
        GdConfig {
            iterations: 30,
            learning_rate: 0.5,
            max_step: 1.0,
            adam: false,
            line_search: false,
            init: Theta::DEFAULT,
        }
    }
}

impl GdConfig {
    /// Which of the descents this is: `gd`, `adam`, `gd-ls` or `adam-ls`.
    pub fn kind(&self) -> OptimizerKind {
        match (self.adam, self.line_search) {
            (false, false) => OptimizerKind::Gd,
            (true, false) => OptimizerKind::Adam,
            (false, true) => OptimizerKind::GdLs,
            (true, true) => OptimizerKind::AdamLs,
        }
    }
}

/// How a run chose the `Theta` it executed, by name, as command lines, records and reports
/// carry it. The variants are in the alphabetical order of their names (reports sort by them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum OptimizerKind {
    /// Adam with exact gradients.
    #[serde(rename = "adam")]
    Adam,
    /// Adam with a backtracking (Armijo) line search: only descending steps.
    #[serde(rename = "adam-ls")]
    #[cfg_attr(feature = "clap", value(name = "adam-ls"))]
    AdamLs,
    /// Bayesian optimization (Matérn 5/2, expected improvement; 100 evaluations unless told).
    #[serde(rename = "bo")]
    Bo,
    /// No tuning: a given `Theta`.
    #[serde(rename = "fixed")]
    #[cfg_attr(feature = "clap", value(skip))]
    Fixed,
    /// Plain gradient descent with exact gradients, the paper's fixed step (30 updates unless
    /// told).
    #[serde(rename = "gd")]
    Gd,
    /// Gradient descent with a backtracking (Armijo) line search: only descending steps.
    #[serde(rename = "gd-ls")]
    #[cfg_attr(feature = "clap", value(name = "gd-ls"))]
    GdLs,
    /// No primitive and no `Theta`: the demonstration's shape-preserving map onto a setting,
    /// one of the references that say whether a setting is attainable.
    #[serde(rename = "shape_map")]
    #[cfg_attr(feature = "clap", value(skip))]
    ShapeMap,
}

impl OptimizerKind {
    /// The name: `adam`, `adam-ls`, `bo`, `fixed`, `gd`, `gd-ls` or `shape_map`.
    pub fn name(self) -> &'static str {
        match self {
            OptimizerKind::Adam => "adam",
            OptimizerKind::AdamLs => "adam-ls",
            OptimizerKind::Bo => "bo",
            OptimizerKind::Fixed => "fixed",
            OptimizerKind::Gd => "gd",
            OptimizerKind::GdLs => "gd-ls",
            OptimizerKind::ShapeMap => "shape_map",
        }
    }
}

impl std::fmt::Display for OptimizerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An optimizer with its settings: what tunes `Theta`, or the `Theta` a run fixes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Optimizer {
    /// Gradient descent with exact gradients (plain, Adam, with or without a line search).
    Gd(GdConfig),
    /// Bayesian optimization.
    Bo(BoConfig),
    /// No tuning: this `Theta` (the regress suite's random-Theta runs).
    Fixed(Theta),
}

impl Optimizer {
    /// The optimizer `kind` with its defaults: `iterations` updates or evaluations (default 30
    /// for the descents, 100 for BO), BO seeded by `seed`. `fixed` and `shape_map` name no
    /// optimizer to build.
    pub fn of_kind(kind: OptimizerKind, iterations: Option<usize>, seed: u64) -> Result<Self> {
        let gd = |adam, line_search| {
            Optimizer::Gd(GdConfig {
                iterations: iterations.unwrap_or(30),
                adam,
                line_search,
                ..GdConfig::default()
            })
        };
        Ok(match kind {
            OptimizerKind::Gd => gd(false, false),
            OptimizerKind::GdLs => gd(false, true),
            OptimizerKind::Adam => gd(true, false),
            OptimizerKind::AdamLs => gd(true, true),
            OptimizerKind::Bo => Optimizer::Bo(BoConfig {
                evaluations: iterations.unwrap_or(100),
                seed,
                ..BoConfig::default()
            }),
            OptimizerKind::Fixed | OptimizerKind::ShapeMap => {
                return Err(TuneError::Invalid(format!(
                    "`{kind}` is no optimizer to tune with; choose gd, gd-ls, adam, adam-ls or bo"
                )));
            }
        })
    }

    /// Which optimizer.
    pub fn kind(&self) -> OptimizerKind {
        match self {
            Optimizer::Gd(c) => c.kind(),
            Optimizer::Bo(_) => OptimizerKind::Bo,
            Optimizer::Fixed(_) => OptimizerKind::Fixed,
        }
    }

    /// Minimises `objective` within `bounds` (a fixed `Theta` is evaluated once).
    pub fn minimise(&self, objective: &Objective, bounds: &ThetaBounds) -> Result<TuneReport> {
        match self {
            Optimizer::Gd(config) => gradient_descent(objective, bounds, config),
            Optimizer::Bo(config) => bayesian_optimization(objective, bounds, config),
            Optimizer::Fixed(theta) => {
                let cost = objective.value(*theta)?;
                TuneReport::from_history(
                    OptimizerKind::Fixed,
                    objective.kind(),
                    vec![Evaluation {
                        theta: *theta,
                        cost,
                    }],
                )
            }
        }
    }
}

/// Halvings of one step a line search tries before it stops at a point no step lowers.
pub const MAX_HALVINGS: usize = 8;

/// Most gradient-descent updates one run may ask for.
pub const MAX_GD_ITERATIONS: usize = 10_000;
/// Most BO evaluations one run may ask for.
pub const MAX_BO_EVALUATIONS: usize = 2_000;

/// Fraction of the descent the gradient predicts that a line-search step must achieve.
const ARMIJO: f64 = 1e-4;

/// Minimises `objective` by gradient descent from `config.init`, in log space, clamped to
/// `bounds`. Every evaluation is recorded.
pub fn gradient_descent(
    objective: &Objective,
    bounds: &ThetaBounds,
    config: &GdConfig,
) -> Result<TuneReport> {
    if !(config.learning_rate.is_finite() && config.learning_rate > 0.0) {
        return Err(TuneError::Invalid(format!(
            "the learning rate must be a finite positive number (a negative one ascends), got {}",
            config.learning_rate
        )));
    }
    if config.iterations > MAX_GD_ITERATIONS {
        return Err(TuneError::Invalid(format!(
            "{} gradient-descent updates asked for; at most {MAX_GD_ITERATIONS} (each is an \
             adaptation with exact derivatives, milliseconds to tens of milliseconds)",
            config.iterations
        )));
    }
    let lb = bounds.log_box();
    let clamp = |x: [f64; 2]| [x[0].clamp(lb[0].0, lb[0].1), x[1].clamp(lb[1].0, lb[1].1)];
    let mut history = Vec::with_capacity(config.iterations + 1);
    let mut evaluate = |x: [f64; 2]| -> Result<(f64, [f64; 2])> {
        let theta = Theta::from_log(x);
        let (cost, g) = objective.value_and_log_gradient(theta)?;
        history.push(Evaluation { theta, cost });
        Ok((cost, g))
    };
    let mut x = bounds.clamp(config.init).to_log();
    let (mut cost, mut g) = evaluate(x)?;
    let (mut m, mut v) = ([0.0; 2], [0.0; 2]);
    for it in 0..config.iterations {
        if !g.iter().all(|v| v.is_finite()) {
            break;
        }
        let mut step = if config.adam {
            let t = (it + 1) as i32;
            let mut s = [0.0; 2];
            for i in 0..2 {
                m[i] = 0.9 * m[i] + 0.1 * g[i];
                v[i] = 0.999 * v[i] + 0.001 * g[i] * g[i];
                let mh = m[i] / (1.0 - 0.9f64.powi(t));
                let vh = v[i] / (1.0 - 0.999f64.powi(t));
                s[i] = -config.learning_rate * mh / (vh.sqrt() + 1e-8);
            }
            s
        } else {
            [-config.learning_rate * g[0], -config.learning_rate * g[1]]
        };
        let norm = step[0].hypot(step[1]);
        if norm > config.max_step {
            step = [
                step[0] * config.max_step / norm,
                step[1] * config.max_step / norm,
            ];
        }
        if !config.line_search {
            // a step into an infeasible Theta (limits that cannot hold there) ends the descent
            // at the last feasible point
            match evaluate(clamp([x[0] + step[0], x[1] + step[1]])) {
                Ok(next) => {
                    x = clamp([x[0] + step[0], x[1] + step[1]]);
                    (cost, g) = next;
                }
                Err(_) => break,
            }
            continue;
        }
        let mut descended = false;
        for _ in 0..=MAX_HALVINGS {
            let trial = clamp([x[0] + step[0], x[1] + step[1]]);
            let predicted = g[0] * (trial[0] - x[0]) + g[1] * (trial[1] - x[1]);
            if trial == x || predicted >= 0.0 {
                break;
            }
            // an infeasible trial (limits that cannot hold there) is a step too long
            let Ok((c, gt)) = evaluate(trial) else {
                step = [0.5 * step[0], 0.5 * step[1]];
                continue;
            };
            if c <= cost + ARMIJO * predicted {
                (x, cost, g, descended) = (trial, c, gt, true);
                break;
            }
            step = [0.5 * step[0], 0.5 * step[1]];
        }
        if !descended {
            break;
        }
    }
    TuneReport::from_history(config.kind(), objective.kind(), history)
}

/// Bayesian optimization settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoConfig {
    /// Total objective evaluations (the paper: 100).
    pub evaluations: usize,
    /// Size of the seeded Latin-hypercube initial design (default 10).
    pub initial: usize,
    /// Seed.
    pub seed: u64,
    /// Points proposed together and evaluated in parallel (default 2: one per core here;
    /// 1 is sequential BO). See [`crate::bo::Settings::batch`].
    #[serde(default = "default_batch")]
    pub batch: usize,
    /// Evaluated first, before the Latin hypercube (default: the reference defaults (6, 1)), so
    /// that BO's `initial_cost` is, as for gradient descent, the cost it improves on.
    #[serde(default = "default_start")]
    pub start: Option<Theta>,
}

fn default_start() -> Option<Theta> {
    Some(Theta::DEFAULT)
}

fn default_batch() -> usize {
    2
}

impl Default for BoConfig {
    fn default() -> Self {
        BoConfig {
            evaluations: 100,
            initial: 10,
            seed: 0,
            batch: default_batch(),
            start: default_start(),
        }
    }
}

/// Minimises `objective` by Bayesian optimization ([`crate::bo`]): a Matérn 5/2 Gaussian
/// process with a constant mean, expected improvement, a seeded Latin-hypercube initial design,
/// in log space within `bounds`. A `Theta` at which the adapter fails is recorded with a NaN
/// cost and modelled at the worst cost seen, so the surrogate avoids it.
pub fn bayesian_optimization(
    objective: &Objective,
    bounds: &ThetaBounds,
    config: &BoConfig,
) -> Result<TuneReport> {
    if config.evaluations > MAX_BO_EVALUATIONS {
        return Err(TuneError::Invalid(format!(
            "{} BO evaluations asked for; at most {MAX_BO_EVALUATIONS} (the surrogate GP is \
             refitted over every evaluation so far, cubic in their number)",
            config.evaluations
        )));
    }
    if config.batch == 0 || config.batch > config.evaluations {
        return Err(TuneError::Invalid(format!(
            "a BO batch of {} points: propose between 1 and the {} evaluations at once",
            config.batch, config.evaluations
        )));
    }
    if config.evaluations <= config.initial || config.initial < 3 {
        return Err(TuneError::Invalid(format!(
            "BO needs at least 3 initial points and more evaluations ({}) than initial points ({})",
            config.evaluations, config.initial
        )));
    }
    let lb = bounds.log_box();
    // exp(ln b) may round past the bound b
    let theta_at = |x: [f64; 2]| bounds.clamp(Theta::from_log(x));
    let failure = std::sync::Mutex::new(None::<String>);
    let evaluated = crate::bo::minimise(
        |x| {
            let theta = theta_at(x);
            match objective.value(theta) {
                Ok(c) if c.is_finite() => c,
                Ok(_) => f64::NAN,
                Err(e) => {
                    if let Ok(mut first) = failure.lock() {
                        first.get_or_insert(e.to_string());
                    }
                    f64::NAN
                }
            }
        },
        lb,
        crate::bo::Settings {
            evaluations: config.evaluations,
            initial: config.initial,
            seed: config.seed,
            batch: config.batch,
            first: config.start.map(|t| t.to_log()),
        },
    );
    let mut history: Vec<Evaluation> = evaluated
        .into_iter()
        .map(|(x, cost)| Evaluation {
            theta: theta_at(x),
            cost,
        })
        .collect();
    // the start went through the unit square and back: report it as given, not an ulp off
    if let (Some(start), Some(first)) = (config.start, history.first_mut()) {
        first.theta = bounds.clamp(start);
    }
    if history.iter().all(|e| !e.cost.is_finite()) {
        return Err(TuneError::Bo(
            failure
                .into_inner()
                .ok()
                .flatten()
                .unwrap_or_else(|| "every evaluation failed".into()),
        ));
    }
    TuneReport::from_history(OptimizerKind::Bo, objective.kind(), history)
}

/// One evaluation of the objective.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Where.
    pub theta: Theta,
    /// The cost there.
    pub cost: f64,
}

/// What a tuning run did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TuneReport {
    /// Which optimizer ran.
    pub optimizer: OptimizerKind,
    /// The metric minimised.
    pub metric: MetricKind,
    /// Starting point (GD) or the first evaluation (BO: [`BoConfig::start`] unless it is `None`,
    /// then the first design point).
    pub initial_theta: Theta,
    /// Cost at `initial_theta`.
    pub initial_cost: f64,
    /// Lowest cost found and where.
    pub best_theta: Theta,
    /// Lowest cost found.
    pub best_cost: f64,
    /// Every evaluation in order.
    pub history: Vec<Evaluation>,
}

impl TuneReport {
    fn from_history(
        optimizer: OptimizerKind,
        metric: MetricKind,
        history: Vec<Evaluation>,
    ) -> Result<Self> {
        let first = history
            .first()
            .cloned()
            .ok_or_else(|| TuneError::Invalid("no evaluations".into()))?;
        let best = history
            .iter()
            .filter(|e| e.cost.is_finite())
            .min_by(|a, b| a.cost.total_cmp(&b.cost))
            .cloned()
            .unwrap_or_else(|| first.clone());
        Ok(TuneReport {
            optimizer,
            metric,
            initial_theta: first.theta,
            initial_cost: first.cost,
            best_theta: best.theta,
            best_cost: best.cost,
            history,
        })
    }
}

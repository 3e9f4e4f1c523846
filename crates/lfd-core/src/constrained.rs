//! Enforcing [`Limits`] on a primitive's adaptation: the dual QP of a linearly constrained
//! primitive over a working set of dense-grid rows.
//!
//! Both primitives minimise a convex quadratic of their free variables (KMP its objective over
//! the feature weights; the DMP the GP prior norm of a change to its forcing term), and their
//! adapted samples are affine in those variables. A limit row `l(ξ) >= b` — a limit's normal
//! applied to the cubic Hermite curve through the samples at one check time — is then linear in
//! them, and the Lagrangian gives (Huang and Caldwell's LC-KMP; the same algebra for the DMP):
//!
//! ```text
//! ξ(β) = ξ0 + Σ_r β_r Δ_r          Δ_r: the primitive's representer of row r
//! Q_sr = l_s(Δ_r)                  symmetric positive semi-definite
//! min_β ½ βᵀQβ + βᵀ(l(ξ0) - b),    β_r >= 0 for half-space rows, free for plane rows
//! ```
//!
//! The QP is solved by clarabel (an interior-point solver for convex cone programs, pure Rust,
//! maintained, with certificates of infeasibility), then polished: the rows it leaves active
//! are solved as equalities, so they hold to rounding. Rows enter the working set where the
//! current solution breaks a limit on the dense check grid (each local maximum of a limit's
//! violation along the grid), until no check time is broken by more than [`ROW_TOLERANCE`] of
//! the path's size.
//!
//! `Theta` derivatives hold the active set fixed: `dβ_A = -Q_AA⁺ l_A(dξ0 + Σ β_r dΔ_r)`. Where
//! the active set changes the cost has a kink; the derivative is then the one of the side the
//! solution is on (a row that is tight with `β = 0` counts as inactive).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{LfdError, Result};
use crate::limits::{Limits, Quantity, Relation, Violation, hermite_weights};
use crate::trajectory::{ThetaDerivatives, Trajectory, TrajectoryTangent};

/// A row enters the working set where a limit is broken by more than this share of the path's
/// extent (positions) or of its extent per duration (velocities).
pub const ROW_TOLERANCE: f64 = 1e-9;
/// Rounds of adding rows before giving up.
const MAX_ROUNDS: usize = 60;
/// Working-set rows at most (each costs the primitive one solve).
const MAX_ROWS: usize = 4000;

/// One limit at one check time, as a linear functional of the adapted samples.
#[derive(Clone, Debug)]
pub(crate) struct Row {
    /// Which limit of the [`Limits`].
    pub limit: usize,
    /// Index of the check time.
    pub check: usize,
    /// First sample of the Hermite interval; the second is `next`.
    pub sample: usize,
    pub next: usize,
    /// Weights of `[p_i, v_i, p_next, v_next]`.
    pub weights: [f64; 4],
    /// The limit's unit normal.
    pub normal: DVector<f64>,
    /// The limit's offset over its normal's length.
    pub bound: f64,
    pub equal: bool,
    /// A row that holds the correction at zero (`l(ξ) = l(ξ0)`, its bound following `ξ0`)
    /// rather than a limit of the user's.
    pub held: bool,
}

impl Row {
    /// `l(ξ)` on positions and velocities (`O x N` each).
    pub fn value(&self, positions: &DMatrix<f64>, velocities: &DMatrix<f64>) -> f64 {
        let (i, j, w) = (self.sample, self.next, &self.weights);
        (0..self.normal.len())
            .map(|d| {
                self.normal[d]
                    * (w[0] * positions[(d, i)]
                        + w[1] * velocities[(d, i)]
                        + w[2] * positions[(d, j)]
                        + w[3] * velocities[(d, j)])
            })
            .sum()
    }

    /// The row as coefficient matrices on positions and on velocities (`O x N` each).
    pub fn coefficients(&self, n: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let o = self.normal.len();
        let mut p = DMatrix::zeros(o, n);
        let mut v = DMatrix::zeros(o, n);
        for d in 0..o {
            p[(d, self.sample)] += self.weights[0] * self.normal[d];
            v[(d, self.sample)] += self.weights[1] * self.normal[d];
            p[(d, self.next)] += self.weights[2] * self.normal[d];
            v[(d, self.next)] += self.weights[3] * self.normal[d];
        }
        (p, v)
    }
}

/// The change of a primitive's adapted samples per unit multiplier of one row, and its `Theta`
/// derivatives when asked for.
pub(crate) struct Correction {
    pub positions: DMatrix<f64>,
    pub velocities: DMatrix<f64>,
    pub derivatives: Option<[TrajectoryTangent; 2]>,
}

/// What a primitive gives the working-set solver: its representers of rows.
pub(crate) trait Representers {
    /// The corrections of `rows`, with their `Theta` derivatives if `derivatives`.
    fn corrections(&self, rows: &[Row], derivatives: bool) -> Result<Vec<Correction>>;
}

/// How the limits were met.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Enforcement {
    /// Rows the solver enforced (the working set).
    pub rows: usize,
    /// Rows active at the solution (multiplier above zero, or a plane's).
    pub active: usize,
    /// Rounds of adding rows.
    pub rounds: usize,
    /// Largest violation at the enforced rows, in the rows' units.
    pub solver_violation: f64,
    /// Largest violation on the dense check grid.
    pub dense: Violation,
    /// Whether the active rows were solved as equalities to rounding.
    pub polished: bool,
}

/// An adaptation that keeps its limits.
#[derive(Clone, Debug)]
pub struct Limited {
    /// The adapted trajectory.
    pub trajectory: Trajectory,
    /// Its exact `Theta` derivatives, when asked for.
    pub derivatives: Option<ThetaDerivatives>,
    /// How the limits were met.
    pub enforcement: Enforcement,
}

/// All check rows of `limits` on `base`'s samples, grouped by limit.
fn candidate_rows(base: &Trajectory, limits: &Limits) -> Vec<Vec<Row>> {
    let times = limits.check_times(base.start_time(), base.end_time());
    let n = base.len();
    limits
        .limits
        .iter()
        .enumerate()
        .map(|(li, l)| {
            let norm = l.normal.norm();
            times
                .iter()
                .enumerate()
                .filter(|(_, t)| l.active_at(**t))
                .map(|(check, &t)| {
                    let (i, wp, wv) = hermite_weights(base.times(), t);
                    Row {
                        limit: li,
                        check,
                        sample: i,
                        next: (i + 1).min(n - 1),
                        weights: match l.quantity {
                            Quantity::Position => wp,
                            Quantity::Velocity => wv,
                        },
                        normal: &l.normal / norm,
                        bound: l.offset / norm,
                        equal: l.relation == Relation::Equal,
                        held: false,
                    }
                })
                .collect()
        })
        .collect()
}

/// `base` (with its `Theta` derivatives, if given) made to keep `limits` by the primitive's
/// representers.
pub(crate) fn enforce(
    base: &Trajectory,
    base_derivatives: Option<&ThetaDerivatives>,
    limits: &Limits,
    primitive: &dyn Representers,
    hold_end: bool,
) -> Result<Limited> {
    if limits.is_empty() {
        return Ok(Limited {
            trajectory: base.clone(),
            derivatives: base_derivatives.cloned(),
            enforcement: Enforcement::default(),
        });
    }
    let extent = base.extent().max(f64::MIN_POSITIVE);
    let duration = base.duration().max(f64::MIN_POSITIVE);
    let scale = |r: &Row| match limits.limits.get(r.limit).map(|l| l.quantity) {
        Some(Quantity::Velocity) => extent / duration,
        _ => extent,
    };
    let candidates = candidate_rows(base, limits);
    let (p0, v0) = (base.positions(), base.velocities());
    let mut working: Vec<Row> = Vec::new();
    let mut corrections: Vec<Correction> = Vec::new();
    let mut beta: Vec<f64> = Vec::new();
    let mut in_working = std::collections::HashSet::new();
    let (mut positions, mut velocities) = (p0.clone(), v0.clone());
    let mut rounds = 0;
    let mut polished = true;
    // with `hold_end`, the last sample's position keeps its value: one held row per axis
    let n = base.len();
    let mut pending: Vec<Row> = if hold_end {
        (0..base.dim())
            .map(|d| {
                let mut normal = DVector::zeros(base.dim());
                normal[d] = 1.0;
                let row = Row {
                    limit: usize::MAX,
                    check: usize::MAX - d,
                    sample: n - 1,
                    next: n - 1,
                    weights: [1.0, 0.0, 0.0, 0.0],
                    normal,
                    bound: 0.0,
                    equal: true,
                    held: true,
                };
                Row {
                    bound: row.value(p0, v0),
                    ..row
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    loop {
        let mut added = std::mem::take(&mut pending);
        for rows in &candidates {
            let gaps: Vec<f64> = rows
                .iter()
                .map(|r| {
                    let g = r.value(&positions, &velocities) - r.bound;
                    let broken = if r.equal { g.abs() } else { (-g).max(0.0) };
                    broken / scale(r)
                })
                .collect();
            for k in 0..rows.len() {
                let g = gaps[k];
                let left = if k > 0 { gaps[k - 1] } else { 0.0 };
                let right = gaps.get(k + 1).copied().unwrap_or(0.0);
                if g > ROW_TOLERANCE
                    && g >= left
                    && g > right
                    && in_working.insert((rows[k].limit, rows[k].check))
                {
                    added.push(rows[k].clone());
                }
            }
        }
        if added.is_empty() {
            break;
        }
        rounds += 1;
        if rounds > MAX_ROUNDS || working.len() + added.len() > MAX_ROWS {
            return Err(LfdError::Invalid(format!(
                "the limits did not settle after {} rounds and {} rows; give fewer or \
                 looser limits, or windows that leave the desired points room",
                rounds - 1,
                working.len()
            )));
        }
        corrections.extend(primitive.corrections(&added, base_derivatives.is_some())?);
        working.extend(added);
        // the rows active so far and the new ones: the first guess of the active set
        let bmax = beta.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        let guess: Vec<bool> = (0..working.len())
            .map(|r| working[r].equal || beta.get(r).is_none_or(|&b| b > 1e-6 * bmax))
            .collect();
        let (b, ok) = solve_dual(&working, &corrections, p0, v0, limits, &scale, &guess)?;
        beta = b;
        polished = ok;
        positions = p0.clone();
        velocities = v0.clone();
        for (c, &b) in corrections.iter().zip(&beta) {
            if b != 0.0 {
                positions += &c.positions * b;
                velocities += &c.velocities * b;
            }
        }
    }
    let solver_violation = working
        .iter()
        .map(|r| {
            let g = r.value(&positions, &velocities) - r.bound;
            if r.equal { g.abs() } else { (-g).max(0.0) }
        })
        .fold(0.0, f64::max);
    let active: Vec<usize> = (0..working.len())
        .filter(|&r| working[r].equal || beta[r] > 0.0)
        .collect();
    let trajectory = Trajectory::new(base.times().to_vec(), positions, velocities)?;
    let derivatives = match base_derivatives {
        Some(d) => Some(active_set_derivatives(
            d,
            &working,
            &corrections,
            &beta,
            &active,
        )?),
        None => None,
    };
    let dense = limits.violation(&trajectory);
    Ok(Limited {
        trajectory,
        derivatives,
        enforcement: Enforcement {
            rows: working.len(),
            active: active.len(),
            rounds,
            solver_violation,
            dense,
            polished,
        },
    })
}

/// `Q_sr = l_s(Δ_r)`, symmetrised.
fn gram(rows: &[Row], corrections: &[Correction]) -> DMatrix<f64> {
    let m = rows.len();
    let mut q = DMatrix::from_fn(m, m, |s, r| {
        rows[s].value(&corrections[r].positions, &corrections[r].velocities)
    });
    q = (&q + q.transpose()) * 0.5;
    q
}

/// The multipliers of the working set, and whether they were polished.
fn solve_dual(
    rows: &[Row],
    corrections: &[Correction],
    p0: &DMatrix<f64>,
    v0: &DMatrix<f64>,
    limits: &Limits,
    scale: &dyn Fn(&Row) -> f64,
    guess: &[bool],
) -> Result<(Vec<f64>, bool)> {
    let m = rows.len();
    let q = gram(rows, corrections);
    let linear: Vec<f64> = rows.iter().map(|r| r.value(p0, v0) - r.bound).collect();
    if let Some(beta) = active_set_guess(&q, &linear, rows, guess, scale) {
        return Ok((beta, true));
    }
    let inequality: Vec<usize> = (0..m).filter(|&r| !rows[r].equal).collect();
    let qmax = q.amax().max(f64::MIN_POSITIVE);

    let mut ti = Vec::new();
    let mut tj = Vec::new();
    let mut tv = Vec::new();
    for j in 0..m {
        for i in 0..=j {
            if q[(i, j)] != 0.0 {
                ti.push(i);
                tj.push(j);
                tv.push(q[(i, j)] / qmax);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(m, m, ti, tj, tv);
    let qvec: Vec<f64> = linear.iter().map(|v| v / qmax).collect();
    let a = CscMatrix::new_from_triplets(
        inequality.len(),
        m,
        (0..inequality.len()).collect(),
        inequality.clone(),
        vec![-1.0; inequality.len()],
    );
    let b = vec![0.0; inequality.len()];
    let cones = [NonnegativeConeT(inequality.len())];
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 400,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &qvec, &a, &b, &cones, settings)
        .map_err(|e| LfdError::Invalid(format!("the limits' QP could not be set up: {e}")))?;
    solver.solve();
    let status = solver.solution.status;
    let x = solver.solution.x.clone();
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            // x is a direction along which the dual falls without end: the rows it uses
            // cannot all hold
            let big = x.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let mut names: Vec<String> = Vec::new();
            for (r, v) in x.iter().enumerate() {
                if v.abs() > 1e-3 * big {
                    let label = limits
                        .limits
                        .get(rows[r].limit)
                        .map_or("the end, held", |l| l.label.as_str())
                        .to_string();
                    if !names.contains(&label) {
                        names.push(label);
                    }
                }
            }
            return Err(LfdError::Invalid(format!(
                "the limits {} cannot all hold together with the desired points (the \
                 primitive has no adaptation that keeps them); loosen them or shorten their \
                 windows",
                names
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        other => {
            return Err(LfdError::Invalid(format!(
                "the limits' QP over {m} rows stopped with {other:?}; the limits may be \
                 nearly contradictory — loosen them"
            )));
        }
    }
    let mut beta: Vec<f64> = x
        .iter()
        .zip(rows)
        .map(|(v, r)| if r.equal { *v } else { v.max(0.0) })
        .collect();
    // polish: the rows the interior point leaves active, solved as equalities
    let bmax = beta.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let slack = row_gaps(&q, &linear, &beta);
    let active: Vec<usize> = (0..m)
        .filter(|&r| {
            rows[r].equal
                || beta[r] / bmax.max(f64::MIN_POSITIVE) > slack[r].max(0.0) / scale(&rows[r])
        })
        .filter(|&r| rows[r].equal || beta[r] > 0.0)
        .collect();
    if active.is_empty() {
        return Ok((vec![0.0; m], true));
    }
    let qa = DMatrix::from_fn(active.len(), active.len(), |i, j| q[(active[i], active[j])]);
    let rhs = DVector::from_iterator(active.len(), active.iter().map(|&r| -linear[r]));
    let polished = qa
        .clone()
        .svd(true, true)
        .solve(&rhs, 1e-13 * qa.amax())
        .ok();
    // the worst broken working row under multipliers `b`, in units of its tolerance
    let worst = |b: &[f64]| {
        row_gaps(&q, &linear, b)
            .iter()
            .zip(rows)
            .map(|(g, row)| {
                let bad = if row.equal { g.abs() } else { -g };
                bad / (ROW_TOLERANCE * 1e-3 * scale(row))
            })
            .fold(0.0_f64, f64::max)
    };
    if let Some(ba) = polished {
        let mut trial = vec![0.0; m];
        for (k, &r) in active.iter().enumerate() {
            // the equalities' solution, kept a dual point: a multiplier below zero is zero
            trial[r] = if rows[r].equal { ba[k] } else { ba[k].max(0.0) };
        }
        let (after, before) = (worst(&trial), worst(&beta));
        if trial.iter().all(|b| b.is_finite()) && after <= before {
            return Ok((trial, after <= 1.0));
        }
    }
    for b in beta.iter_mut() {
        if !b.is_finite() {
            *b = 0.0;
        }
    }
    Ok((beta, false))
}

/// `l(ξ0) - b + Q β`: every working row's value less its bound under multipliers `beta`.
fn row_gaps(q: &DMatrix<f64>, linear: &[f64], beta: &[f64]) -> Vec<f64> {
    let m = linear.len();
    (0..m)
        .map(|s| linear[s] + (0..m).map(|r| q[(s, r)] * beta[r]).sum::<f64>())
        .collect()
}

/// The multipliers when `guess` (less rows whose multipliers come out negative, a few times)
/// is the active set: its rows solved as equalities, accepted only if every multiplier is
/// non-negative and every working row holds — then they satisfy the QP's optimality conditions
/// and are its solution. `None` leaves the QP to the interior-point solver.
fn active_set_guess(
    q: &DMatrix<f64>,
    linear: &[f64],
    rows: &[Row],
    guess: &[bool],
    scale: &dyn Fn(&Row) -> f64,
) -> Option<Vec<f64>> {
    let m = rows.len();
    let mut active: Vec<usize> = (0..m).filter(|&r| guess[r]).collect();
    let tolerance = |s: usize| ROW_TOLERANCE * 1e-3 * scale(&rows[s]);
    // a row leaves when its multiplier is negative, the most broken one enters when all are
    // non-negative: a bounded number of such moves before the interior point takes over
    for _ in 0..2 * m + 4 {
        let mut beta = vec![0.0; m];
        if !active.is_empty() {
            let qa = DMatrix::from_fn(active.len(), active.len(), |i, j| q[(active[i], active[j])]);
            let rhs = DVector::from_iterator(active.len(), active.iter().map(|&r| -linear[r]));
            // a singular system (rows that depend on each other) is the interior point's case
            let x = qa.cholesky()?.solve(&rhs);
            let bmax = x.amax();
            let most_negative = active
                .iter()
                .enumerate()
                .filter(|&(k, &r)| !rows[r].equal && x[k] < -1e-12 * bmax)
                .min_by(|a, b| x[a.0].total_cmp(&x[b.0]))
                .map(|(k, _)| k);
            if let Some(k) = most_negative {
                active.remove(k);
                continue;
            }
            for (k, &r) in active.iter().enumerate() {
                beta[r] = if rows[r].equal { x[k] } else { x[k].max(0.0) };
            }
        }
        let gaps = row_gaps(q, linear, &beta);
        let most_broken = (0..m)
            .filter(|s| !active.contains(s))
            .map(|s| {
                let g = gaps[s];
                let bad = if rows[s].equal { g.abs() } else { -g };
                (s, bad - tolerance(s))
            })
            .filter(|&(_, excess)| excess > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match most_broken {
            Some((s, _)) => active.push(s),
            None => return beta.iter().all(|b| b.is_finite()).then_some(beta),
        }
    }
    None
}

/// The `Theta` derivatives of the limited adaptation with the active set held fixed.
fn active_set_derivatives(
    base: &ThetaDerivatives,
    rows: &[Row],
    corrections: &[Correction],
    beta: &[f64],
    active: &[usize],
) -> Result<ThetaDerivatives> {
    let tangent = |which: usize, base: &TrajectoryTangent| -> Result<TrajectoryTangent> {
        // dξ0 + Σ β_r dΔ_r
        let mut positions = base.positions.clone();
        let mut velocities = base.velocities.clone();
        for &r in active {
            let d = corrections[r].derivatives.as_ref().ok_or_else(|| {
                LfdError::Invalid("a correction came without its derivatives".into())
            })?;
            positions += &d[which].positions * beta[r];
            velocities += &d[which].velocities * beta[r];
        }
        if active.is_empty() {
            return Ok(TrajectoryTangent {
                positions,
                velocities,
            });
        }
        let qa = DMatrix::from_fn(active.len(), active.len(), |i, j| {
            rows[active[i]].value(
                &corrections[active[j]].positions,
                &corrections[active[j]].velocities,
            )
        });
        let qa = (&qa + qa.transpose()) * 0.5;
        // a held row's bound moves with ξ0, so only the corrections' change counts there
        let rhs = DVector::from_iterator(
            active.len(),
            active.iter().map(|&r| {
                let moved = rows[r].value(&positions, &velocities);
                if rows[r].held {
                    -(moved - rows[r].value(&base.positions, &base.velocities))
                } else {
                    -moved
                }
            }),
        );
        let dbeta = qa
            .clone()
            .svd(true, true)
            .solve(&rhs, 1e-13 * qa.amax())
            .map_err(|e| LfdError::Invalid(format!("active-set derivative: {e}")))?;
        for (k, &r) in active.iter().enumerate() {
            positions += &corrections[r].positions * dbeta[k];
            velocities += &corrections[r].velocities * dbeta[k];
        }
        Ok(TrajectoryTangent {
            positions,
            velocities,
        })
    };
    Ok(ThetaDerivatives {
        k_h: tangent(0, &base.k_h)?,
        lambda: tangent(1, &base.lambda)?,
    })
}

//! [`Limits`]: linear inequalities and equalities an adaptation must keep — per-axis bounds,
//! half-spaces `n·x >= c` and planes `n·x = c` on position or velocity, each over a time window
//! of the skill — and their check on a dense grid.
//!
//! The dense check reads an adaptation as the arm executes it: the cubic Hermite curve through
//! its samples' positions and velocities (what `sim`'s controller tracks), at [`CHECK_RATE`]
//! of the skill's time plus every window's ends. [`crate::constrained`] enforces the same rows.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::constraints::Constraints;
use crate::error::{LfdError, Result, ensure_finite};
use crate::frame::TaskFrame;
use crate::trajectory::Trajectory;

/// Samples a second of the skill's time at which limits are checked and enforced.
pub const CHECK_RATE: f64 = 1000.0;

/// What a limit constrains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// The position `x(t)`.
    Position,
    /// The velocity `x_dot(t)`.
    Velocity,
}

impl Quantity {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Position => "position",
            Quantity::Velocity => "velocity",
        }
    }
}

/// `n·x >= c` or `n·x = c`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    /// `n·x >= c`: a half-space (a bound when `n` is an axis).
    AtLeast,
    /// `n·x = c`: a plane.
    Equal,
}

/// The closed interval of the skill's time `[from, to]` (seconds of the demonstration's clock)
/// over which a limit holds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// First time.
    pub from: f64,
    /// Last time.
    pub to: f64,
}

/// One linear limit on position or velocity over a window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Limit {
    /// Position or velocity.
    pub quantity: Quantity,
    /// `n` (any length but zero); violations are measured along `n / |n|`.
    pub normal: DVector<f64>,
    /// Half-space or plane.
    pub relation: Relation,
    /// `c`.
    pub offset: f64,
    /// When it holds; `None` is the whole skill.
    pub window: Option<Window>,
    /// How the user wrote it (`x<=10@0.5:1`), for messages and reports.
    pub label: String,
}

/// Every limit of one adaptation, in the frame of its demonstrations and desired points.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// The limits, in the order given.
    pub limits: Vec<Limit>,
}

/// The largest violation of an adaptation's limits on the dense check grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    /// Largest position violation, in the demonstration's length unit (0 when none is broken).
    pub position: f64,
    /// Largest velocity violation, in length units per second.
    pub velocity: f64,
}

impl Violation {
    /// Whether both parts are at most `position` and `velocity`.
    pub fn within(&self, position: f64, velocity: f64) -> bool {
        self.position <= position && self.velocity <= velocity
    }
}

impl Limit {
    /// `n·x >= c` on `quantity`, the whole skill.
    pub fn half_space(quantity: Quantity, normal: DVector<f64>, offset: f64) -> Self {
        let label = format!("{}·{} >= {offset}", vector_label(&normal), quantity.name());
        Limit {
            quantity,
            normal,
            relation: Relation::AtLeast,
            offset,
            window: None,
            label,
        }
    }

    /// `n·x = c` on `quantity`, the whole skill.
    pub fn plane(quantity: Quantity, normal: DVector<f64>, offset: f64) -> Self {
        let label = format!("{}·{} = {offset}", vector_label(&normal), quantity.name());
        Limit {
            relation: Relation::Equal,
            label,
            ..Limit::half_space(quantity, normal, offset)
        }
    }

    /// `x_axis >= value` (`lower`) or `x_axis <= value` in `dim` dimensions.
    pub fn bound(quantity: Quantity, dim: usize, axis: usize, lower: bool, value: f64) -> Self {
        let mut normal = DVector::zeros(dim);
        let sign = if lower { 1.0 } else { -1.0 };
        if axis < dim {
            normal[axis] = sign;
        }
        let label = format!(
            "{}{}{}{value}",
            if quantity == Quantity::Velocity {
                "v"
            } else {
                ""
            },
            axis_name(dim, axis),
            if lower { ">=" } else { "<=" }
        );
        Limit {
            label,
            ..Limit::half_space(quantity, normal, sign * value)
        }
    }

    /// This limit over `[from, to]` only.
    pub fn during(mut self, from: f64, to: f64) -> Self {
        self.window = Some(Window { from, to });
        self
    }

    /// This limit with the label `label`.
    pub fn labelled(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }

    /// Whether the limit holds at time `t`.
    pub fn active_at(&self, t: f64) -> bool {
        self.window.is_none_or(|w| t >= w.from && t <= w.to)
    }

    /// How far `value` (a position or velocity) is on the wrong side, along the unit normal:
    /// `max(0, c - n·x) / |n|` for a half-space, `|n·x - c| / |n|` for a plane.
    pub fn violation(&self, value: &DVector<f64>) -> f64 {
        let gap = (self.normal.dot(value) - self.offset) / self.normal.norm();
        match self.relation {
            Relation::AtLeast => (-gap).max(0.0),
            Relation::Equal => gap.abs(),
        }
    }

    /// The same limit in a frame's coordinates (`world = origin + R·diag(s)·frame`): the normal
    /// through the linear part, the offset less the origin's share for positions.
    pub fn to_frame(&self, frame: &TaskFrame) -> Result<Limit> {
        if frame.dim() != self.normal.len() {
            return Err(LfdError::dimension(
                format!("limit `{}` in a task frame", self.label),
                frame.dim(),
                self.normal.len(),
            ));
        }
        // n·(o + R S y) >= c  <=>  (S Rᵀ n)·y >= c - n·o
        let linear = frame.rotation() * DMatrix::from_diagonal(frame.scale());
        let normal = linear.transpose() * &self.normal;
        let offset = match self.quantity {
            Quantity::Position => self.offset - self.normal.dot(frame.origin()),
            Quantity::Velocity => self.offset,
        };
        Ok(Limit {
            normal,
            offset,
            ..self.clone()
        })
    }
}

impl Limits {
    /// No limits.
    pub fn none() -> Self {
        Limits::default()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.limits.is_empty()
    }

    /// These limits followed by `other`'s.
    pub fn and(mut self, other: Limits) -> Self {
        self.limits.extend(other.limits);
        self
    }

    /// Every limit in a frame's coordinates ([`Limit::to_frame`]).
    pub fn to_frame(&self, frame: &TaskFrame) -> Result<Limits> {
        Ok(Limits {
            limits: self
                .limits
                .iter()
                .map(|l| l.to_frame(frame))
                .collect::<Result<_>>()?,
        })
    }

    /// Checks dimensions, finite values, non-zero normals and windows inside `[t0, t1]`;
    /// refuses pairs that cannot hold together (opposite half-spaces with no room between them
    /// over a shared window) and desired points of `points` that break a limit at their time,
    /// naming both.
    pub fn validate(&self, o: usize, t0: f64, t1: f64, points: &Constraints) -> Result<()> {
        let tol = 1e-9 * (t1 - t0).abs().max(1.0);
        for l in &self.limits {
            let what = format!("limit `{}`", l.label);
            if l.normal.len() != o {
                return Err(LfdError::dimension(
                    format!("{what} normal"),
                    o,
                    l.normal.len(),
                ));
            }
            ensure_finite(&format!("{what} normal"), l.normal.iter())?;
            ensure_finite(&format!("{what} offset"), std::iter::once(&l.offset))?;
            if l.normal.norm() == 0.0 {
                return Err(LfdError::Invalid(format!(
                    "{what} has a zero normal: give at least one non-zero coefficient"
                )));
            }
            if l.offset.abs() > crate::constraints::MAX_COORDINATE * l.normal.norm() {
                return Err(LfdError::Invalid(format!(
                    "{what} has the offset {:e}, beyond +-{:e}: give it in the demonstration's units",
                    l.offset,
                    crate::constraints::MAX_COORDINATE
                )));
            }
            if let Some(w) = l.window
                && (!w.from.is_finite()
                    || !w.to.is_finite()
                    || w.from > w.to
                    || w.from < t0 - tol
                    || w.to > t1 + tol)
            {
                return Err(LfdError::Invalid(format!(
                    "{what} has the window [{}, {}] s: a window runs forward inside the \
                     demonstration's time range [{t0}, {t1}] s",
                    w.from, w.to
                )));
            }
        }
        self.check_pairs(t0, t1)?;
        self.check_points(points, t0, t1)
    }

    fn check_pairs(&self, t0: f64, t1: f64) -> Result<()> {
        let span = |l: &Limit| l.window.map_or((t0, t1), |w| (w.from, w.to));
        for (i, a) in self.limits.iter().enumerate() {
            for b in &self.limits[i + 1..] {
                let ((a0, a1), (b0, b1)) = (span(a), span(b));
                if a.quantity != b.quantity || a0.max(b0) > a1.min(b1) {
                    continue;
                }
                let (na, nb) = (a.normal.norm(), b.normal.norm());
                let cos = a.normal.dot(&b.normal) / (na * nb);
                if cos > -1.0 + 1e-12 {
                    continue;
                }
                // n·x >= ca and -n·x >= cb (unit normals) need ca <= -cb
                let (ca, cb) = (a.offset / na, b.offset / nb);
                let slack = -cb - ca;
                let strict = a.relation == Relation::AtLeast || b.relation == Relation::AtLeast;
                let scale = 1e-12 * ca.abs().max(cb.abs()).max(1.0);
                if slack < -scale || (!strict && slack.abs() > scale) {
                    return Err(LfdError::Invalid(format!(
                        "limits `{}` and `{}` cannot both hold over [{}, {}] s: they leave no {} \
                         between them (the gap is {:.6}); loosen one or give them windows that \
                         do not overlap",
                        a.label,
                        b.label,
                        a0.max(b0),
                        a1.min(b1),
                        a.quantity.name(),
                        slack
                    )));
                }
            }
        }
        Ok(())
    }

    fn check_points(&self, points: &Constraints, t0: f64, t1: f64) -> Result<()> {
        let named = points
            .start
            .iter()
            .map(|s| (t0, s, "the start".to_string()))
            .chain(
                points
                    .via
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (v.t, &v.point, format!("via-point {i}"))),
            )
            .chain(points.end.iter().map(|e| (t1, e, "the end".to_string())));
        for (t, point, what) in named {
            for l in self.limits.iter().filter(|l| l.active_at(t)) {
                let value = match l.quantity {
                    Quantity::Position => Some(&point.position),
                    Quantity::Velocity => point.velocity.as_ref(),
                };
                let Some(value) = value else { continue };
                let v = l.violation(value);
                if v > 1e-9 * value.amax().max(l.offset.abs()).max(1.0) {
                    return Err(LfdError::Invalid(format!(
                        "{what} (t = {t} s) breaks limit `{}` by {v:.6}: move the point or the \
                         limit, or give the limit a window that leaves the point out",
                        l.label
                    )));
                }
            }
        }
        Ok(())
    }

    /// The times of the dense check grid over `[t0, t1]`: every `1 / CHECK_RATE` s from `t0`,
    /// `t1`, and every window's ends.
    pub fn check_times(&self, t0: f64, t1: f64) -> Vec<f64> {
        let steps = ((t1 - t0) * CHECK_RATE).floor().max(0.0) as usize;
        let mut times: Vec<f64> = (0..=steps)
            .map(|k| t0 + k as f64 / CHECK_RATE)
            .chain(std::iter::once(t1))
            .chain(
                self.limits
                    .iter()
                    .filter_map(|l| l.window)
                    .flat_map(|w| [w.from, w.to]),
            )
            .filter(|t| *t >= t0 && *t <= t1)
            .collect();
        times.sort_by(f64::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (t1 - t0).abs().max(1.0));
        times
    }

    /// The largest violation of `adapted` on the dense check grid, read as the cubic Hermite
    /// curve through its positions and velocities.
    pub fn violation(&self, adapted: &Trajectory) -> Violation {
        let mut worst = Violation::default();
        if self.is_empty() {
            return worst;
        }
        for t in self.check_times(adapted.start_time(), adapted.end_time()) {
            let (p, v) = hermite(adapted, t);
            for l in self.limits.iter().filter(|l| l.active_at(t)) {
                match l.quantity {
                    Quantity::Position => worst.position = worst.position.max(l.violation(&p)),
                    Quantity::Velocity => worst.velocity = worst.velocity.max(l.violation(&v)),
                }
            }
        }
        worst
    }

    /// The number of `(limit, check time)` pairs violated by more than `position` /
    /// `velocity` (the judge's count of dense-grid violations).
    pub fn violation_count(&self, adapted: &Trajectory, position: f64, velocity: f64) -> usize {
        let mut count = 0;
        for t in self.check_times(adapted.start_time(), adapted.end_time()) {
            let (p, v) = hermite(adapted, t);
            for l in self.limits.iter().filter(|l| l.active_at(t)) {
                count += match l.quantity {
                    Quantity::Position => usize::from(l.violation(&p) > position),
                    Quantity::Velocity => usize::from(l.violation(&v) > velocity),
                };
            }
        }
        count
    }

    /// `adapted` with every position moved onto its limits where it breaks them (each sample
    /// projected in turn onto the half-spaces and planes active at its time, velocities then
    /// re-differenced): the "adapt, then clip" baseline a constrained primitive is compared with.
    pub fn clip(&self, adapted: &Trajectory) -> Result<Trajectory> {
        let mut positions = adapted.positions().clone();
        for (k, &t) in adapted.times().iter().enumerate() {
            // a few sweeps settle corners where two limits meet
            for _ in 0..8 {
                let mut moved = false;
                for l in self
                    .limits
                    .iter()
                    .filter(|l| l.quantity == Quantity::Position && l.active_at(t))
                {
                    let x = positions.column(k).into_owned();
                    let n2 = l.normal.norm_squared();
                    let gap = l.normal.dot(&x) - l.offset;
                    let shift = match l.relation {
                        Relation::AtLeast if gap < 0.0 => -gap,
                        Relation::Equal if gap != 0.0 => -gap,
                        _ => continue,
                    };
                    positions.set_column(k, &(x + &l.normal * (shift / n2)));
                    moved = true;
                }
                if !moved {
                    break;
                }
            }
        }
        Trajectory::from_positions(adapted.times().to_vec(), positions)
    }
}

/// The weights `[p_i, v_i, p_{i+1}, v_{i+1}]` of the cubic Hermite curve's position and
/// velocity at `t` between samples `i` and `i + 1` (`i` the bracket of `t`).
pub(crate) fn hermite_weights(times: &[f64], t: f64) -> (usize, [f64; 4], [f64; 4]) {
    let n = times.len();
    if n == 1 {
        return (0, [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]);
    }
    let i = times.partition_point(|&s| s <= t).clamp(1, n - 1) - 1;
    let h = times[i + 1] - times[i];
    let s = ((t - times[i]) / h).clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    let position = [
        2.0 * s3 - 3.0 * s2 + 1.0,
        (s3 - 2.0 * s2 + s) * h,
        -2.0 * s3 + 3.0 * s2,
        (s3 - s2) * h,
    ];
    let velocity = [
        (6.0 * s2 - 6.0 * s) / h,
        3.0 * s2 - 4.0 * s + 1.0,
        (-6.0 * s2 + 6.0 * s) / h,
        3.0 * s2 - 2.0 * s,
    ];
    (i, position, velocity)
}

/// Position and velocity of the cubic Hermite curve through `traj`'s samples at `t`.
pub fn hermite(traj: &Trajectory, t: f64) -> (DVector<f64>, DVector<f64>) {
    let (i, wp, wv) = hermite_weights(traj.times(), t);
    let j = (i + 1).min(traj.len() - 1);
    let (p, v) = (traj.positions(), traj.velocities());
    let at = |w: &[f64; 4]| {
        p.column(i) * w[0] + v.column(i) * w[1] + p.column(j) * w[2] + v.column(j) * w[3]
    };
    (at(&wp), at(&wv))
}

/// `x`, `y`, `z` in up to three dimensions, `x0`, `x1`, … beyond.
pub fn axis_name(dim: usize, axis: usize) -> String {
    if dim <= 3 {
        ["x", "y", "z"][axis.min(2)].to_string()
    } else {
        format!("x{axis}")
    }
}

fn vector_label(n: &DVector<f64>) -> String {
    let parts: Vec<String> = n.iter().map(|v| format!("{v}")).collect();
    format!("({})", parts.join(","))
}

/// Parses the command line's limit syntax for `dim` dimensions (see [`Limits::parse_bounds`],
/// [`Limits::parse_half_space`]).
impl Limits {
    /// `"x>=-4,x<=10,y>=-4"` (axes `x`, `y`, `z`, or `x0`, `x1`, … in any dimension), with an
    /// optional window `@T0:T1` at the end that every bound of the list takes.
    pub fn parse_bounds(text: &str, quantity: Quantity, dim: usize) -> Result<Limits> {
        let (body, window) = split_window(text)?;
        let mut limits = Vec::new();
        for item in body.split(',').map(str::trim) {
            let (name, lower, value) = if let Some((a, b)) = item.split_once(">=") {
                (a.trim(), true, b.trim())
            } else if let Some((a, b)) = item.split_once("<=") {
                (a.trim(), false, b.trim())
            } else {
                return Err(LfdError::Invalid(format!(
                    "bound `{item}` in `{text}`: write AXIS>=VALUE or AXIS<=VALUE, e.g. `x>=-4`"
                )));
            };
            let axis = parse_axis(name, dim).ok_or_else(|| {
                LfdError::Invalid(format!(
                    "bound `{item}` in `{text}`: `{name}` is not an axis of these {dim}-D \
                     demonstrations (use {})",
                    (0..dim)
                        .map(|a| axis_name(dim, a))
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            let value = parse_number(value, item, text)?;
            let mut limit = Limit::bound(quantity, dim, axis, lower, value);
            if let Some((from, to)) = window {
                limit = limit.during(from, to);
                limit.label = format!("{item}@{from}:{to}");
            } else {
                limit.label = item.to_string();
            }
            limits.push(limit);
        }
        Ok(Limits { limits })
    }

    /// `"N1,N2[,N3]>=C"` (a half-space) or, with `equal`, `"N1,N2[,N3]=C"` (a plane), the
    /// normal's `dim` coefficients before the relation, optional window `@T0:T1` after.
    pub fn parse_half_space(
        text: &str,
        quantity: Quantity,
        dim: usize,
        equal: bool,
    ) -> Result<Limits> {
        let (body, window) = split_window(text)?;
        let relation = if equal { "=" } else { ">=" };
        let (normal, offset) = body.split_once(relation).ok_or_else(|| {
            LfdError::Invalid(format!(
                "`{text}`: write N1,N2{}{relation}C, the normal's coefficients then the offset",
                if dim > 2 { ",N3" } else { "" }
            ))
        })?;
        if !equal && normal.ends_with('<') {
            return Err(LfdError::Invalid(format!(
                "`{text}`: a half-space is written with >=; for n·x <= c write (-n)·x >= -c"
            )));
        }
        let coefficients = normal
            .split(',')
            .map(|v| parse_number(v.trim(), normal, text))
            .collect::<Result<Vec<f64>>>()?;
        if coefficients.len() != dim {
            return Err(LfdError::Invalid(format!(
                "`{text}`: the normal has {} coefficients; these demonstrations have {dim} \
                 dimensions",
                coefficients.len()
            )));
        }
        let offset = parse_number(offset.trim(), body, text)?;
        let normal = DVector::from_vec(coefficients);
        let mut limit = if equal {
            Limit::plane(quantity, normal, offset)
        } else {
            Limit::half_space(quantity, normal, offset)
        };
        limit.label = text.trim().to_string();
        if let Some((from, to)) = window {
            limit = limit.during(from, to);
        }
        Ok(Limits {
            limits: vec![limit],
        })
    }
}

fn split_window(text: &str) -> Result<(&str, Option<(f64, f64)>)> {
    let Some((body, window)) = text.rsplit_once('@') else {
        return Ok((text.trim(), None));
    };
    let (a, b) = window.split_once(':').ok_or_else(|| {
        LfdError::Invalid(format!(
            "window `@{window}` in `{text}`: write @T0:T1 in the demonstration's seconds"
        ))
    })?;
    let from = parse_number(a.trim(), window, text)?;
    let to = parse_number(b.trim(), window, text)?;
    Ok((body.trim(), Some((from, to))))
}

fn parse_number(s: &str, item: &str, text: &str) -> Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(LfdError::Invalid(format!(
            "`{s}` in `{item}` of `{text}` is not a finite number"
        ))),
    }
}

fn parse_axis(name: &str, dim: usize) -> Option<usize> {
    let axis = match name {
        "x" if dim <= 3 => 0,
        "y" if dim <= 3 => 1,
        "z" if dim <= 3 => 2,
        _ => name.strip_prefix('x')?.parse().ok()?,
    };
    (axis < dim).then_some(axis)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line() -> Trajectory {
        // x = t over [0, 1], y = 0
        let times = Trajectory::uniform_times(0.0, 1.0, 11);
        let positions = DMatrix::from_fn(2, 11, |d, k| if d == 0 { k as f64 / 10.0 } else { 0.0 });
        Trajectory::from_positions(times, positions).unwrap()
    }

    #[test]
    fn bounds_parse_with_windows_and_refuse_what_they_cannot_read() {
        let l = Limits::parse_bounds("x>=-4, y<=10@0.5:1", Quantity::Position, 2).unwrap();
        assert_eq!(l.limits.len(), 2);
        assert_eq!(l.limits[1].normal, DVector::from_vec(vec![0.0, -1.0]));
        assert_eq!(l.limits[1].offset, -10.0);
        assert_eq!(l.limits[0].window, Some(Window { from: 0.5, to: 1.0 }));
        for bad in ["z>=1", "x>1", "x>=abc", "x>=1@1", "x>=nan"] {
            let e = Limits::parse_bounds(bad, Quantity::Position, 2).unwrap_err();
            assert!(e.to_string().contains('`'), "{bad}: {e}");
        }
        let h = Limits::parse_half_space("1,1>=2", Quantity::Position, 2, false).unwrap();
        assert_eq!(h.limits[0].offset, 2.0);
        assert!(Limits::parse_half_space("1,1,1>=2", Quantity::Position, 2, false).is_err());
        let p = Limits::parse_half_space("0,1=0.5@0:1", Quantity::Position, 2, true).unwrap();
        assert_eq!(p.limits[0].relation, Relation::Equal);
    }

    #[test]
    fn the_dense_check_finds_a_violation_between_samples_and_in_windows_only() {
        let t = line();
        let l = Limits::parse_bounds("x<=0.55", Quantity::Position, 2).unwrap();
        let v = l.violation(&t);
        assert!((v.position - 0.45).abs() < 1e-9, "{v:?}");
        let w = Limits::parse_bounds("x<=0.55@0:0.5", Quantity::Position, 2).unwrap();
        assert_eq!(w.violation(&t).position, 0.0);
        // between samples 5 and 6 only: x = 0.55 at t = 0.55 is on the bound, 0.553 beyond
        let between = Limits::parse_bounds("x<=0.55@0.551:0.553", Quantity::Position, 2).unwrap();
        assert!((between.violation(&t).position - 0.003).abs() < 1e-9);
        let speed = Limits::parse_bounds("x<=0.5", Quantity::Velocity, 2).unwrap();
        assert!(speed.violation(&t).velocity > 0.4);
    }

    #[test]
    fn contradictions_and_desired_points_outside_are_refused_by_name() {
        let l = Limits::parse_bounds("x>=10,x<=4", Quantity::Position, 2).unwrap();
        let e = l
            .validate(2, 0.0, 1.0, &Constraints::default())
            .unwrap_err();
        assert!(e.to_string().contains("x>=10") && e.to_string().contains("x<=4"));
        // the same bounds on windows that do not overlap are fine
        let ok = Limits::parse_bounds("x>=10@0:0.4", Quantity::Position, 2)
            .unwrap()
            .and(Limits::parse_bounds("x<=4@0.5:1", Quantity::Position, 2).unwrap());
        ok.validate(2, 0.0, 1.0, &Constraints::default()).unwrap();
        let start = Constraints::start_end(
            DVector::from_vec(vec![5.0, 0.0]),
            DVector::from_vec(vec![4.0, 0.0]),
        );
        let e = Limits::parse_bounds("x<=4.5", Quantity::Position, 2)
            .unwrap()
            .validate(2, 0.0, 1.0, &start)
            .unwrap_err();
        assert!(e.to_string().contains("the start"), "{e}");
        let e = Limits::parse_bounds("x<=4@0:3", Quantity::Position, 2)
            .unwrap()
            .validate(2, 0.0, 1.0, &Constraints::default())
            .unwrap_err();
        assert!(e.to_string().contains("window"), "{e}");
    }

    #[test]
    fn a_limit_in_a_frame_holds_where_it_held_in_the_world() {
        let frame = TaskFrame::new(
            DVector::from_vec(vec![1.0, 2.0]),
            DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]),
        )
        .unwrap();
        let world = Limit::half_space(Quantity::Position, DVector::from_vec(vec![1.0, 0.5]), 2.0);
        let local = world.to_frame(&frame).unwrap();
        for p in [[0.3, -0.2], [2.0, 1.0], [-1.0, 4.0]] {
            let y = DVector::from_vec(p.to_vec());
            let x = frame.point_to_world(&y);
            assert!((world.violation(&x) - local.violation(&y)).abs() < 1e-12);
        }
    }

    #[test]
    fn clipping_moves_samples_onto_the_bound() {
        let l = Limits::parse_bounds("x<=0.5", Quantity::Position, 2).unwrap();
        let c = l.clip(&line()).unwrap();
        assert!(c.positions().row(0).iter().all(|&x| x <= 0.5 + 1e-12));
    }
}

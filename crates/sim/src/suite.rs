//! Randomised scenario sets: settings of both tasks drawn around a base scenario from documented
//! distributions (`scenarios/suite.toml`), seeded, for success rates instead of single trials.
//!
//! Displacements are fractions of the demonstration's extent (its largest coordinate range), in
//! a uniformly random direction, as the letter triplets' constraints were drawn (0–25 % of the
//! letter's size in training; the extrapolation set, E7, draws 30–60 %, outside that region).
//! Points that leave the documented workspace are redrawn. For pushing, the extent is that of
//! the scripted motion's endpoints: the largest of the start-to-target ranges in x and y and the
//! start's height above the table.

use std::path::{Path, PathBuf};

use lfd_core::Trajectory;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::fields::beside;
use crate::peg::{PegScenario, PegSetting};
use crate::push::{PushScenario, PushSetting};
use crate::scenario::ScenarioFile as _;
use crate::scenario::{field_error, read_toml};

/// Which set of a suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SetKind {
    /// The small set CI runs.
    Quick,
    /// The full set.
    Full,
    /// Constraints outside the region the encoder's training triplets covered (E7).
    Extrapolation,
    /// Settings a physics-labelled encoder is trained on (drawn like quick and full, other
    /// draws).
    Training,
    /// Extrapolation-region settings a physics-labelled encoder's extrapolation accuracy is
    /// measured on (other draws than the extrapolation set).
    TrainingExtrapolation,
}

impl SetKind {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            SetKind::Quick => "quick",
            SetKind::Full => "full",
            SetKind::Extrapolation => "extrapolation",
            SetKind::Training => "training",
            SetKind::TrainingExtrapolation => "training_extrapolation",
        }
    }

    /// Whether the set draws from the extrapolation distributions.
    pub fn extrapolates(self) -> bool {
        matches!(
            self,
            SetKind::Extrapolation | SetKind::TrainingExtrapolation
        )
    }
}

/// A `[lo, hi]` range a value is drawn from uniformly.
pub type Range = [f64; 2];

/// How many settings each set has.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetSizes {
    /// Settings per task in the quick set.
    pub quick: usize,
    /// Settings per task in the full set.
    pub full: usize,
    /// Settings per task in the extrapolation set.
    pub extrapolation: usize,
    /// Settings per task a physics-labelled encoder trains on.
    pub training: usize,
}

/// An axis-aligned box (m, world).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl Region {
    fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|d| p[d] >= self.min[d] && p[d] <= self.max[d])
    }
}

/// Displacement ranges of the peg task, fractions of the demonstration's extent.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegShifts {
    /// How far the start moves (3-D direction).
    pub start: Range,
    /// How far the hole moves on the table.
    pub hole: Range,
    /// The hole's tilt (degrees), its heading uniform over the full turn; absent: the base
    /// scenario's hole keeps its tilt.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt: Option<Range>,
}

/// Displacement ranges of the pushing task.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushShifts {
    /// How far the start moves (fraction of the demonstrations' extent, 3-D direction).
    pub start: Range,
    /// How far the block moves on the table (fraction of the extent).
    pub block: Range,
    /// How far the push direction turns from the demonstrations' (degrees, either sign).
    pub turn_degrees: Range,
    /// Push length as a multiple of the demonstrations'.
    pub length: Range,
}

/// The peg part of a suite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegSuite {
    /// The base scenario (demonstration, hole geometry, tolerances), relative to the suite file.
    pub base: PathBuf,
    /// Where new starts may lie.
    pub start_region: Region,
    /// Where hole centres may lie (z ignored).
    pub hole_region: Region,
    /// Displacements of the quick and full sets.
    pub shifts: PegShifts,
    /// Displacements of the extrapolation set.
    pub extrapolation: PegShifts,
}

/// The pushing part of a suite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSuite {
    /// The base scenario, relative to the suite file.
    pub base: PathBuf,
    /// Where new starts may lie.
    pub start_region: Region,
    /// Where blocks and targets may lie (z ignored).
    pub table_region: Region,
    /// Displacements of the quick and full sets.
    pub shifts: PushShifts,
    /// Displacements of the extrapolation set.
    pub extrapolation: PushShifts,
}

/// A suite file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    /// Seed of every draw.
    pub seed: u64,
    /// Set sizes.
    pub sets: SetSizes,
    /// Peg-in-hole.
    pub peg: PegSuite,
    /// Pushing; a suite without it runs the peg only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push: Option<PushSuite>,
}

fn check_range(path: &Path, field: &str, r: Range, positive: bool) -> Result<()> {
    let ok = r.iter().all(|v| v.is_finite()) && r[0] <= r[1] && (!positive || r[0] >= 0.0);
    if ok {
        Ok(())
    } else {
        Err(field_error(
            path,
            field,
            format!(
                "must be [lo, hi] with lo <= hi{}",
                if positive { ", lo >= 0" } else { "" }
            ),
        ))
    }
}

fn check_region(path: &Path, field: &str, r: &Region) -> Result<()> {
    if (0..3).all(|d| r.min[d].is_finite() && r.max[d].is_finite() && r.min[d] <= r.max[d]) {
        Ok(())
    } else {
        Err(field_error(
            path,
            field,
            "min must not exceed max and both must be finite",
        ))
    }
}

impl Suite {
    /// Reads and checks a suite file; base scenarios are resolved beside it.
    pub fn load(path: &Path) -> Result<Self> {
        let mut suite: Suite = read_toml(path)?;
        suite.peg.base = beside(path, &suite.peg.base);
        for (field, s) in [
            ("peg.shifts", suite.peg.shifts),
            ("peg.extrapolation", suite.peg.extrapolation),
        ] {
            check_range(path, &format!("{field}.start"), s.start, true)?;
            check_range(path, &format!("{field}.hole"), s.hole, true)?;
            if let Some(tilt) = s.tilt {
                check_range(path, &format!("{field}.tilt"), tilt, true)?;
                if tilt[1] > 60.0 {
                    return Err(field_error(
                        path,
                        &format!("{field}.tilt"),
                        "a hole leans at most 60 degrees",
                    ));
                }
            }
        }
        check_region(path, "peg.start_region", &suite.peg.start_region)?;
        check_region(path, "peg.hole_region", &suite.peg.hole_region)?;
        let Some(push) = suite.push.as_mut() else {
            return Ok(suite);
        };
        push.base = beside(path, &push.base);
        for (field, s) in [
            ("push.shifts", push.shifts),
            ("push.extrapolation", push.extrapolation),
        ] {
            check_range(path, &format!("{field}.start"), s.start, true)?;
            check_range(path, &format!("{field}.block"), s.block, true)?;
            check_range(path, &format!("{field}.turn_degrees"), s.turn_degrees, true)?;
            check_range(path, &format!("{field}.length"), s.length, true)?;
            if s.length[0] <= 0.0 {
                return Err(field_error(path, &format!("{field}.length"), "must be > 0"));
            }
        }
        check_region(path, "push.start_region", &push.start_region)?;
        check_region(path, "push.table_region", &push.table_region)?;
        Ok(suite)
    }

    /// Number of settings per task in `set`.
    pub fn size(&self, set: SetKind) -> usize {
        match set {
            SetKind::Quick => self.sets.quick,
            SetKind::Full => self.sets.full,
            SetKind::Extrapolation | SetKind::TrainingExtrapolation => self.sets.extrapolation,
            SetKind::Training => self.sets.training,
        }
    }

    /// The peg scenario of `set` (the base's demonstration and geometry with drawn settings)
    /// and its demonstration, which the settings are drawn around.
    pub fn peg_scenario(&self, set: SetKind) -> Result<(PegScenario, Trajectory)> {
        let mut scenario = PegScenario::load(&self.peg.base)?;
        let demo = scenario.demonstration()?;
        let shifts = if set.extrapolates() {
            self.peg.extrapolation
        } else {
            self.peg.shifts
        };
        let extent = demo.extent();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ set_salt(set) ^ 0x9e9);
        let demo_start = column(&demo, 0);
        let base_hole = scenario.hole.centre;
        let mut settings = Vec::new();
        for k in 0..self.size(set) {
            let start = draw(&mut rng, "peg start", |rng| {
                let p = add(
                    demo_start,
                    direction_3d(rng),
                    rng.random_range(shifts.start[0]..=shifts.start[1]) * extent,
                );
                self.peg.start_region.contains(p).then_some(p)
            })?;
            let hole = draw(&mut rng, "peg hole", |rng| {
                let r = rng.random_range(shifts.hole[0]..=shifts.hole[1]) * extent;
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                let h = [base_hole[0] + r * a.cos(), base_hole[1] + r * a.sin()];
                self.peg
                    .hole_region
                    .contains([h[0], h[1], self.peg.hole_region.min[2]])
                    .then_some(h)
            })?;
            // drawn after the others, so a suite without tilts keeps its draws
            let (tilt, tilt_heading) = match shifts.tilt {
                Some([lo, hi]) => (
                    Some(rng.random_range(lo..=hi)),
                    Some(rng.random_range(0.0..360.0)),
                ),
                None => (None, None),
            };
            settings.push(PegSetting {
                name: format!("peg-{}-{k:02}", set.name()),
                start,
                hole: Some(hole),
                tilt,
                tilt_heading,
                limits: Vec::new(),
                obstacles: Vec::new(),
            });
        }
        scenario.settings = settings;
        Ok((scenario, demo))
    }

    /// The pushing scenario of `set` (none when the suite has no `[push]`): starts moved from the demonstrations' start, blocks from
    /// their block, and push strokes turned and stretched from theirs (block centre to target).
    pub fn push_scenario(&self, set: SetKind) -> Result<Option<PushScenario>> {
        let Some(push) = &self.push else {
            return Ok(None);
        };
        let mut scenario = PushScenario::load(&push.base)?;
        let shifts = if set.extrapolates() {
            push.extrapolation
        } else {
            push.shifts
        };
        let demo_start = scenario.demo.start;
        let block = scenario.block.centre;
        let target = scenario.demo.target;
        // The scripted motion's extent: start to target in the plane, start height to the table.
        let extent = [
            (demo_start[0] - target[0]).abs(),
            (demo_start[1] - target[1]).abs(),
            demo_start[2],
        ]
        .into_iter()
        .fold(0.0, f64::max);
        let stroke = [target[0] - block[0], target[1] - block[1]];
        let stroke_length = stroke[0].hypot(stroke[1]);
        let stroke_angle = stroke[1].atan2(stroke[0]);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ set_salt(set) ^ 0x5a5);
        let table = push.table_region;
        let on_table = |p: [f64; 2]| table.contains([p[0], p[1], table.min[2]]);
        let mut settings = Vec::new();
        for k in 0..self.size(set) {
            let start = draw(&mut rng, "push start", |rng| {
                let p = add(
                    demo_start,
                    direction_3d(rng),
                    rng.random_range(shifts.start[0]..=shifts.start[1]) * extent,
                );
                push.start_region.contains(p).then_some(p)
            })?;
            let (new_block, new_target) = draw(&mut rng, "push block and target", |rng| {
                let r = rng.random_range(shifts.block[0]..=shifts.block[1]) * extent;
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                let b = [block[0] + r * a.cos(), block[1] + r * a.sin()];
                let turn = rng
                    .random_range(shifts.turn_degrees[0]..=shifts.turn_degrees[1])
                    .to_radians()
                    * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let len = rng.random_range(shifts.length[0]..=shifts.length[1]) * stroke_length;
                let t = [
                    b[0] + len * (stroke_angle + turn).cos(),
                    b[1] + len * (stroke_angle + turn).sin(),
                ];
                (on_table(b) && on_table(t)).then_some((b, t))
            })?;
            settings.push(PushSetting {
                name: format!("push-{}-{k:02}", set.name()),
                start,
                block: new_block,
                target: new_target,
            });
        }
        scenario.settings = settings;
        Ok(Some(scenario))
    }
}

fn set_salt(set: SetKind) -> u64 {
    match set {
        SetKind::Quick => 0x1000,
        // The full set's first settings are not the quick set's: different draws.
        SetKind::Full => 0x2000,
        SetKind::Extrapolation => 0x3000,
        SetKind::Training => 0x4000,
        SetKind::TrainingExtrapolation => 0x5000,
    }
}

fn column(t: &Trajectory, k: usize) -> [f64; 3] {
    let p = t.position(k);
    [p[0], p[1], p[2]]
}

fn add(p: [f64; 3], dir: [f64; 3], r: f64) -> [f64; 3] {
    [p[0] + r * dir[0], p[1] + r * dir[1], p[2] + r * dir[2]]
}

/// A uniformly random unit vector.
fn direction_3d(rng: &mut ChaCha8Rng) -> [f64; 3] {
    let z: f64 = rng.random_range(-1.0..1.0);
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    let s = (1.0 - z * z).sqrt();
    [s * a.cos(), s * a.sin(), z]
}

/// Draws until `f` accepts, at most 10 000 times.
fn draw<T>(
    rng: &mut ChaCha8Rng,
    what: &str,
    mut f: impl FnMut(&mut ChaCha8Rng) -> Option<T>,
) -> Result<T> {
    for _ in 0..10_000 {
        if let Some(v) = f(rng) {
            return Ok(v);
        }
    }
    Err(SimError::Invalid(format!(
        "no {what} inside its region after 10 000 draws: widen the region or shrink the shifts"
    )))
}

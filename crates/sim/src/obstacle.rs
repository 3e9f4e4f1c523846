//! Obstacles in a task's scene: fixed boxes the arm and its tool must not touch
//! ([`Obstacle`]), a [`Pocket`] of four walls standing around a hole's mouth, and the limits a
//! skill keeps to stay clear of them ([`LimitSpec`]).
//!
//! A pocket's free space is a box above the rim and a box inside the well, so its limits follow
//! from the geometry once the demonstration says when it goes from one to the other: the tip
//! stays above the rim (plus a margin) until the demonstration comes below it, and from then on
//! the tool's axis keeps half the opening less half the peg and the margin from the centre. The free space around a bar is
//! not convex — which side to pass is a choice — so a bar's limits are given in the file.

use lfd_core::{Limit, Limits, Quantity, Trajectory};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::InvalidValue;

/// A fixed box in the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Its name in reports.
    pub name: String,
    /// Centre (m): x and y from the hole's centre on the table (world axes), z above the table.
    pub centre: [f64; 3],
    /// Full extents along its own x, y and z (m).
    pub size: [f64; 3],
    /// Turn about the vertical (degrees).
    #[serde(default)]
    pub yaw: f64,
}

impl Obstacle {
    /// Checks the values; `what` names the source in the message.
    pub fn validate(&self, what: &str) -> std::result::Result<(), InvalidValue> {
        if !self
            .centre
            .iter()
            .chain(&self.size)
            .chain([&self.yaw])
            .all(|v| v.is_finite())
        {
            return Err(InvalidValue(format!("{what}: values must be finite")));
        }
        if let Some(i) = self.size.iter().position(|&s| s <= 0.0) {
            return Err(InvalidValue(format!(
                "{what}.size[{i}]: must be > 0 (the box's full extent in metres)"
            )));
        }
        if self.centre[2] - 0.5 * self.size[2] < -1e-9 {
            return Err(InvalidValue(format!(
                "{what}: the box reaches below the table (centre z {} less half its height {})",
                self.centre[2],
                0.5 * self.size[2]
            )));
        }
        Ok(())
    }

    /// Its pose in the world for a hole centred at `hole` on the table.
    pub fn pose(&self, hole: [f64; 2]) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(
                hole[0] + self.centre[0],
                hole[1] + self.centre[1],
                self.centre[2],
            ),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw.to_radians()),
        )
    }

    /// Half its extents.
    pub fn half_extents(&self) -> [f64; 3] {
        self.size.map(|s| 0.5 * s)
    }
}

/// Four walls standing on the hole block's top around the mouth: a square well the peg goes
/// down into.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pocket {
    /// Inner side of the well (m).
    pub opening: f64,
    /// Height of the walls above the block's top (m).
    pub height: f64,
    /// Thickness of the walls (m; default 0.02).
    #[serde(default = "default_wall")]
    pub wall: f64,
    /// Room the limits keep between the tool and a wall, beyond the tool's half size (m;
    /// default 0.004).
    #[serde(default = "default_margin")]
    pub margin: f64,
}

fn default_wall() -> f64 {
    0.02
}

fn default_margin() -> f64 {
    0.004
}

impl Pocket {
    /// Checks the values against a peg of side `peg_side`.
    pub fn validate(&self, what: &str, peg_side: f64) -> std::result::Result<(), InvalidValue> {
        if let Some((field, message)) = crate::fields::first_not_positive(&[
            ("opening", self.opening),
            ("height", self.height),
            ("wall", self.wall),
            ("margin", self.margin),
        ]) {
            return Err(InvalidValue(format!("{what}.{field}: {message}")));
        }
        if self.clearance(peg_side) <= 0.0 {
            return Err(InvalidValue(format!(
                "{what}.opening: {} m leaves the {peg_side} m peg no room beside the {} m \
                 margin on each side; widen the opening or narrow the margin",
                self.opening, self.margin
            )));
        }
        Ok(())
    }

    /// How far the tool's axis may stray from the pocket's centre (m).
    pub fn clearance(&self, peg_side: f64) -> f64 {
        0.5 * self.opening - 0.5 * peg_side - self.margin
    }

    /// The walls as obstacles around a hole block whose top is `top` above the table.
    pub fn walls(&self, top: f64) -> Vec<Obstacle> {
        let (a, w, h) = (self.opening, self.wall, self.height);
        let (offset, z) = (0.5 * (a + w), top + 0.5 * h);
        [
            ("pocket_wall_+x", [offset, 0.0], [w, a + 2.0 * w]),
            ("pocket_wall_-x", [-offset, 0.0], [w, a + 2.0 * w]),
            ("pocket_wall_+y", [0.0, offset], [a, w]),
            ("pocket_wall_-y", [0.0, -offset], [a, w]),
        ]
        .into_iter()
        .map(|(name, [x, y], [sx, sy])| Obstacle {
            name: name.into(),
            centre: [x, y, z],
            size: [sx, sy, h],
            yaw: 0.0,
        })
        .collect()
    }

    /// The limits that keep a `peg_side` tool clear of the walls (world coordinates, the mouth's
    /// centre at `mouth`): above the rim plus the margin until the last time `demo` (world, into
    /// a hole whose top is `demo_top` above the table) is there, inside the well from then on.
    pub fn limits(
        &self,
        mouth: [f64; 3],
        peg_side: f64,
        demo: &Trajectory,
        demo_top: f64,
    ) -> Limits {
        let rim = demo_top + self.height + self.margin;
        let z = demo.positions().row(2);
        let last_above = (0..demo.len()).rev().find(|&k| z[k] >= rim);
        let from = last_above.map_or(demo.start_time(), |k| demo.times()[k]);
        let to = demo.end_time();
        let room = self.clearance(peg_side);
        // before it is inside the well, the tip stays above the rim
        let mut limits = vec![
            Limit::bound(
                Quantity::Position,
                3,
                2,
                true,
                mouth[2] + self.height + self.margin,
            )
            .during(demo.start_time(), from)
            .labelled(format!(
                "pocket: z>={:.4}@{:.3}:{from:.3}",
                mouth[2] + self.height + self.margin,
                demo.start_time()
            )),
        ];
        for axis in 0..2 {
            let name = ["x", "y"][axis];
            for lower in [true, false] {
                let value = if lower {
                    mouth[axis] - room
                } else {
                    mouth[axis] + room
                };
                let label = format!(
                    "pocket: {name}{}{value:.4}@{from:.3}:{to:.3}",
                    if lower { ">=" } else { "<=" }
                );
                limits.push(
                    Limit::bound(Quantity::Position, 3, axis, lower, value)
                        .during(from, to)
                        .labelled(label),
                );
            }
        }
        Limits { limits }
    }
}

/// A limit written in a scenario file, in the hole's coordinates (origin at the mouth's
/// centre, world axes), with the command line's syntax: one of `bounds`, `velocity_bounds`,
/// `halfspace` or `plane`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitSpec {
    /// `AXIS>=V,AXIS<=V…[@T0:T1]` on positions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<String>,
    /// The same on velocities (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_bounds: Option<String>,
    /// `N1,N2,N3>=C[@T0:T1]` on positions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub halfspace: Option<String>,
    /// `N1,N2,N3=C[@T0:T1]` on positions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<String>,
}

impl LimitSpec {
    /// The limits in world coordinates for a hole whose mouth's centre is `mouth`.
    pub fn to_world(&self, mouth: [f64; 3]) -> std::result::Result<Limits, InvalidValue> {
        let given: Vec<(&str, &String)> = [
            ("bounds", &self.bounds),
            ("velocity_bounds", &self.velocity_bounds),
            ("halfspace", &self.halfspace),
            ("plane", &self.plane),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.as_ref().map(|v| (k, v)))
        .collect();
        let [(key, text)] = given.as_slice() else {
            return Err(InvalidValue(format!(
                "give exactly one of bounds, velocity_bounds, halfspace or plane, got {}",
                given.len()
            )));
        };
        let parsed = match *key {
            "bounds" => Limits::parse_bounds(text, Quantity::Position, 3),
            "velocity_bounds" => Limits::parse_bounds(text, Quantity::Velocity, 3),
            "halfspace" => Limits::parse_half_space(text, Quantity::Position, 3, false),
            _ => Limits::parse_half_space(text, Quantity::Position, 3, true),
        }
        .map_err(|e| InvalidValue(format!("{key} = \"{text}\": {e}")))?;
        // n·(x - mouth) >= c  <=>  n·x >= c + n·mouth
        let mouth = nalgebra::DVector::from_column_slice(&mouth);
        Ok(Limits {
            limits: parsed
                .limits
                .into_iter()
                .map(|mut l| {
                    if l.quantity == Quantity::Position {
                        l.offset += l.normal.dot(&mouth);
                    }
                    l
                })
                .collect(),
        })
    }
}

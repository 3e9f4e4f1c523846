//! Peg-in-hole: a block with a square through-hole of small clearance on the table, the arm's
//! square peg following an adapted tip trajectory, and the outcome read from physics.
//!
//! Success is decided by where the contacts let the peg go: the tip must end at least
//! `success_depth` below the hole's top, inside the hole. Nothing is decided from the
//! trajectory's geometry alone.

use std::path::Path;

use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::ColliderHandle;
use serde::{Deserialize, Serialize};

use crate::controller::{Command, PhaseTracking, Phases, SceneFrame, TipPath, Tracker, follow};
use crate::error::{InvalidValue, Result};
use crate::obstacle::Obstacle;
use crate::perturbation::Perturbation;
use crate::robot::{Rig, RobotSpec, ToolSpec};
use crate::tool::peg_down;
use crate::world::{PhysicsSettings, World, groups};

/// The hole block: a square through-hole in a block standing on the table (z = 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoleBlock {
    /// Hole axis position on the table (m, world x and y).
    pub centre: [f64; 2],
    /// Side of the square peg the hole is made for (m).
    pub peg_side: f64,
    /// Radial clearance per side between peg and hole (m).
    pub clearance: f64,
    /// Block height = hole depth (m).
    pub depth: f64,
    /// Outer side of the block (m).
    pub outer_side: f64,
    /// Friction coefficient of the block.
    pub friction: f64,
    /// How far the hole's axis leans from the vertical (degrees, 0–60); the block turns with it
    /// about the hole's top centre.
    pub tilt: f64,
    /// The horizontal direction the axis leans toward (degrees from world x, counter-clockwise).
    pub tilt_heading: f64,
}

impl Default for HoleBlock {
    fn default() -> Self {
        Self {
            centre: [0.5, 0.0],
            peg_side: 0.02,
            clearance: 0.0005,
            depth: 0.04,
            outer_side: 0.12,
            friction: 0.4,
            tilt: 0.0,
            tilt_heading: 0.0,
        }
    }
}

impl HoleBlock {
    /// Height of the hole's top above the table (m).
    pub fn top(&self) -> f64 {
        self.depth
    }

    /// Half the hole's side (m).
    pub fn hole_half_side(&self) -> f64 {
        0.5 * self.peg_side + self.clearance
    }

    /// The centre of the hole's mouth (m, world).
    pub fn top_centre(&self) -> Point3<f64> {
        Point3::new(self.centre[0], self.centre[1], self.top())
    }

    /// The hole's orientation: the world turned about a horizontal axis so that z is the hole's
    /// axis (pointing out of the hole); the identity for an upright hole.
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        let heading = self.tilt_heading.to_radians();
        let about = Vector3::new(-heading.sin(), heading.cos(), 0.0);
        UnitQuaternion::from_scaled_axis(about * self.tilt.to_radians())
    }

    /// The hole's axis, a unit vector pointing out of the hole.
    pub fn axis(&self) -> Vector3<f64> {
        self.rotation() * Vector3::z()
    }

    /// Whether the axis leans at all.
    pub fn is_tilted(&self) -> bool {
        self.tilt != 0.0
    }

    /// The tool orientation that inserts along the axis: pointing into the hole, its sides
    /// along the hole's walls.
    pub fn insertion_orientation(&self) -> UnitQuaternion<f64> {
        self.rotation() * peg_down()
    }

    /// The point on the hole's axis `depth_below_top` below its mouth.
    pub fn axis_point(&self, depth_below_top: f64) -> Point3<f64> {
        self.top_centre() - self.axis() * depth_below_top
    }

    /// `point` in the hole's coordinates: how far above the mouth along the axis (m; negative
    /// inside), and how far from the axis (m).
    pub fn axial_and_radial(&self, point: &Point3<f64>) -> (f64, f64) {
        let d = point - self.top_centre();
        let axial = d.dot(&self.axis());
        (axial, (d - self.axis() * axial).norm())
    }

    /// `point` in the hole's frame (origin at the mouth's centre, z along the axis).
    pub fn to_hole_frame(&self, point: &Point3<f64>) -> Vector3<f64> {
        self.rotation().inverse() * (point - self.top_centre())
    }

    /// Checks the geometry; `what` names the source in the message.
    pub fn validate(&self, what: &str) -> std::result::Result<(), InvalidValue> {
        let finite = self
            .centre
            .iter()
            .chain([
                &self.peg_side,
                &self.clearance,
                &self.depth,
                &self.outer_side,
            ])
            .all(|v| v.is_finite());
        if !finite {
            return Err(InvalidValue(format!("{what}: values must be finite")));
        }
        if let Some((field, message)) = crate::fields::first_not_positive(&[
            ("peg_side", self.peg_side),
            ("clearance", self.clearance),
            ("depth", self.depth),
        ]) {
            return Err(InvalidValue(format!("{what}.{field}: {message}")));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(InvalidValue(format!(
                "{what}: friction must be a finite number >= 0, got {}",
                self.friction
            )));
        }
        if !(self.tilt.is_finite() && (0.0..=60.0).contains(&self.tilt)) {
            return Err(InvalidValue(format!(
                "{what}.tilt: must be between 0 and 60 degrees, got {}",
                self.tilt
            )));
        }
        if !self.tilt_heading.is_finite() {
            return Err(InvalidValue(format!("{what}.tilt_heading: must be finite")));
        }
        if self.outer_side <= self.peg_side + 2.0 * self.clearance + 0.01 {
            return Err(InvalidValue(format!(
                "{what}: outer_side must exceed the hole by at least 10 mm"
            )));
        }
        Ok(())
    }

    /// Half extents and poses of the four walls that make the hole (no chamfer), turned with
    /// the axis about the mouth's centre.
    pub fn walls(&self) -> [([f64; 3], Isometry3<f64>); 4] {
        let h = self.hole_half_side();
        let b = 0.5 * self.outer_side;
        let z = 0.5 * self.depth;
        let side = 0.5 * (b - h);
        let mid = 0.5 * (b + h);
        let (top, turn) = (self.top_centre(), self.rotation());
        let at = |local: Vector3<f64>| {
            Isometry3::from_parts(Translation3::from(top.coords + turn * local), turn)
        };
        [
            ([side, b, z], at(Vector3::new(mid, 0.0, -z))),
            ([side, b, z], at(Vector3::new(-mid, 0.0, -z))),
            ([h, side, z], at(Vector3::new(0.0, mid, -z))),
            ([h, side, z], at(Vector3::new(0.0, -mid, -z))),
        ]
    }
}

/// Everything fixed about a peg-in-hole episode except the trajectory.
#[derive(Clone, Debug)]
pub struct PegTask {
    /// The arm (its home posture resolved).
    pub robot: RobotSpec,
    /// The bar attached to the end effector; `None`: the URDF carries the tool.
    pub tool: Option<ToolSpec>,
    /// The hole.
    pub hole: HoleBlock,
    /// Depth below the hole's top the tip must reach (m).
    pub success_depth: f64,
    /// Time the arm holds the trajectory's end before the outcome is read (s).
    pub settle: f64,
    /// Largest angle between the tool's and the hole's axis at the end for a success (degrees).
    pub axis_tolerance: f64,
    /// Peg–block contact force (N) at which the arm's protective stop halts the motion, as a
    /// collision reflex on a real arm would; without it a stiff position servo drives the peg
    /// across the block with kilonewtons.
    pub force_limit: f64,
    /// World settings.
    pub physics: PhysicsSettings,
    /// Faults the scene runs under (none by default).
    pub perturbation: Perturbation,
    /// Fixed boxes besides the block (a pocket's walls, bars), placed relative to the hole.
    pub obstacles: Vec<Obstacle>,
}

impl PegTask {
    /// The task with the repository's arm at `urdf`, the given hole, depth 20 mm, settle 0.5 s, force limit
    /// 100 N.
    pub fn new(urdf: &Path, hole: HoleBlock) -> Self {
        Self {
            robot: RobotSpec::panda7(urdf),
            tool: None,
            hole,
            success_depth: 0.02,
            axis_tolerance: AXIS_TOLERANCE,
            settle: 0.5,
            force_limit: 100.0,
            physics: PhysicsSettings::default(),
            perturbation: Perturbation::NONE,
            obstacles: Vec::new(),
        }
    }
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PegClass {
    /// Inserted to the required depth.
    Success,
    /// Touched the block but did not go in (stopped on the rim or jammed).
    RimContact,
    /// Never reached the hole (ended elsewhere without touching the block).
    Missed,
    /// The arm or the tool touched an obstacle (a pocket's wall, a bar): a failure whatever
    /// happened after.
    ObstacleContact,
    /// Inverse kinematics could not follow the trajectory.
    Unreachable,
    /// The simulation blew up.
    Unstable,
}

impl PegClass {
    /// The name used in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            PegClass::Success => "success",
            PegClass::RimContact => "rim_contact",
            PegClass::Missed => "missed",
            PegClass::ObstacleContact => "obstacle_contact",
            PegClass::Unreachable => "unreachable",
            PegClass::Unstable => "unstable",
        }
    }
}

/// What physics made of one trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PegOutcome {
    /// Outcome class.
    pub class: PegClass,
    /// Whether the class is [`PegClass::Success`].
    pub success: bool,
    /// Tip depth below the hole's mouth along its axis at the end (m; negative = above).
    pub insertion_depth: f64,
    /// Distance of the tip from the hole's axis when it first came down to the hole's mouth,
    /// or at the end if it never did (m).
    pub lateral_error: f64,
    /// Largest contact force between peg and block (N).
    pub max_contact_force: f64,
    /// Simulated time of the protective stop, if the force limit was hit (s).
    pub protective_stop: Option<f64>,
    /// RMS tip tracking error while the trajectory ran (m).
    pub tracking_rms: f64,
    /// The same per phase of the path: `transfer`, `hover` (within [`HOVER_RADIUS`] of the
    /// hole's axis, farther than [`DESCENT_HEIGHT`] above its mouth along the axis), `descent`
    /// (from the first target nearer than that).
    #[serde(default)]
    pub tracking_phases: Vec<PhaseTracking>,
    /// How many times slower than planned the path ran to keep within the joints' velocity
    /// limits (1: as planned).
    #[serde(default = "crate::controller::as_planned")]
    pub slowdown: f64,
    /// Simulated time (s).
    pub simulated_time: f64,
    /// What stopped the episode early, if anything.
    pub abort: Option<String>,
    /// Angle between the tool's axis and the hole's at the end (degrees).
    #[serde(default)]
    pub axis_error: f64,
    /// The first obstacle the arm or tool touched, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obstacle_contact: Option<ObstacleHit>,
}

/// Contact with an obstacle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObstacleHit {
    /// The obstacle first touched.
    pub name: String,
    /// Largest contact force with any obstacle over the episode (N).
    pub max_force: f64,
    /// When it was first touched, from the path's start (s).
    pub time: f64,
}

/// A peg-in-hole scene ready to run a trajectory.
pub struct PegScene {
    /// The world with arm, table and block.
    pub world: World,
    /// The task.
    pub task: PegTask,
    /// The block's colliders.
    pub block: Vec<ColliderHandle>,
    /// Rapier's link carrying the peg and the tip's pose in it.
    pub tip_link: (String, Isometry3<f64>),
    /// The arm's home posture (IK's null-space target).
    pub posture: DVector<f64>,
    /// Each obstacle's collider, in the order of [`PegTask::obstacles`].
    pub obstacles: Vec<ColliderHandle>,
}

impl PegScene {
    /// Builds the scene: the arm at its home posture, a table, the hole block.
    pub fn new(task: &PegTask) -> Result<Self> {
        task.hole.validate("hole")?;
        task.perturbation.validate("perturbation")?;
        let Rig {
            mut world,
            tip,
            home,
        } = Rig::new(&task.robot, task.tool.as_ref(), &task.physics)?;
        world.add_table(0.5);
        let block = task
            .hole
            .walls()
            .iter()
            .map(|(half, pose)| {
                world.add_fixed_cuboid(pose, *half, groups::OBJECT, task.hole.friction)
            })
            .collect();
        let hole = task.hole.centre;
        let obstacles = task
            .obstacles
            .iter()
            .map(|o| {
                o.validate(&format!("obstacle {}", o.name))?;
                Ok(world.add_fixed_cuboid(
                    &o.pose(hole),
                    o.half_extents(),
                    groups::OBJECT,
                    task.hole.friction,
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        task.perturbation.apply(&mut world);
        Ok(Self {
            world,
            task: task.clone(),
            block,
            tip_link: tip,
            posture: home,
            obstacles,
        })
    }

    /// Simulated tip position now.
    pub fn tip(&self) -> Point3<f64> {
        self.world
            .link_pose(&self.tip_link.0)
            .map(|pose| Point3::from((pose * self.tip_link.1).translation.vector))
            .unwrap_or_else(|| Point3::new(f64::NAN, f64::NAN, f64::NAN))
    }

    /// Runs `trajectory` (3-D tip positions, world frame, m) with the tool held along the
    /// hole's axis; see [`PegScene::run_path`].
    pub fn run(
        &mut self,
        trajectory: &lfd_core::Trajectory,
        observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<PegOutcome> {
        let path = TipPath::new(trajectory, self.task.hole.insertion_orientation())?;
        self.run_path(path, observe)
    }

    /// Runs tip poses (world frame, m): the tool turns as they say.
    pub fn run_poses(
        &mut self,
        poses: &lfd_core::pose::PoseTrajectory,
        observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<PegOutcome> {
        self.run_path(TipPath::from_poses(poses)?, observe)
    }

    /// Runs `path`: places the arm at its start, follows it, holds the end for the task's
    /// settle time and classifies the outcome; `observe` sees every step.
    pub fn run_path(
        &mut self,
        path: TipPath,
        mut observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<PegOutcome> {
        let mut tracker = Tracker::new(&self.world, self.posture.clone());
        tracker.faults = self.task.perturbation.control(self.world.dt());
        let hole = self.task.hole;
        let unreachable = |message: String| PegOutcome {
            class: PegClass::Unreachable,
            success: false,
            insertion_depth: f64::NAN,
            lateral_error: f64::NAN,
            max_contact_force: 0.0,
            protective_stop: None,
            tracking_rms: f64::NAN,
            tracking_phases: Vec::new(),
            slowdown: 1.0,
            simulated_time: 0.0,
            abort: Some(message),
            axis_error: f64::NAN,
            obstacle_contact: None,
        };
        if let Err(error) = tracker.place(&mut self.world, &path.pose(path.start_time())) {
            return Ok(unreachable(error.to_string()));
        }
        // a path faster than the arm's joints allow runs slowed down (reported)
        let planned = tracker.plan(&self.world.model, &path, self.world.dt());
        let slowdown = planned.as_ref().map_or(1.0, |p| p.slowdown);
        let path = planned
            .as_ref()
            .map_or_else(|_| path.clone(), |p| p.path.clone());
        let mut touched = false;
        let mut max_force: f64 = 0.0;
        let mut lateral_at_top = None;
        let mut last_time = path.start_time();
        let (link, offset) = self.tip_link.clone();
        let settle = self.task.settle;
        let force_limit = self.task.force_limit;
        let mut protective_stop = None;
        let block = self.block.clone();
        let peg_colliders = self.world.arm.tool.clone();
        let obstacles = self.obstacles.clone();
        let arm_colliders: Vec<ColliderHandle> = self
            .world
            .arm
            .colliders
            .values()
            .flatten()
            .chain(&peg_colliders)
            .copied()
            .collect();
        let names: Vec<String> = self.task.obstacles.iter().map(|o| o.name.clone()).collect();
        let mut hit: Option<ObstacleHit> = None;
        // the phases run in order: a target that rises again stays in the later phase
        let reached = std::cell::Cell::new(0);
        let phase_of = |_: f64, target: &Point3<f64>| {
            let (axial, radial) = hole.axial_and_radial(target);
            let phase = if axial < DESCENT_HEIGHT {
                2
            } else if radial <= HOVER_RADIUS {
                1
            } else {
                0
            };
            reached.set(reached.get().max(phase));
            reached.get()
        };
        let result = planned.and_then(|planned| {
            follow(
                &mut self.world,
                &mut tracker,
                &planned,
                settle,
                &link,
                &offset,
                Phases {
                    names: &["transfer", "hover", "descent"],
                    of: &phase_of,
                },
                |world, time| {
                    last_time = time;
                    let (contacts, force) = world.contacts_between(&peg_colliders, &block);
                    touched |= !contacts.is_empty();
                    max_force = max_force.max(force);
                    let tip = world
                        .link_pose(&link)
                        .map(|pose| Point3::from((pose * offset).translation.vector))
                        .unwrap_or_else(|| Point3::new(f64::NAN, f64::NAN, f64::NAN));
                    let (axial, radial) = hole.axial_and_radial(&tip);
                    if lateral_at_top.is_none() && axial <= 1e-3 {
                        lateral_at_top = Some(radial);
                    }
                    observe(&SceneFrame {
                        time,
                        world,
                        target: path.position(time),
                        tip,
                        contacts,
                        scalars: vec![("insertion_depth", -axial)],
                        objects: Vec::new(),
                        axes: world
                            .link_pose(&link)
                            .map(|pose| ("tool_axis", tip, (pose * offset).rotation * Vector3::z()))
                            .into_iter()
                            .collect(),
                    });
                    let mut obstacle_force: f64 = 0.0;
                    for (k, o) in obstacles.iter().enumerate() {
                        let (points, f) =
                            world.contacts_between(&arm_colliders, std::slice::from_ref(o));
                        if !points.is_empty() {
                            obstacle_force = obstacle_force.max(f);
                            hit.get_or_insert_with(|| ObstacleHit {
                                name: names[k].clone(),
                                max_force: 0.0,
                                time: time - path.start_time(),
                            });
                        }
                    }
                    if let Some(h) = hit.as_mut() {
                        h.max_force = h.max_force.max(obstacle_force);
                    }
                    if force.max(obstacle_force) > force_limit && protective_stop.is_none() {
                        protective_stop = Some(time - path.start_time());
                    }
                    if protective_stop.is_some() {
                        Command::Stop
                    } else {
                        Command::Continue
                    }
                },
            )
        });
        let tip = self.tip();
        let (axial, radial) = hole.axial_and_radial(&tip);
        let insertion_depth = -axial;
        let local = hole.to_hole_frame(&tip);
        let inside = local.x.abs() < hole.hole_half_side() && local.y.abs() < hole.hole_half_side();
        let lateral_error = lateral_at_top.unwrap_or(radial);
        let axis_error = self.tool_axis().map_or(f64::NAN, |axis| {
            axis.dot(&-hole.axis()).clamp(-1.0, 1.0).acos().to_degrees()
        });
        let (class, tracking, abort) = match result {
            Ok(report) => {
                let class = if hit.is_some() {
                    PegClass::ObstacleContact
                } else if inside
                    && insertion_depth >= self.task.success_depth
                    && axis_error <= self.task.axis_tolerance
                {
                    PegClass::Success
                } else if touched {
                    PegClass::RimContact
                } else {
                    PegClass::Missed
                };
                (class, report, None)
            }
            Err(abort) => abort.verdict(PegClass::Unstable, PegClass::Unreachable),
        };
        Ok(PegOutcome {
            success: class == PegClass::Success,
            class,
            insertion_depth,
            lateral_error,
            max_contact_force: max_force,
            protective_stop,
            tracking_rms: tracking.rms_error,
            tracking_phases: tracking.phases,
            slowdown,
            simulated_time: last_time - path.start_time(),
            abort,
            axis_error,
            obstacle_contact: hit,
        })
    }

    /// The tool's axis now (world, pointing out of the tip into the work), if the tip link is
    /// in the world.
    pub fn tool_axis(&self) -> Option<Vector3<f64>> {
        self.world
            .link_pose(&self.tip_link.0)
            .map(|pose| (pose * self.tip_link.1).rotation * Vector3::z())
    }
}

/// Default largest angle (degrees) between the tool's and the hole's axis for a success: a
/// 20 mm peg 20 mm deep in a hole 0.5 mm wider each side cannot lean more than about 3°.
pub const AXIS_TOLERANCE: f64 = 5.0;

/// Height above the hole's top (m) below which a tip target belongs to the descent.
pub const DESCENT_HEIGHT: f64 = 0.03;

/// Horizontal distance from the hole's axis (m) within which a target higher than
/// [`DESCENT_HEIGHT`] belongs to the hover.
pub const HOVER_RADIUS: f64 = 0.005;

//! Pushing: a small block on the table, pushed by the tool on the flange (the peg's lower end
//! serves as the pusher) along an adapted tip trajectory; the outcome is where friction and
//! contacts leave the block.

use std::path::Path;

use nalgebra::{DVector, Isometry3, Point3, Vector3};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::controller::{Command, PhaseTracking, Phases, SceneFrame, TipPath, Tracker, follow};
use crate::convert::{from_glam_pose, to_glam_pose};
use crate::error::{InvalidValue, Result};
use crate::robot::{Rig, RobotSpec, ToolSpec};
use crate::tool::peg_down;
use crate::world::{PhysicsSettings, World, groups};

/// The pushed block.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PushBlock {
    /// Initial centre on the table (m, world x and y).
    pub centre: [f64; 2],
    /// Side of the cube (m).
    pub side: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Friction coefficient (block–table and block–tool).
    pub friction: f64,
    /// Turn of the block about the vertical (degrees); absent: square to its push, one face
    /// turned toward the target (see [`PushTask::block_yaw`]).
    pub yaw_degrees: Option<f64>,
}

impl Default for PushBlock {
    fn default() -> Self {
        Self {
            centre: [0.45, 0.0],
            side: 0.05,
            mass: 0.2,
            friction: 0.5,
            yaw_degrees: None,
        }
    }
}

impl PushBlock {
    /// Checks the values; `what` names the source.
    pub fn validate(&self, what: &str) -> std::result::Result<(), InvalidValue> {
        if !self
            .centre
            .iter()
            .chain([&self.side, &self.mass, &self.friction])
            .chain(self.yaw_degrees.iter())
            .all(|v| v.is_finite())
        {
            return Err(InvalidValue(format!("{what}: values must be finite")));
        }
        if self.side <= 0.005 || self.mass <= 0.0 || self.friction < 0.0 {
            return Err(InvalidValue(format!(
                "{what}: side must exceed 5 mm, mass be positive, friction >= 0"
            )));
        }
        Ok(())
    }
}

/// A pushing episode's fixed parts.
#[derive(Clone, Debug)]
pub struct PushTask {
    /// The arm (its home posture resolved).
    pub robot: RobotSpec,
    /// The bar attached to the end effector; `None`: the URDF carries the tool.
    pub tool: Option<ToolSpec>,
    /// The block.
    pub block: PushBlock,
    /// Where the block should end (m, world x and y).
    pub target: [f64; 2],
    /// Largest distance of the block's centre from the target for success (m).
    pub tolerance: f64,
    /// Tilt of the block's up axis (rad) beyond which it counts as toppled.
    pub topple_angle: f64,
    /// Time held at the end before scoring (s).
    pub settle: f64,
    /// World settings.
    pub physics: PhysicsSettings,
    /// Faults the scene runs under (none by default).
    pub perturbation: crate::perturbation::Perturbation,
}

impl PushTask {
    /// The block's turn about the vertical (rad): the block's own `yaw_degrees`, or else the
    /// direction from the block to the target, so the tool pushes square onto a face. A flat
    /// push at more than `atan(friction)` from a face's normal (26.6° at friction 0.5) slides
    /// along the face instead of carrying the block; the tool turns with the block.
    pub fn block_yaw(&self) -> f64 {
        let c = self.block.centre;
        self.block.yaw_degrees.map_or_else(
            || (self.target[1] - c[1]).atan2(self.target[0] - c[0]),
            f64::to_radians,
        )
    }

    /// The tool's orientation: pointing down, its faces parallel to the block's.
    pub fn tool_orientation(&self) -> nalgebra::UnitQuaternion<f64> {
        nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.block_yaw()) * peg_down()
    }

    /// A task with the repository's arm at `urdf`, a 2 cm tolerance, 30° topple angle and 0.5 s settle.
    pub fn new(urdf: &Path, block: PushBlock, target: [f64; 2]) -> Self {
        Self {
            robot: RobotSpec::panda7(urdf),
            tool: None,
            block,
            target,
            tolerance: 0.02,
            topple_angle: 30f64.to_radians(),
            settle: 0.5,
            physics: PhysicsSettings::default(),
            perturbation: crate::perturbation::Perturbation::NONE,
        }
    }
}

/// How a push ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PushClass {
    /// The block ended within tolerance of the target, upright.
    Success,
    /// The tool touched the block but it did not reach the target.
    LostContact,
    /// The block tipped over.
    Toppled,
    /// The tool never touched the block.
    Missed,
    /// Inverse kinematics could not follow the trajectory.
    Unreachable,
    /// The simulation blew up.
    Unstable,
}

impl PushClass {
    /// The name used in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            PushClass::Success => "success",
            PushClass::LostContact => "lost_contact",
            PushClass::Toppled => "toppled",
            PushClass::Missed => "missed",
            PushClass::Unreachable => "unreachable",
            PushClass::Unstable => "unstable",
        }
    }
}

/// What physics made of one push.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PushOutcome {
    /// Outcome class.
    pub class: PushClass,
    /// Whether the class is [`PushClass::Success`].
    pub success: bool,
    /// Distance of the block's final centre from the target in the plane (m).
    pub target_error: f64,
    /// Final tilt of the block's up axis (rad).
    pub tilt: f64,
    /// Steps with tool–block contact.
    pub contact_steps: usize,
    /// RMS tip tracking error while the trajectory ran (m).
    pub tracking_rms: f64,
    /// The same per phase of the path: `approach` until the tip's target first comes within
    /// reach of the block (its half side plus the tool's half width and 5 mm from the
    /// block's centre, horizontally), `push` from then on.
    #[serde(default)]
    pub tracking_phases: Vec<PhaseTracking>,
    /// How many times slower than planned the path ran to keep within the joints' velocity
    /// limits (1: as planned).
    #[serde(default = "crate::controller::as_planned")]
    pub slowdown: f64,
    /// What stopped the episode early, if anything.
    pub abort: Option<String>,
}

/// A pushing scene ready to run a trajectory.
pub struct PushScene {
    /// The world with arm, table and block.
    pub world: World,
    /// The task.
    pub task: PushTask,
    /// The block's body and collider.
    pub block: (RigidBodyHandle, ColliderHandle),
    tip_link: (String, Isometry3<f64>),
    posture: DVector<f64>,
}

impl PushScene {
    /// Builds the scene: the arm at home, a table, the block resting on it.
    pub fn new(task: &PushTask) -> Result<Self> {
        task.block.validate("block")?;
        task.perturbation.validate("perturbation")?;
        let Rig {
            mut world,
            tip: tip_link,
            home: posture,
        } = Rig::new(&task.robot, task.tool.as_ref(), &task.physics)?;
        world.add_table(task.block.friction);
        let b = &task.block;
        let half = 0.5 * b.side;
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::new(b.centre[0], b.centre[1], half),
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), task.block_yaw()),
        );
        let body = RigidBodyBuilder::dynamic()
            .pose(to_glam_pose(&pose))
            .can_sleep(false)
            .build();
        let body = world.physics.bodies.insert(body);
        let density = b.mass / b.side.powi(3);
        let collider = ColliderBuilder::cuboid(half as Real, half as Real, half as Real)
            .density(density as Real)
            .friction(b.friction as Real)
            .collision_groups(groups::of(groups::OBJECT))
            .build();
        let collider =
            world
                .physics
                .colliders
                .insert_with_parent(collider, body, &mut world.physics.bodies);
        task.perturbation.apply(&mut world);
        Ok(Self {
            world,
            task: task.clone(),
            block: (body, collider),
            tip_link,
            posture,
        })
    }

    /// The block's pose now.
    pub fn block_pose(&self) -> Isometry3<f64> {
        from_glam_pose(self.world.physics.bodies[self.block.0].position())
    }

    /// Runs `trajectory` (3-D tip positions, world frame, m) and classifies the outcome;
    /// `observe` sees every step.
    pub fn run(
        &mut self,
        trajectory: &lfd_core::Trajectory,
        mut observe: impl FnMut(&SceneFrame<'_>),
    ) -> Result<PushOutcome> {
        let path = TipPath::new(trajectory, self.task.tool_orientation())?;
        let mut tracker = Tracker::new(&self.world, self.posture.clone());
        tracker.faults = self.task.perturbation.control(self.world.dt());
        if let Err(error) = tracker.place(&mut self.world, &path.pose(path.start_time())) {
            return Ok(PushOutcome {
                class: PushClass::Unreachable,
                success: false,
                target_error: f64::NAN,
                tilt: f64::NAN,
                contact_steps: 0,
                tracking_rms: f64::NAN,
                tracking_phases: Vec::new(),
                slowdown: 1.0,
                abort: Some(error.to_string()),
            });
        }
        // a path faster than the arm's joints allow runs slowed down (reported)
        let planned = tracker.plan(&self.world.model, &path, self.world.dt());
        let slowdown = planned.as_ref().map_or(1.0, |p| p.slowdown);
        let path = planned
            .as_ref()
            .map_or_else(|_| path.clone(), |p| p.path.clone());
        let tool = self.world.arm.tool.clone();
        let (link, offset) = self.tip_link.clone();
        let block_collider = self.block.1;
        let mut contact_steps = 0;
        let block_body = self.block.0;
        let half = 0.5 * self.task.block.side;
        let target = self.task.target;
        let observer = |world: &World, time: f64| {
            let (contacts, _) = world.contacts_between(&tool, &[block_collider]);
            contact_steps += !contacts.is_empty() as usize;
            let pose = from_glam_pose(world.physics.bodies[block_body].position());
            let tip = world
                .link_pose(&link)
                .map(|p| Point3::from((p * offset).translation.vector))
                .unwrap_or_else(|| Point3::new(f64::NAN, f64::NAN, f64::NAN));
            let distance = ((pose.translation.x - target[0]).powi(2)
                + (pose.translation.y - target[1]).powi(2))
            .sqrt();
            observe(&SceneFrame {
                time,
                world,
                target: path.position(time),
                tip,
                contacts,
                scalars: vec![("block_target_distance", distance)],
                objects: vec![("block", pose, [half, half, half])],
                axes: Vec::new(),
            });
            Command::Continue
        };
        let tool_half_width = (self.task.tool.as_ref())
            .map_or(crate::tool::TOOL_HALF_WIDTH, |tool| tool.half_width());
        let reach = half + tool_half_width + 0.005;
        let start_centre = self.task.block.centre;
        let pushing = std::cell::Cell::new(false);
        let phase_of = |_: f64, target: &Point3<f64>| {
            let distance = (target.x - start_centre[0]).hypot(target.y - start_centre[1]);
            pushing.set(pushing.get() || distance <= reach);
            usize::from(pushing.get())
        };
        let result = planned.and_then(|planned| {
            follow(
                &mut self.world,
                &mut tracker,
                &planned,
                self.task.settle,
                &link,
                &offset,
                Phases {
                    names: &["approach", "push"],
                    of: &phase_of,
                },
                observer,
            )
        });
        let pose = self.block_pose();
        let centre = Point3::from(pose.translation.vector);
        let target_error = ((centre.x - self.task.target[0]).powi(2)
            + (centre.y - self.task.target[1]).powi(2))
        .sqrt();
        let up = pose.rotation * Vector3::z();
        let tilt = up.z.clamp(-1.0, 1.0).acos();
        let (class, tracking, abort) = match result {
            Ok(report) => {
                let class = if tilt > self.task.topple_angle {
                    PushClass::Toppled
                } else if target_error <= self.task.tolerance {
                    PushClass::Success
                } else if contact_steps > 0 {
                    PushClass::LostContact
                } else {
                    PushClass::Missed
                };
                (class, report, None)
            }
            Err(abort) => abort.verdict(PushClass::Unstable, PushClass::Unreachable),
        };
        Ok(PushOutcome {
            success: class == PushClass::Success,
            class,
            target_error,
            tilt,
            contact_steps,
            tracking_rms: tracking.rms_error,
            tracking_phases: tracking.phases,
            slowdown,
            abort,
        })
    }
}

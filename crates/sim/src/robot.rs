//! A scenario's arm: [`RobotSpec`] (the `[robot]` table: which URDF, which link is the end
//! effector, the home posture, the servo gains) and [`ToolSpec`] (the `[tool]` table: the peg or
//! pusher the scenario attaches to the end effector), put together into a [`Rig`] — the arm in
//! a new world with its tool, the tip frame the controller moves and the tool's colliders.
//!
//! Any URDF tree whose path from the base link to the end effector is a serial chain of 6 or 7
//! revolute or continuous joints (and any number of fixed ones) works. Joints off that path — a gripper's
//! fingers, mimic joints — are held fixed at their zero position; a joint of another type on
//! the path is refused by name.

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::{ColliderBuilder, ColliderHandle, Real};
use rapier3d_urdf::urdf_rs;
use serde::{Deserialize, Serialize};

use crate::arm::{ArmModel, JointKind, LinkMass};
use crate::convert::to_glam_pose;
use crate::error::{Result, SimError};
use crate::ik::{self, IkOptions};
use crate::world::{ArmSpec, GainRule, MeshCollision, PhysicsSettings, ServoGains, World, groups};

/// The repository's arm, relative to the `scenarios` folder.
pub(crate) fn default_urdf() -> PathBuf {
    PathBuf::from("../assets/robots/panda7/panda7.urdf")
}

/// Actuated joints a chain may have.
pub const SUPPORTED_DOF: [usize; 2] = [6, 7];

/// The `[robot]` table: the arm a scenario runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// The robot description (URDF), relative to the scenario file.
    #[serde(default = "default_urdf")]
    pub urdf: PathBuf,
    /// Folders searched for `package://` meshes besides the URDF's ancestors, relative to the
    /// scenario file.
    #[serde(default)]
    pub package_paths: Vec<PathBuf>,
    /// The link fixed to the world origin; the URDF's root link when absent.
    #[serde(default)]
    pub base: Option<String>,
    /// The link the tool is attached to; without a `[tool]` table, the tip of a tool the URDF
    /// carries itself.
    pub end_effector: String,
    /// Where episodes start and IK's null space pulls: joint values (rad), or `"ik"` to solve
    /// for the scenario's first demonstration point.
    #[serde(default)]
    pub home: Home,
    /// Per-joint gains; absent: derived from the arm's own inertia by [`GainRule`] (each
    /// joint a critically damped 10 Hz loop on the inertia it moves, capped by its effort).
    #[serde(default)]
    pub gains: Option<Vec<ServoGains>>,
    /// How collision meshes become colliders.
    #[serde(default)]
    pub mesh_collision: MeshCollision,
}

/// The home posture of a [`RobotSpec`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "HomeText", into = "HomeText")]
pub enum Home {
    /// Joint values (rad), indexed like `q`.
    Joints(Vec<f64>),
    /// Solved by IK for the scenario's first demonstration point (see [`RobotSpec::resolve_home`]).
    #[default]
    Ik,
}

#[derive(Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum HomeText {
    Joints(Vec<f64>),
    Word(String),
}

impl TryFrom<HomeText> for Home {
    type Error = String;
    fn try_from(text: HomeText) -> std::result::Result<Self, String> {
        match text {
            HomeText::Joints(q) => Ok(Home::Joints(q)),
            HomeText::Word(w) if w == "ik" => Ok(Home::Ik),
            HomeText::Word(w) => Err(format!(
                "home must be a list of joint values (rad) or \"ik\", got \"{w}\""
            )),
        }
    }
}

impl From<Home> for HomeText {
    fn from(home: Home) -> Self {
        match home {
            Home::Joints(q) => HomeText::Joints(q),
            Home::Ik => HomeText::Word("ik".into()),
        }
    }
}

impl Default for RobotSpec {
    fn default() -> Self {
        Self::panda7(&default_urdf())
    }
}

impl RobotSpec {
    /// The repository's Panda-like arm at `urdf`, whose description carries the peg: end
    /// effector `peg_tip`, the gains and home of [`ArmSpec::panda7`].
    pub fn panda7(urdf: &Path) -> Self {
        let arm = ArmSpec::panda7();
        Self {
            urdf: urdf.to_path_buf(),
            package_paths: Vec::new(),
            base: None,
            end_effector: "peg_tip".into(),
            home: Home::Joints(arm.home),
            gains: Some(arm.gains),
            mesh_collision: MeshCollision::default(),
        }
    }

    /// The arm's name in tables and records: its URDF's file stem (`panda7`, `iiwa14`).
    pub fn name(&self) -> String {
        self.urdf
            .file_stem()
            .map_or_else(|| "robot".into(), |s| s.to_string_lossy().into_owned())
    }

    /// Paths written in the scenario at `scenario` made relative to its folder, then
    /// `package_paths` (the command line's) appended.
    pub fn locate_beside(&mut self, scenario: &Path, package_paths: &[PathBuf]) {
        self.urdf = crate::fields::beside(scenario, &self.urdf);
        for package in &mut self.package_paths {
            *package = crate::fields::beside(scenario, package);
        }
        self.package_paths.extend_from_slice(package_paths);
    }

    /// Replaces [`Home::Ik`] with a posture that puts the tool's tip at `targets[0]` (the
    /// scenario's first demonstration point): IK from the middle of the joint ranges and from
    /// seeded postures about it, for each quarter turn of a `[tool]` bar about its own axis (a symmetry of
    /// its square or round section, so the same tool), keeping the posture from which IK
    /// reaches the most of `targets`, then the one whose postures at home and at every target
    /// stay farthest from the joint limits; the bar's chosen
    /// turn is written into `tool.rpy`. Joint values are checked against the limits.
    pub fn resolve_home(
        &mut self,
        tool: Option<&mut ToolSpec>,
        targets: &[Isometry3<f64>],
    ) -> Result<()> {
        // the description is read once; each turn of the bar extends a copy of its chain
        let (_, bare) = self.chain(None)?;
        if let Some(bar) = tool.as_deref() {
            bar.validate()?;
        }
        let model = &bare;
        if let Home::Joints(q) = &self.home {
            if q.len() != model.dof() || !model.within_limits(q, 1e-9) {
                return Err(SimError::Invalid(format!(
                    "robot.home: {} values for an arm with {} joints, or outside the joint \
                     limits ({:?}); give {} values within the limits or \"ik\"",
                    q.len(),
                    model.dof(),
                    q,
                    model.dof()
                )));
            }
            return Ok(());
        }
        let Some(first) = targets.first() else {
            return Err(SimError::Invalid(
                "robot.home = \"ik\" needs the scenario's first point".into(),
            ));
        };
        // as the reach check solves from home; the home itself walks from far seeds
        let options = IkOptions {
            max_iters: 400,
            ..IkOptions::default()
        };
        let walk = IkOptions {
            max_step: HOME_IK_STEP,
            ..options
        };
        let turns: Vec<Option<ToolSpec>> = match tool.as_deref() {
            Some(bar) => (0..4).map(|k| Some(bar.turned(k))).collect(),
            None => vec![None],
        };
        // (targets reached, limit clearance, posture, turned bar)
        let mut best: Option<(usize, f64, DVector<f64>, Option<ToolSpec>)> = None;
        for turned in turns {
            let mut model = bare.clone();
            if let Some(bar) = &turned {
                bar.attach_to(&mut model)?;
            }
            for seed in home_seeds(&model) {
                let solution = ik::solve(&model, first, &seed, &seed, &walk);
                if !solution.reached {
                    continue;
                }
                let q = solution.q;
                // the paths run between these postures: the worst margin over all of them
                let mut reached = 0;
                let mut clearance = limit_clearance(&model, q.as_slice());
                for target in &targets[1..] {
                    let there = ik::solve(&model, target, &q, &q, &options);
                    if there.reached {
                        reached += 1;
                        clearance = clearance.min(limit_clearance(&model, there.q.as_slice()));
                    }
                }
                let better = best
                    .as_ref()
                    .is_none_or(|(r, c, _, _)| reached > *r || (reached == *r && clearance > *c));
                if better {
                    best = Some((reached, clearance, q, turned));
                }
            }
        }
        let (_, _, q, turned) = best.ok_or_else(|| {
            SimError::Unreachable(format!(
                "robot.home = \"ik\": no posture of `{}` puts `{}` at {:?} with the task's tool \
                 orientation; give the joint values instead",
                self.urdf.display(),
                self.end_effector,
                first.translation.vector.as_slice()
            ))
        })?;
        if let (Some(tool), Some(turned)) = (tool, turned) {
            *tool = turned;
        }
        self.home = Home::Joints(q.iter().copied().collect());
        Ok(())
    }

    /// The parsed description (meshes resolved, joints off the chain made fixed) and the chain
    /// from the base to the tool's tip.
    pub fn chain(&self, tool: Option<&ToolSpec>) -> Result<(urdf_rs::Robot, ArmModel)> {
        let mut robot = crate::description::read_robot(&self.urdf, &self.package_paths)?;
        let urdf_err = |message: String| SimError::Urdf {
            path: self.urdf.clone(),
            message,
        };
        let root = match &self.base {
            Some(base) => base.clone(),
            None => root_link(&robot).map_err(urdf_err)?,
        };
        // a link the scenario names that the description lacks is the scenario's error
        let links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        for (field, name) in [
            ("robot.end_effector", Some(&self.end_effector)),
            ("robot.base", self.base.as_ref()),
        ] {
            if let Some(name) = name
                && !links.contains(&name.as_str())
            {
                return Err(SimError::Invalid(format!(
                    "{field}: `{}` has no link named `{name}`; its links are {}",
                    self.urdf.display(),
                    links.join(", ")
                )));
            }
        }
        let mut model = ArmModel::from_robot(
            &robot,
            &self.urdf,
            &root,
            &self.end_effector,
            Isometry3::identity(),
        )?;
        if !SUPPORTED_DOF.contains(&model.dof()) {
            return Err(urdf_err(format!(
                "the chain from `{root}` to `{}` has {} revolute joints; autolfd drives arms \
                 with 6 or 7, revolute or continuous (is `end_effector` the right link?)",
                self.end_effector,
                model.dof()
            )));
        }
        let on_chain = |name: &str| model.chain.iter().any(|j| j.name == name);
        for joint in &mut robot.joints {
            if on_chain(&joint.name) {
                if let Some(mimic) = &joint.mimic {
                    return Err(urdf_err(format!(
                        "joint `{}` on the chain to `{}` mimics `{}`: the chain's joints must \
                         move independently",
                        joint.name, self.end_effector, mimic.joint
                    )));
                }
            } else {
                // fingers and mimic joints: held at their zero position
                joint.joint_type = urdf_rs::JointType::Fixed;
            }
        }
        if let Some(tool) = tool {
            tool.attach_to(&mut model)?;
        }
        Ok((robot, model))
    }

    /// The joint gains: the table's, or derived by [`GainRule`] from the inertia each joint
    /// moves at `home` (the mass matrix's diagonal plus `armature`) and its effort limit.
    fn gains_for(
        &self,
        model: &ArmModel,
        home: &DVector<f64>,
        armature: f64,
    ) -> Result<Vec<ServoGains>> {
        match &self.gains {
            Some(gains) => {
                let valid = gains.iter().all(|g| {
                    g.kp.is_finite()
                        && g.kv.is_finite()
                        && g.integral_time.is_finite()
                        && g.kp > 0.0
                        && g.kv >= 0.0
                        && g.integral_time > 0.0
                });
                if gains.len() != model.dof() || !valid {
                    return Err(SimError::Invalid(format!(
                        "robot.gains: {} entries for an arm with {} joints, each needs kp > 0, \
                         kv >= 0 and integral_time > 0 (or leave the table out: gains then \
                         follow from the arm's inertia)",
                        gains.len(),
                        model.dof()
                    )));
                }
                Ok(gains.clone())
            }
            None => {
                let inertia = model.mass_matrix(home.as_slice());
                let rule = GainRule::default();
                Ok(model
                    .limits
                    .iter()
                    .enumerate()
                    .map(|(i, l)| rule.gains(inertia[(i, i)] + armature, l.effort))
                    .collect())
            }
        }
    }
}

/// Seeds for the home IK: the middle of the joint ranges, then postures drawn uniformly from
/// the middle 60 % of each range with a fixed seed (any arm's layout, the same every load).
fn home_seeds(model: &ArmModel) -> Vec<DVector<f64>> {
    use rand::{Rng, SeedableRng};
    let mid = DVector::from_iterator(
        model.dof(),
        model.limits.iter().map(|l| 0.5 * (l.lower + l.upper)),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x401e);
    let mut seeds = vec![mid];
    for _ in 0..HOME_SEEDS {
        seeds.push(DVector::from_iterator(
            model.dof(),
            model.limits.iter().map(|l| {
                let half = 0.3 * (l.upper - l.lower);
                0.5 * (l.lower + l.upper) + rng.random_range(-half..=half)
            }),
        ));
    }
    seeds
}

/// Drawn seeds of the home IK besides the middle of the ranges.
const HOME_SEEDS: usize = 16;

/// Largest joint move (rad) of one home-IK iteration: from a seed far from the solution, full
/// steps run onto the joint limits and stall there (measured on a 6-joint arm: 3 of 64 random
/// seeds reached the target with full steps, 12 with 0.2 rad steps).
const HOME_IK_STEP: f64 = 0.2;

/// The smallest distance of `q` from a joint limit, as a fraction of that joint's range.
fn limit_clearance(model: &ArmModel, q: &[f64]) -> f64 {
    q.iter()
        .zip(&model.limits)
        .map(|(v, l)| ((v - l.lower).min(l.upper - v)) / (l.upper - l.lower))
        .fold(f64::INFINITY, f64::min)
}

/// The one link that is no joint's child.
fn root_link(robot: &urdf_rs::Robot) -> std::result::Result<String, String> {
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|name| !robot.joints.iter().any(|j| j.child.link == *name))
        .collect();
    match roots.as_slice() {
        [root] => Ok(root.to_string()),
        [] => Err(format!(
            "every link is some joint's child, so the joints form a loop{}: no root link; \
             remove the joint that closes it",
            robot
                .joints
                .first()
                .map(|j| format!(
                    " (joint `{}` is on it)",
                    loop_joint(robot).unwrap_or(&j.name)
                ))
                .unwrap_or_default()
        )),
        many => Err(format!(
            "{} links have no parent ({}): the description is not one tree; name the arm's \
             base link with `robot.base`",
            many.len(),
            many.join(", ")
        )),
    }
}

/// A joint on a loop of `robot`'s joint graph: walking up parents from any link repeats one.
fn loop_joint(robot: &urdf_rs::Robot) -> Option<&String> {
    let first = robot.links.first()?;
    let mut seen = std::collections::HashSet::new();
    let mut link = first.name.as_str();
    loop {
        let joint = robot.joints.iter().find(|j| j.child.link == link)?;
        if !seen.insert(joint.name.as_str()) {
            return Some(&joint.name);
        }
        link = joint.parent.link.as_str();
    }
}

/// The cross-section of a [`ToolSpec`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ToolShape {
    /// A square bar (a peg for a square hole; its side faces push flat).
    Square,
    /// A round bar (a cylindrical peg or pusher).
    Round,
}

impl ToolShape {
    /// The turn from rapier's shape axis to the bar's (+z): cylinders stand along y.
    fn bar_turn(self) -> UnitQuaternion<f64> {
        match self {
            ToolShape::Square => UnitQuaternion::identity(),
            ToolShape::Round => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
        }
    }
}

/// The `[tool]` table: a straight bar attached to the end effector, along its +z axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// Cross-section.
    pub shape: ToolShape,
    /// Side of the square or diameter of the round bar (m).
    pub width: f64,
    /// Length from the end effector to the tip (m).
    pub length: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Where the bar starts in the end effector's frame (m).
    #[serde(default)]
    pub offset: [f64; 3],
    /// Turn of the bar in the end effector's frame (roll, pitch, yaw in rad, URDF order).
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl ToolSpec {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, what: &str| SimError::Invalid(format!("tool.{field}: {what}"));
        if let Some((field, what)) = crate::fields::first_not_positive(&[
            ("width", self.width),
            ("length", self.length),
            ("mass", self.mass),
        ]) {
            return Err(bad(field, &what));
        }
        if !self.offset.iter().chain(&self.rpy).all(|v| v.is_finite()) {
            return Err(bad("offset", "offset and rpy must be finite"));
        }
        if self.width > self.length {
            return Err(bad(
                "width",
                "must not exceed the length (a bar, not a plate)",
            ));
        }
        Ok(())
    }

    /// Half the width of the faces that push (m).
    pub fn half_width(&self) -> f64 {
        0.5 * self.width
    }

    /// The same bar turned by `quarter_turns` × 90° about its own axis.
    pub fn turned(&self, quarter_turns: u8) -> ToolSpec {
        let [roll, pitch, yaw] = self.rpy;
        let turn = UnitQuaternion::from_axis_angle(
            &Vector3::z_axis(),
            FRAC_PI_2 * f64::from(quarter_turns % 4),
        );
        let rotation = UnitQuaternion::from_euler_angles(roll, pitch, yaw) * turn;
        let (roll, pitch, yaw) = rotation.euler_angles();
        ToolSpec {
            rpy: if quarter_turns.is_multiple_of(4) {
                self.rpy
            } else {
                [roll, pitch, yaw]
            },
            ..*self
        }
    }

    /// Pose of the bar's base in the end effector's frame.
    pub fn base_in_end_effector(&self) -> Isometry3<f64> {
        let [x, y, z] = self.offset;
        let [roll, pitch, yaw] = self.rpy;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        )
    }

    /// Pose of the tip (the bar's far end) in the end effector's frame.
    pub fn tip_in_end_effector(&self) -> Isometry3<f64> {
        self.base_in_end_effector() * Translation3::new(0.0, 0.0, self.length)
    }

    /// Adds the bar to `model`: its tip becomes the chain's tip, its mass joins the end
    /// effector's frame.
    pub fn attach_to(&self, model: &mut ArmModel) -> Result<()> {
        self.validate()?;
        let frame = model.chain.len();
        let base = self.base_in_end_effector();
        let com = base * Point3::new(0.0, 0.0, 0.5 * self.length);
        let rotation = base.rotation.to_rotation_matrix();
        model.attach(
            "tool_tip",
            self.tip_in_end_effector(),
            LinkMass {
                link: "tool".into(),
                frame,
                mass: self.mass,
                com,
                inertia: rotation.matrix() * self.inertia() * rotation.matrix().transpose(),
            },
        );
        Ok(())
    }

    /// The bar's inertia about its centre, in its own axes (+z along the bar; kg·m²): a solid
    /// cuboid or cylinder of uniform density, as the simulator derives it from the collider.
    pub fn inertia(&self) -> nalgebra::Matrix3<f64> {
        let (m, length) = (self.mass, self.length);
        let (across, along) = match self.shape {
            ToolShape::Square => {
                let w2 = self.width * self.width;
                (m * (w2 + length * length) / 12.0, m * w2 / 6.0)
            }
            ToolShape::Round => {
                let r2 = self.half_width() * self.half_width();
                (m * (3.0 * r2 + length * length) / 12.0, m * r2 / 2.0)
            }
        };
        nalgebra::Matrix3::from_diagonal(&Vector3::new(across, across, along))
    }

    fn collider(&self, friction: f64) -> ColliderBuilder {
        let half = 0.5 * self.length;
        let builder = match self.shape {
            ToolShape::Square => ColliderBuilder::cuboid(
                self.half_width() as Real,
                self.half_width() as Real,
                half as Real,
            ),
            ToolShape::Round => ColliderBuilder::cylinder(half as Real, self.half_width() as Real),
        };
        builder
            .mass(self.mass as Real)
            .friction(friction as Real)
            .collision_groups(groups::of(groups::TOOL))
    }
}

/// The arm of a scenario in a new world, its tool attached.
pub struct Rig {
    /// The world with the arm in it (no table or task objects yet).
    pub world: World,
    /// The link whose rigid body carries the tool, and the tool tip's pose in it.
    pub tip: (String, Isometry3<f64>),
    /// The home posture, where the arm stands.
    pub home: DVector<f64>,
}

impl Rig {
    /// Loads `robot` with `tool` (or the tool its URDF carries) into a world with `physics`,
    /// standing at its home posture, which must be resolved ([`RobotSpec::resolve_home`]).
    pub fn new(
        robot: &RobotSpec,
        tool: Option<&ToolSpec>,
        physics: &PhysicsSettings,
    ) -> Result<Self> {
        let (description, model) = robot.chain(None)?;
        let Home::Joints(home) = &robot.home else {
            return Err(SimError::Invalid(
                "robot.home is \"ik\": resolve it for the scenario's first point before \
                 building the arm (RobotSpec::resolve_home)"
                    .into(),
            ));
        };
        let home = DVector::from_row_slice(home);
        let revolute: Vec<usize> = model
            .chain
            .iter()
            .enumerate()
            .filter(|(_, j)| matches!(j.kind, JointKind::Revolute { .. }))
            .map(|(k, _)| k)
            .collect();
        let (first, last) = (revolute[0], revolute[revolute.len() - 1]);
        // the links that stand on the table: the root, what is fixed to it, and the first
        // moving link; what the chain carries past its last joint is the tool
        let base_links = std::iter::once(model.root.clone())
            .chain(model.chain[..=first].iter().map(|j| j.child.clone()))
            .collect();
        let tool_links = model.chain[last + 1..]
            .iter()
            .map(|j| j.child.clone())
            .collect();
        let defaults = ArmSpec::panda7();
        // the gains see the arm as it will run: with the tool it carries
        let mut carrying = model.clone();
        if let Some(tool) = tool {
            tool.attach_to(&mut carrying)?;
        }
        let spec = ArmSpec {
            gains: robot.gains_for(&carrying, &home, defaults.armature)?,
            base_links,
            tool_links,
            home: home.iter().copied().collect(),
            package_paths: robot.package_paths.clone(),
            mesh_collision: robot.mesh_collision,
            ..defaults
        };
        let mut world = World::with_robot(description, &robot.urdf, model, &spec, physics, &home)?;
        // the carrying body: the last link of the chain that the loader kept as a rigid body
        let carrier = world
            .model
            .chain
            .iter()
            .rev()
            .map(|j| j.child.clone())
            .find(|link| world.arm.bodies.contains_key(link))
            .ok_or_else(|| SimError::Urdf {
                path: robot.urdf.clone(),
                message: format!(
                    "no link between the last joint and `{}` has a rigid body",
                    robot.end_effector
                ),
            })?;
        let end_effector_in_carrier =
            world
                .model
                .tip_in_link(&carrier)
                .ok_or_else(|| SimError::Urdf {
                    path: robot.urdf.clone(),
                    message: format!("`{}` must be fixed to `{carrier}`", robot.end_effector),
                })?;
        if let Some(tool) = tool {
            tool.attach_to(&mut world.model)?;
            let body = world.arm.bodies[&carrier];
            let bar_in_carrier = end_effector_in_carrier
                * tool.base_in_end_effector()
                * Translation3::new(0.0, 0.0, 0.5 * tool.length)
                * tool.shape.bar_turn();
            let collider = tool
                .collider(spec.friction)
                .position(to_glam_pose(&bar_in_carrier))
                .build();
            let physics = &mut world.physics;
            let handle = physics
                .colliders
                .insert_with_parent(collider, body, &mut physics.bodies);
            world.arm.tool = vec![handle];
            world
                .arm
                .colliders
                .entry(carrier.clone())
                .or_default()
                .push(handle);
        }
        let tip_offset = end_effector_in_carrier
            * tool.map_or_else(Isometry3::identity, ToolSpec::tip_in_end_effector);
        Ok(Self {
            world,
            tip: (carrier, tip_offset),
            home,
        })
    }

    /// The tool's colliders (the `[tool]` bar, or the colliders of the links the URDF's chain
    /// carries past its last joint).
    pub fn tool_colliders(&self) -> &[ColliderHandle] {
        &self.world.arm.tool
    }
}

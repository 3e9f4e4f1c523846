//! [`World`]: a rapier world configured so that tight contacts come out right, with the arm
//! loaded from URDF as a fixed-root multibody driven by joint position motors.
//!
//! The settings follow measurements recorded in the project's reference notes: with rapier's
//! defaults a 0.5 mm-clearance hole behaves as if it had a lid (contact recycling keeps a stale
//! upward normal; the 2 cm prediction distance produces kilonewton spikes at the rim; soft static
//! contacts let an offset peg sink into the rim).

use crate::error::UnstableStep;
use std::collections::HashMap;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
use std::path::{Path, PathBuf};

use nalgebra::{DVector, Isometry3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::arm::{ArmModel, GRAVITY};
use crate::convert::{to_glam_pose, to_glam_vec};
use crate::error::{Result, SimError};

/// Collision groups of the scene: which shapes may touch which.
pub mod groups {
    use rapier3d::prelude::{Group, InteractionGroups, InteractionTestMode};

    /// Links that sit on the table (base and first link): they touch nothing, because contact
    /// with the table under the base makes the multibody blow up.
    pub const BASE: Group = Group::GROUP_1;
    /// The other arm links.
    pub const ARM: Group = Group::GROUP_2;
    /// The tool on the flange (peg, pusher).
    pub const TOOL: Group = Group::GROUP_3;
    /// The table top.
    pub const TABLE: Group = Group::GROUP_4;
    /// Task objects: the hole block, a pushed block.
    pub const OBJECT: Group = Group::GROUP_5;

    /// Interaction groups for a collider in `group`.
    pub fn of(group: Group) -> InteractionGroups {
        let filter = if group == BASE {
            Group::NONE
        } else if group == ARM || group == TOOL {
            TABLE | OBJECT
        } else if group == TABLE {
            ARM | TOOL | OBJECT
        } else {
            ARM | TOOL | TABLE | OBJECT
        };
        InteractionGroups::new(group, filter, InteractionTestMode::And)
    }
}

/// Centre of the table's top slab (m, world); its top face is z = 0.
pub const TABLE_CENTRE: [f64; 3] = [0.3, 0.0, -0.025];
/// Half extents of the table's slab (m).
pub const TABLE_HALF_EXTENTS: [f64; 3] = [0.9, 0.9, 0.025];

/// Integration and contact settings of the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsSettings {
    /// Time step (s); stiff joint motors diverge at 2 ms.
    pub dt: f64,
    /// Solver iterations per step, each a substep of `dt` with the arm's mass matrix rebuilt
    /// (most of a step's cost); 1 suffices when each runs [`Self::pgs_iterations`] >= 2.
    pub solver_iterations: usize,
    /// Contact prediction distance (m); must stay below the clearance of the tightest fit.
    pub prediction_distance: f64,
    /// Natural frequency (Hz) of contacts with fixed bodies.
    pub static_contact_hz: f64,
    /// Damping ratio of contacts with fixed bodies.
    pub static_contact_damping: f64,
    /// Allowed penetration (m) before position correction.
    pub allowed_linear_error: f64,
    /// Whether rapier may reuse the previous step's contact normals (off: stale normals make a
    /// hole act as if lidded).
    pub contact_recycling: bool,
    /// Gauss-Seidel passes over the constraints inside each solver iteration: one substep with
    /// two passes tracks and decides contacts as two substeps with one did (1 x 1 jitters while
    /// holding and jams a peg offset within the clearance), at about 2/3 of the cost.
    pub pgs_iterations: usize,
}

impl Default for PhysicsSettings {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            solver_iterations: 1,
            prediction_distance: 1e-4,
            static_contact_hz: 300.0,
            static_contact_damping: 1.0,
            allowed_linear_error: 1e-4,
            contact_recycling: false,
            pgs_iterations: 2,
        }
    }
}

impl PhysicsSettings {
    fn integration_parameters(&self) -> IntegrationParameters {
        let mut params = IntegrationParameters {
            num_solver_iterations: self.solver_iterations,
            normalized_prediction_distance: self.prediction_distance as Real,
            normalized_allowed_linear_error: self.allowed_linear_error as Real,
            contact_recycling: self.contact_recycling,
            num_internal_pgs_iterations: self.pgs_iterations,
            ..IntegrationParameters::default()
        };
        params.dt = self.dt as Real;
        params.static_contact_softness = SpringCoefficients::new(
            self.static_contact_hz as Real,
            self.static_contact_damping as Real,
        );
        params
    }
}

/// Feedback gains of one joint: the servo's stiffness and damping (N·m/rad, N·m·s/rad) and
/// the integral time of its error integral (s).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoGains {
    /// Stiffness.
    pub kp: f64,
    /// Damping.
    pub kv: f64,
    /// Integral time `T_i` (s): the integral term is `kp / T_i` times the error's integral.
    #[serde(default = "default_integral_time")]
    pub integral_time: f64,
}

/// The integral time of a gains table that gives none (s).
pub const DEFAULT_INTEGRAL_TIME: f64 = 0.1;

fn default_integral_time() -> f64 {
    DEFAULT_INTEGRAL_TIME
}

impl ServoGains {
    /// Stiffness `kp` and damping `kp / 10` with the default integral time.
    pub fn stiffness(kp: f64) -> Self {
        Self {
            kp,
            kv: kp / 10.0,
            integral_time: DEFAULT_INTEGRAL_TIME,
        }
    }

    /// The integral gain `kp / T_i` (N·m/(rad·s)).
    pub fn ki(&self) -> f64 {
        self.kp / self.integral_time
    }
}

/// How joint gains follow from the arm's own inertia when a scenario gives no table: each
/// joint is a second-order loop of natural frequency `natural_frequency_hz` and damping ratio
/// `damping_ratio` on the inertia it moves (the mass matrix's diagonal at home plus the rotor
/// inertia), `kp = I w²` and `kv = 2 zeta I w`, the stiffness capped so that the feedback
/// reaches the joint's effort limit no sooner than at `saturation_angle` of error (`w` lowered
/// to match); the integral time is `integral_periods / w`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainRule {
    /// Natural frequency of each joint's loop (Hz).
    pub natural_frequency_hz: f64,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Joint error (rad) at which the stiffness alone reaches the effort limit, at least.
    pub saturation_angle: f64,
    /// Integral time in units of `1 / w`.
    pub integral_periods: f64,
}

impl Default for GainRule {
    fn default() -> Self {
        Self {
            natural_frequency_hz: 10.0,
            damping_ratio: 1.0,
            saturation_angle: 0.02,
            integral_periods: 4.0,
        }
    }
}

impl GainRule {
    /// The gains of a joint that moves `inertia` (kg·m²) with effort limit `effort` (N·m).
    pub fn gains(&self, inertia: f64, effort: f64) -> ServoGains {
        let wanted = std::f64::consts::TAU * self.natural_frequency_hz;
        let cap = (effort / (self.saturation_angle * inertia)).sqrt();
        let w = wanted.min(cap);
        ServoGains {
            kp: inertia * w * w,
            kv: 2.0 * self.damping_ratio * inertia * w,
            integral_time: self.integral_periods / w,
        }
    }
}

/// How the arm is put into the world.
#[derive(Clone, Debug)]
pub struct ArmSpec {
    /// Per-joint servo gains, indexed like `q`.
    pub gains: Vec<ServoGains>,
    /// Viscous joint damping (N·m·s/rad) added to every joint.
    pub joint_damping: f64,
    /// Rotor inertia (kg·m²) added to every joint; it steadies stiff servos.
    pub armature: f64,
    /// Links that rest on the table (collision group [`groups::BASE`]).
    pub base_links: Vec<String>,
    /// Links of the tool (collision group [`groups::TOOL`]).
    pub tool_links: Vec<String>,
    /// Friction coefficient of every arm and tool collider.
    pub friction: f64,
    /// A comfortable configuration: where episodes start and IK's null space pulls towards.
    pub home: Vec<f64>,
    /// Folders searched for `package://` meshes besides the URDF's ancestors.
    pub package_paths: Vec<PathBuf>,
    /// How mesh collision geometry becomes colliders.
    pub mesh_collision: MeshCollision,
}

/// How a link's collision mesh becomes rapier colliders (primitives stay primitives).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshCollision {
    /// One convex hull per mesh: cheap contacts, concave parts filled in.
    #[default]
    ConvexHull,
    /// A convex decomposition (V-HACD): concave shapes kept, several convex parts per mesh.
    ConvexDecomposition,
}

impl MeshCollision {
    fn converter(self) -> MeshConverter {
        match self {
            MeshCollision::ConvexHull => MeshConverter::ConvexHull,
            MeshCollision::ConvexDecomposition => MeshConverter::ConvexDecomposition,
        }
    }
}

impl ArmSpec {
    /// The Panda-like arm's servo gains (per joint: 4500/450, 4500/450, 3500/350, 3500/350,
    /// then 2000/200), damping 1, armature 0.1, base links `link0`, `link1`, tool `peg`, home
    /// `(0, 0, 0, -pi/2, 0, pi/2, -pi/4)`.
    pub fn panda7() -> Self {
        let gain = ServoGains::stiffness;
        Self {
            gains: vec![
                gain(4500.0),
                gain(4500.0),
                gain(3500.0),
                gain(3500.0),
                gain(2000.0),
                gain(2000.0),
                gain(2000.0),
            ],
            joint_damping: 1.0,
            armature: 0.1,
            base_links: vec!["link0".into(), "link1".into()],
            tool_links: vec!["peg".into()],
            friction: 0.4,
            home: vec![0.0, 0.0, 0.0, -FRAC_PI_2, 0.0, FRAC_PI_2, -FRAC_PI_4],
            package_paths: Vec::new(),
            mesh_collision: MeshCollision::default(),
        }
    }
}

/// The arm inside a [`World`]: its multibody, the links carrying the actuated joints, and the
/// colliders by link name.
#[derive(Clone, Debug)]
pub struct ArmHandles {
    /// Which multibody is the arm.
    pub multibody: MultibodyIndex,
    /// Multibody link id of each actuated joint's child, indexed like `q`.
    pub joint_links: Vec<usize>,
    /// Rigid body of each URDF link (links merged away by the loader are absent).
    pub bodies: HashMap<String, RigidBodyHandle>,
    /// Colliders of each URDF link.
    pub colliders: HashMap<String, Vec<ColliderHandle>>,
    /// Colliders of the tool (those of [`ArmSpec::tool_links`], or the bar a scenario attached).
    pub tool: Vec<ColliderHandle>,
    /// Servo gains, indexed like `q`.
    pub gains: Vec<ServoGains>,
    /// Rotor inertia added to every joint (kg·m²), as [`ArmSpec::armature`].
    pub armature: f64,
    /// Viscous damping of every joint (N·m·s/rad), as [`ArmSpec::joint_damping`].
    pub joint_damping: f64,
}

/// A rapier world with the arm in it.
pub struct World {
    /// rapier's sets and pipelines.
    pub physics: PhysicsWorld,
    /// The arm's handles.
    pub arm: ArmHandles,
    /// The arm's kinematic model (same URDF).
    pub model: ArmModel,
    /// The description the arm was loaded from (meshes resolved, joints off the chain fixed).
    pub description: rapier3d_urdf::urdf_rs::Robot,
    /// The URDF file it was read from.
    pub urdf: std::path::PathBuf,
}

impl World {
    /// Loads the URDF at `urdf` into a new world with `settings`, root fixed at `model.base`,
    /// joints set to `q0`.
    pub fn with_arm(
        urdf: &Path,
        model: ArmModel,
        spec: &ArmSpec,
        settings: &PhysicsSettings,
        q0: &DVector<f64>,
    ) -> Result<Self> {
        let robot = crate::description::read_robot(urdf, &spec.package_paths)?;
        Self::with_robot(robot, urdf, model, spec, settings, q0)
    }

    /// Loads the parsed description `robot` (read from `urdf`, its meshes resolved) into a new
    /// world, as [`Self::with_arm`] does.
    pub fn with_robot(
        robot: rapier3d_urdf::urdf_rs::Robot,
        urdf: &Path,
        model: ArmModel,
        spec: &ArmSpec,
        settings: &PhysicsSettings,
        q0: &DVector<f64>,
    ) -> Result<Self> {
        if spec.gains.len() != model.dof() {
            return Err(SimError::Invalid(format!(
                "{} servo gains given for an arm with {} joints",
                spec.gains.len(),
                model.dof()
            )));
        }
        if q0.len() != model.dof() || !model.within_limits(q0.as_slice(), 1e-9) {
            return Err(SimError::Invalid(format!(
                "initial configuration {q0:?} has the wrong length or lies outside the joint limits"
            )));
        }
        let mut physics = PhysicsWorld {
            gravity: to_glam_vec(&GRAVITY),
            integration_parameters: settings.integration_parameters(),
            ..PhysicsWorld::default()
        };
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            shift: to_glam_pose(&model.base),
            // A sleeping arm ignores new servo targets: it would freeze after any pause.
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(spec.friction as Real),
            mesh_converter: Some(spec.mesh_collision.converter()),
            ..UrdfLoaderOptions::default()
        };
        // resolved mesh filenames are absolute or relative to the working directory
        let loaded = UrdfRobot::from_robot(&robot, options, Path::new("."));
        let link_names: Vec<String> = loaded
            .links
            .iter()
            .map(|l| robot.links[l.urdf_link_index].name.clone())
            .collect();
        let handles = loaded.insert_using_multibody_joints(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let mut bodies = HashMap::new();
        let mut colliders = HashMap::new();
        let mut tool = Vec::new();
        for (name, link) in link_names.iter().zip(&handles.links) {
            bodies.insert(name.clone(), link.body);
            let group = if spec.base_links.contains(name) {
                groups::BASE
            } else if spec.tool_links.contains(name) {
                groups::TOOL
            } else {
                groups::ARM
            };
            let list: Vec<ColliderHandle> = link.colliders.iter().map(|c| c.handle).collect();
            if group == groups::TOOL {
                tool.extend_from_slice(&list);
            }
            for handle in &list {
                if let Some(collider) = physics.colliders.get_mut(*handle) {
                    collider.set_collision_groups(groups::of(group));
                }
            }
            colliders.insert(name.clone(), list);
        }
        let mut joint_links = Vec::with_capacity(model.dof());
        let mut multibody = None;
        for joint in &model.chain {
            if !matches!(joint.kind, crate::arm::JointKind::Revolute { .. }) {
                continue;
            }
            let body = bodies.get(&joint.child).ok_or_else(|| SimError::Urdf {
                path: urdf.to_path_buf(),
                message: format!(
                    "joint `{}`: its child link has no rigid body (give it an <inertial>)",
                    joint.name
                ),
            })?;
            let link_id = physics
                .multibody_joints
                .rigid_body_link(*body)
                .ok_or_else(|| SimError::Urdf {
                    path: urdf.to_path_buf(),
                    message: format!("joint `{}` did not become a multibody joint", joint.name),
                })?;
            multibody = Some(link_id.multibody);
            joint_links.push(link_id.id);
        }
        let multibody = multibody.ok_or_else(|| SimError::Urdf {
            path: urdf.to_path_buf(),
            message: "the chain has no revolute joint".into(),
        })?;
        let arm = ArmHandles {
            multibody,
            joint_links,
            bodies,
            colliders,
            tool,
            gains: spec.gains.clone(),
            armature: spec.armature,
            joint_damping: spec.joint_damping,
        };
        let mut world = Self {
            physics,
            arm,
            model,
            description: robot,
            urdf: urdf.to_path_buf(),
        };
        {
            let mb = world.multibody_mut();
            for d in mb.damping_mut().iter_mut() {
                *d = spec.joint_damping as Real;
            }
            for a in mb.armature_mut().iter_mut() {
                *a = spec.armature as Real;
            }
        }
        world.set_configuration(q0);
        Ok(world)
    }

    fn multibody_mut(&mut self) -> &mut Multibody {
        self.physics
            .multibody_joints
            .get_multibody_mut(self.arm.multibody)
            .expect("the arm's multibody lives as long as the world")
    }

    /// The arm's multibody beside the bodies it moves (rapier's multibody calls need both).
    fn multibody_and_bodies(&mut self) -> (&mut Multibody, &mut RigidBodySet) {
        let physics = &mut self.physics;
        let mb = physics
            .multibody_joints
            .get_multibody_mut(self.arm.multibody)
            .expect("the arm's multibody lives as long as the world");
        (mb, &mut physics.bodies)
    }

    fn multibody(&self) -> &Multibody {
        self.physics
            .multibody_joints
            .get_multibody(self.arm.multibody)
            .expect("the arm's multibody lives as long as the world")
    }

    /// Teleports the arm to `q` at rest and updates every link's pose.
    pub fn set_configuration(&mut self, q: &DVector<f64>) {
        let current = self.configuration();
        let links = self.arm.joint_links.clone();
        let (mb, bodies) = self.multibody_and_bodies();
        for (i, link) in links.iter().enumerate() {
            if let Some(link) = mb.link_mut(*link) {
                link.joint
                    .apply_displacement(&[(q[i] - current[i]) as Real]);
            }
        }
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
    }

    /// Joint angles now (rad), indexed like `q`.
    pub fn configuration(&self) -> DVector<f64> {
        let mb = self.multibody();
        DVector::from_iterator(
            self.arm.joint_links.len(),
            self.arm.joint_links.iter().map(|l| {
                mb.link(*l)
                    .map_or(f64::NAN, |link| link.joint().coords()[3] as f64)
            }),
        )
    }

    /// Sets the joint speeds (rad/s), indexed like `q`.
    pub fn set_joint_velocities(&mut self, qdot: &DVector<f64>) {
        let links = self.arm.joint_links.clone();
        let mb = self.multibody_mut();
        let mut velocities = vec![0.0; mb.ndofs()];
        for (i, link) in links.iter().enumerate() {
            if let Some(link) = mb.link(*link) {
                velocities[link.assembly_id()] = qdot[i] as Real;
            }
        }
        mb.generalized_velocity_mut().copy_from_slice(&velocities);
    }

    /// rapier's inverse joint-space inertia per joint, `diag((M + armature)^-1)` at the current
    /// configuration, indexed like `q`: for checking a model of the arm against the simulator.
    pub fn joint_inverse_inertia(&mut self) -> DVector<f64> {
        let links = self.arm.joint_links.clone();
        let (mb, bodies) = self.multibody_and_bodies();
        let all = mb.dof_inverse_inertia(bodies);
        DVector::from_iterator(
            links.len(),
            links.iter().map(|l| {
                mb.link(*l)
                    .map_or(f64::NAN, |link| all[link.assembly_id()] as f64)
            }),
        )
    }

    /// Joint speeds now (rad/s), indexed like `q`.
    pub fn joint_velocities(&self) -> DVector<f64> {
        let mb = self.multibody();
        DVector::from_iterator(
            self.arm.joint_links.len(),
            self.arm.joint_links.iter().map(|l| {
                mb.link(*l)
                    .map_or(f64::NAN, |link| mb.joint_velocity(link)[0] as f64)
            }),
        )
    }

    /// Sets each joint's servo to `targets` (rad) and `target_velocities` (rad/s), with the
    /// arm's gains and the URDF's effort limits.
    pub fn set_servo_targets(&mut self, targets: &DVector<f64>, target_velocities: &DVector<f64>) {
        let Self {
            physics,
            arm,
            model,
            ..
        } = self;
        let mb = physics
            .multibody_joints
            .get_multibody_mut(arm.multibody)
            .expect("the arm's multibody lives as long as the world");
        for (i, (link, gains)) in arm.joint_links.iter().zip(&arm.gains).enumerate() {
            if let Some(link) = mb.link_mut(*link) {
                let data = &mut link.joint.data;
                data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                data.set_motor(
                    JointAxis::AngX,
                    targets[i] as Real,
                    target_velocities[i] as Real,
                    gains.kp as Real,
                    gains.kv as Real,
                );
                data.set_motor_max_force(JointAxis::AngX, model.limits[i].effort as Real);
            }
        }
    }

    /// What each link looks like (its URDF visuals, meshes read), by link name: for drawing.
    pub fn link_visuals(
        &self,
    ) -> Result<std::collections::BTreeMap<String, Vec<crate::visual::Visual>>> {
        crate::visual::link_visuals(&self.description, &self.urdf)
    }

    /// World pose of a URDF link's frame as rapier has it.
    pub fn link_pose(&self, link: &str) -> Option<Isometry3<f64>> {
        let body = self.arm.bodies.get(link)?;
        Some(crate::convert::from_glam_pose(
            self.physics.bodies.get(*body)?.position(),
        ))
    }

    /// Advances one step. Returns an error if the step panicked inside rapier or left a
    /// non-finite or runaway body state (the outcome `unstable`).
    pub fn step(&mut self) -> std::result::Result<(), UnstableStep> {
        let physics = &mut self.physics;
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| physics.step())).map_err(
            |payload| {
                let message = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "rapier panicked".into());
                UnstableStep(message)
            },
        )?;
        for (_, body) in self.physics.bodies.iter() {
            let v = body.linvel();
            if !v.is_finite() || v.length() > 20.0 {
                return Err(UnstableStep(format!(
                    "a body's speed is {} m/s",
                    v.length()
                )));
            }
        }
        Ok(())
    }

    /// Adds a fixed cuboid (half extents in m) at `pose`, in collision group `group`.
    pub fn add_fixed_cuboid(
        &mut self,
        pose: &Isometry3<f64>,
        half_extents: [f64; 3],
        group: Group,
        friction: f64,
    ) -> ColliderHandle {
        let collider = ColliderBuilder::cuboid(
            half_extents[0] as Real,
            half_extents[1] as Real,
            half_extents[2] as Real,
        )
        .position(to_glam_pose(pose))
        .friction(friction as Real)
        .collision_groups(groups::of(group))
        .build();
        self.physics.colliders.insert(collider)
    }

    /// Adds the table (top face at z = 0) with `friction`.
    pub fn add_table(&mut self, friction: f64) -> ColliderHandle {
        let [x, y, z] = TABLE_CENTRE;
        self.add_fixed_cuboid(
            &Isometry3::translation(x, y, z),
            TABLE_HALF_EXTENTS,
            groups::TABLE,
            friction,
        )
    }

    /// Contact points (m) and the total normal force (N) this step between any of `these`
    /// colliders and any of `those`.
    pub fn contacts_between(
        &self,
        these: &[ColliderHandle],
        those: &[ColliderHandle],
    ) -> (Vec<nalgebra::Point3<f64>>, f64) {
        let mut points = Vec::new();
        let mut force = 0.0;
        let dt = self.dt();
        let physics = &self.physics;
        for handle in these {
            for pair in physics.narrow_phase.contact_pairs_with(*handle) {
                let other = if pair.collider1 == *handle {
                    pair.collider2
                } else {
                    pair.collider1
                };
                if !those.contains(&other) || !pair.has_any_active_contact() {
                    continue;
                }
                force += pair.total_impulse_magnitude() as f64 / dt;
                for manifold in pair.manifolds() {
                    for contact in &manifold.data.solver_contacts {
                        let (a, b) = manifold
                            .data
                            .solver_contact_world_points(contact, &physics.bodies);
                        points.push(crate::convert::from_glam_point((a + b) * 0.5));
                    }
                }
            }
        }
        (points, force)
    }

    /// Simulated time per step (s).
    pub fn dt(&self) -> f64 {
        self.physics.integration_parameters.dt as f64
    }
}

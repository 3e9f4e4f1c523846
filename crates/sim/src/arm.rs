//! [`ArmModel`]: the serial chain of a URDF robot in our own maths (nalgebra, f64): forward
//! kinematics, the geometric Jacobian of a point, and the rigid-body dynamics of the chain
//! (recursive Newton-Euler inverse dynamics, the joint-space mass matrix, the gravity torques).
//!
//! rapier simulates the arm; this model is what the controller reasons with. Keeping it separate
//! lets tests compare rapier's link poses with an independent computation.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6xX, Point3, Translation3, Unit, UnitQuaternion,
    Vector3,
};
use rapier3d_urdf::urdf_rs;

use crate::error::{Result, SimError};

/// Standard gravity along world -Z (m/s²).
pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// What a joint of the chain does.
#[derive(Clone, Debug, PartialEq)]
pub enum JointKind {
    /// Rigidly attached child link.
    Fixed,
    /// Revolute about `axis` (child frame), with the index of its coordinate in `q`.
    Revolute {
        /// Index of this joint's angle in the configuration vector.
        index: usize,
        /// Rotation axis in the child frame (unit).
        axis: Unit<Vector3<f64>>,
    },
}

/// One URDF joint on the path from the root link to the tip link.
#[derive(Clone, Debug)]
pub struct ChainJoint {
    /// The URDF joint's name.
    pub name: String,
    /// The child link's name.
    pub child: String,
    /// Pose of the joint frame in the parent link frame (URDF `<origin>`).
    pub origin: Isometry3<f64>,
    /// Fixed or revolute.
    pub kind: JointKind,
}

/// Limits of one actuated joint, from the URDF `<limit>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad).
    pub lower: f64,
    /// Upper position limit (rad).
    pub upper: f64,
    /// Maximum torque (N·m).
    pub effort: f64,
    /// Maximum speed (rad/s).
    pub velocity: f64,
}

/// Mass, centre of mass and rotational inertia of one link, attached to a frame of the chain.
#[derive(Clone, Debug)]
pub struct LinkMass {
    /// The link's name.
    pub link: String,
    /// Index of the frame it is rigid with: 0 = root link, k = child of chain joint k - 1.
    pub frame: usize,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in that frame (m).
    pub com: Point3<f64>,
    /// Inertia tensor about the centre of mass, in that frame's axes (kg·m²).
    pub inertia: Matrix3<f64>,
}

/// A serial arm read from URDF: the chain from `root` to `tip`, actuated-joint limits and masses.
#[derive(Clone, Debug)]
pub struct ArmModel {
    /// Where the URDF came from (for messages).
    pub source: PathBuf,
    /// The root link's name.
    pub root: String,
    /// The tip link's name (the tool frame the controller moves).
    pub tip: String,
    /// Pose of the root link in the world.
    pub base: Isometry3<f64>,
    /// Joints from root to tip, in order.
    pub chain: Vec<ChainJoint>,
    /// Limits of the actuated joints, indexed like `q`.
    pub limits: Vec<JointLimits>,
    /// Names of the actuated joints, indexed like `q`.
    pub joint_names: Vec<String>,
    /// Every link with a positive mass that the chain carries: the chain's own links and
    /// every link fixed to one of them (a hand, fingers held still, a flange).
    pub masses: Vec<LinkMass>,
}

/// Poses of the chain's frames in the world: `frames[0]` the root, `frames[k]` the child of
/// chain joint `k - 1`; the last is the tip.
#[derive(Clone, Debug)]
pub struct ChainPoses {
    /// One pose per frame.
    pub frames: Vec<Isometry3<f64>>,
}

impl ChainPoses {
    /// Pose of the tip link.
    pub fn tip(&self) -> &Isometry3<f64> {
        self.frames
            .last()
            .expect("a chain has at least its root frame")
    }
}

impl ArmModel {
    /// Reads `path` and builds the chain from `root` to `tip`; `base` places the root in the world.
    pub fn from_urdf_file(
        path: &Path,
        root: &str,
        tip: &str,
        base: Isometry3<f64>,
    ) -> Result<Self> {
        let robot = crate::description::parse_robot(path)?;
        Self::from_robot(&robot, path, root, tip, base)
    }

    /// Builds the chain from an already parsed URDF `robot` (`source` names it in errors).
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        source: &Path,
        root: &str,
        tip: &str,
        base: Isometry3<f64>,
    ) -> Result<Self> {
        let urdf_err = |message: String| SimError::Urdf {
            path: source.to_path_buf(),
            message,
        };
        let find_link = |name: &str| robot.links.iter().find(|l| l.name == name);
        if find_link(root).is_none() {
            return Err(urdf_err(format!(
                "no link named `{root}` (the chain's root)"
            )));
        }
        if find_link(tip).is_none() {
            return Err(urdf_err(format!("no link named `{tip}` (the chain's tip)")));
        }
        // A URDF describes a tree: every joint joins links that exist, and no link has two
        // parents (a closed loop, which a serial chain's solver cannot represent).
        let mut parent_of: HashMap<&str, &str> = HashMap::new();
        for joint in &robot.joints {
            for end in [&joint.parent.link, &joint.child.link] {
                if find_link(end).is_none() {
                    return Err(urdf_err(format!(
                        "joint `{}` names the link `{end}`, which the file does not define",
                        joint.name
                    )));
                }
            }
            if let Some(first) = parent_of.insert(&joint.child.link, &joint.name) {
                return Err(urdf_err(format!(
                    "link `{}` is the child of both joint `{first}` and joint `{}`: a closed \
                     loop; URDF arms must be trees (remove the loop-closing joint)",
                    joint.child.link, joint.name
                )));
            }
        }
        // Walk from the tip up to the root through each link's parent joint.
        let mut path_joints = Vec::new();
        let mut link = tip.to_string();
        while link != root {
            let joint = robot
                .joints
                .iter()
                .find(|j| j.child.link == link)
                .ok_or_else(|| {
                    urdf_err(format!(
                        "link `{link}` has no parent joint on the way to `{root}`"
                    ))
                })?;
            path_joints.push(joint);
            link = joint.parent.link.clone();
            if path_joints.len() > robot.joints.len() {
                return Err(urdf_err(format!(
                    "the joints form a loop through joint `{}` (link `{link}`): URDF arms \
                     must be trees",
                    joint.name
                )));
            }
        }
        path_joints.reverse();

        let mut chain = Vec::new();
        let mut limits = Vec::new();
        let mut joint_names = Vec::new();
        for joint in path_joints {
            let field = |what: &str| format!("joint `{}`: {what}", joint.name);
            let origin = pose_from_urdf(&joint.origin)
                .ok_or_else(|| urdf_err(field("origin is not finite")))?;
            let kind = match joint.joint_type {
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let a = joint.axis.xyz.0;
                    let axis = Vector3::new(a[0], a[1], a[2]);
                    if !axis.iter().all(|v| v.is_finite()) || axis.norm() < 1e-9 {
                        return Err(urdf_err(field("axis must be a finite non-zero vector")));
                    }
                    let l = &joint.limit;
                    let (lower, upper) = if joint.joint_type == urdf_rs::JointType::Continuous {
                        (-CONTINUOUS_TRAVEL, CONTINUOUS_TRAVEL)
                    } else if l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper {
                        (l.lower, l.upper)
                    } else {
                        return Err(urdf_err(field("limit lower must be below upper")));
                    };
                    if !(l.effort.is_finite() && l.effort > 0.0) {
                        return Err(urdf_err(field(&format!(
                            "<limit effort> must be a positive torque (N·m), got {}",
                            l.effort
                        ))));
                    }
                    if !(l.velocity.is_finite() && l.velocity > 0.0) {
                        return Err(urdf_err(field(&format!(
                            "<limit velocity> must be a positive speed (rad/s), got {}; the \
                             planned joint path is held to it",
                            l.velocity
                        ))));
                    }
                    limits.push(JointLimits {
                        lower,
                        upper,
                        effort: l.effort,
                        velocity: l.velocity,
                    });
                    joint_names.push(joint.name.clone());
                    JointKind::Revolute {
                        index: limits.len() - 1,
                        axis: Unit::new_normalize(axis),
                    }
                }
                ref other => {
                    return Err(urdf_err(field(&format!(
                        "type `{}` is not supported on the arm's chain (fixed, revolute or \
                         continuous only)",
                        crate::description::joint_type_name(other)
                    ))));
                }
            };
            chain.push(ChainJoint {
                name: joint.name.clone(),
                child: joint.child.link.clone(),
                origin,
                kind,
            });
        }

        // every link hangs rigidly off the chain frame nearest up its tree: joints off the
        // chain are held at zero (as the simulator holds them), so each is its origin alone
        let frame_of_link: HashMap<&str, usize> = std::iter::once(root)
            .chain(chain.iter().map(|j| j.child.as_str()))
            .enumerate()
            .map(|(frame, name)| (name, frame))
            .collect();
        let mut masses = Vec::new();
        for link in &robot.links {
            let name = link.name.as_str();
            let mass = link.inertial.mass.value;
            if !mass.is_finite() || mass < 0.0 {
                return Err(urdf_err(format!(
                    "link `{name}`: inertial mass must be finite and >= 0, got {mass}"
                )));
            }
            let inertia = inertia_tensor(&link.inertial.inertia)
                .map_err(|what| urdf_err(format!("link `{name}`: {what}")))?;
            let moved_by = chain
                .iter()
                .find(|j| j.child == name && matches!(j.kind, JointKind::Revolute { .. }));
            // a body moved by a joint needs mass: a massless link makes the joint's dynamics
            // singular (rapier drops it, or the servos drive nothing)
            if let Some(joint) = moved_by
                && mass <= 0.0
            {
                return Err(urdf_err(format!(
                    "link `{name}` (moved by joint `{}`) has no mass: give it an <inertial> \
                     with a positive <mass>",
                    joint.name
                )));
            }
            if mass <= 0.0 {
                continue;
            }
            check_inertia(&inertia).map_err(|what| {
                urdf_err(format!(
                    "link `{name}`: inertia {what}; a rigid body's principal moments are \
                     positive and each at most the sum of the other two"
                ))
            })?;
            let Some((frame, link_in_frame)) = attachment(robot, name, &frame_of_link) else {
                continue; // on another tree than the arm's, or above its root
            };
            let origin = pose_from_urdf(&link.inertial.origin)
                .ok_or_else(|| urdf_err(format!("link `{name}`: inertial origin is not finite")))?;
            let com_pose = link_in_frame * origin;
            let rotation = com_pose.rotation.to_rotation_matrix();
            masses.push(LinkMass {
                link: name.to_string(),
                frame,
                mass,
                com: Point3::from(com_pose.translation.vector),
                inertia: rotation.matrix() * inertia * rotation.matrix().transpose(),
            });
        }
        Ok(Self {
            source: source.to_path_buf(),
            root: root.to_string(),
            tip: tip.to_string(),
            base,
            chain,
            limits,
            joint_names,
            masses,
        })
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.limits.len()
    }

    /// Poses of every frame of the chain at configuration `q` (length [`Self::dof`]).
    pub fn poses(&self, q: &[f64]) -> ChainPoses {
        let mut frames = Vec::with_capacity(self.chain.len() + 1);
        let mut pose = self.base;
        frames.push(pose);
        for joint in &self.chain {
            pose *= joint.origin;
            if let JointKind::Revolute { index, axis } = &joint.kind {
                pose *= UnitQuaternion::from_axis_angle(axis, q[*index]);
            }
            frames.push(pose);
        }
        ChainPoses { frames }
    }

    /// Pose of the tip at `q`.
    pub fn tip_pose(&self, q: &[f64]) -> Isometry3<f64> {
        *self.poses(q).tip()
    }

    /// Geometric Jacobian (6 x dof: linear rows, then angular) of the world point `point`, rigid
    /// with frame `frame`, at the poses `poses`.
    pub fn point_jacobian(
        &self,
        poses: &ChainPoses,
        frame: usize,
        point: &Point3<f64>,
    ) -> Matrix6xX<f64> {
        let mut jacobian = Matrix6xX::zeros(self.dof());
        for (k, joint) in self.chain.iter().enumerate().take(frame) {
            if let JointKind::Revolute { index, axis } = &joint.kind {
                let child = &poses.frames[k + 1];
                let z = child.rotation * axis.into_inner();
                let r = point - Point3::from(child.translation.vector);
                let linear = z.cross(&r);
                jacobian
                    .fixed_view_mut::<3, 1>(0, *index)
                    .copy_from(&linear);
                jacobian.fixed_view_mut::<3, 1>(3, *index).copy_from(&z);
            }
        }
        jacobian
    }

    /// Jacobian of the tip frame's origin and orientation at `q`.
    pub fn tip_jacobian(&self, q: &[f64]) -> (Isometry3<f64>, Matrix6xX<f64>) {
        let poses = self.poses(q);
        let tip = *poses.tip();
        let point = Point3::from(tip.translation.vector);
        (tip, self.point_jacobian(&poses, self.chain.len(), &point))
    }

    /// Joint torques that hold the arm still against `gravity` at `q` (what the motors must add).
    pub fn gravity_torques(&self, q: &[f64], gravity: &Vector3<f64>) -> DVector<f64> {
        let zeros = vec![0.0; self.dof()];
        self.inverse_dynamics(q, &zeros, &zeros, gravity)
    }

    /// Joint torques that move the chain through `q`, `qdot`, `qddot` under `gravity`:
    /// `M(q) qddot + C(q, qdot) qdot + g(q)`, by the recursive Newton-Euler algorithm in world
    /// coordinates (joint friction and rotor inertia are not the description's, so not here).
    pub fn inverse_dynamics(
        &self,
        q: &[f64],
        qdot: &[f64],
        qddot: &[f64],
        gravity: &Vector3<f64>,
    ) -> DVector<f64> {
        let poses = self.poses(q);
        let frames = poses.frames.len();
        // outward: each frame's angular velocity and acceleration, and its origin's linear
        // acceleration, the root accelerating against gravity (so gravity needs no force term)
        let mut omega = vec![Vector3::zeros(); frames];
        let mut alpha = vec![Vector3::zeros(); frames];
        let mut accel = vec![-gravity; frames];
        for (k, joint) in self.chain.iter().enumerate() {
            let lever = poses.frames[k + 1].translation.vector - poses.frames[k].translation.vector;
            let (w, a) = (omega[k], alpha[k]);
            accel[k + 1] = accel[k] + a.cross(&lever) + w.cross(&w.cross(&lever));
            omega[k + 1] = w;
            alpha[k + 1] = a;
            if let JointKind::Revolute { index, axis } = &joint.kind {
                let z = poses.frames[k + 1].rotation * axis.into_inner();
                omega[k + 1] += z * qdot[*index];
                alpha[k + 1] += z * qddot[*index] + w.cross(&(z * qdot[*index]));
            }
        }
        // each frame's own load: force and moment about its origin that its links need
        let mut force = vec![Vector3::zeros(); frames];
        let mut moment = vec![Vector3::zeros(); frames];
        for link in &self.masses {
            let pose = &poses.frames[link.frame];
            let (w, a) = (omega[link.frame], alpha[link.frame]);
            let r = pose.rotation * link.com.coords;
            let com_accel = accel[link.frame] + a.cross(&r) + w.cross(&w.cross(&r));
            let rotation = pose.rotation.to_rotation_matrix();
            let inertia = rotation.matrix() * link.inertia * rotation.matrix().transpose();
            let f = com_accel * link.mass;
            force[link.frame] += f;
            moment[link.frame] += inertia * a + w.cross(&(inertia * w)) + r.cross(&f);
        }
        // inward: what each frame's parent joint transmits, projected on revolute axes
        let mut torques = DVector::zeros(self.dof());
        for k in (0..self.chain.len()).rev() {
            let child = k + 1;
            let lever = poses.frames[child].translation.vector - poses.frames[k].translation.vector;
            if let JointKind::Revolute { index, axis } = &self.chain[k].kind {
                let z = poses.frames[child].rotation * axis.into_inner();
                torques[*index] = z.dot(&moment[child]);
            }
            let (f, n) = (force[child], moment[child]);
            force[k] += f;
            moment[k] += n + lever.cross(&f);
        }
        torques
    }

    /// The joint-space mass matrix `M(q)` (dof x dof, symmetric positive definite).
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.dof();
        let zeros = vec![0.0; n];
        let mut matrix = DMatrix::zeros(n, n);
        let mut unit = vec![0.0; n];
        for i in 0..n {
            unit[i] = 1.0;
            let column = self.inverse_dynamics(q, &zeros, &unit, &Vector3::zeros());
            matrix.set_column(i, &column);
            unit[i] = 0.0;
        }
        // symmetric by construction; rounding is averaged out
        (&matrix + matrix.transpose()) * 0.5
    }

    /// Pose of the tip in the frame of `link`, when only fixed joints lie between them (the tool
    /// offset of a link that a simulator merged away), or `None`.
    pub fn tip_in_link(&self, link: &str) -> Option<Isometry3<f64>> {
        let start = if link == self.root {
            0
        } else {
            self.chain.iter().position(|j| j.child == link)? + 1
        };
        let mut offset = Isometry3::identity();
        for joint in &self.chain[start..] {
            if joint.kind != JointKind::Fixed {
                return None;
            }
            offset *= joint.origin;
        }
        Some(offset)
    }

    /// Extends the chain past its tip by a rigid frame `tip` at `pose` in the old tip's frame,
    /// which becomes the tip, with `mass` attached (a tool the description lacks).
    pub fn attach(&mut self, tip: &str, pose: Isometry3<f64>, mass: LinkMass) {
        self.chain.push(ChainJoint {
            name: format!("{}_{tip}", self.tip),
            child: tip.to_string(),
            origin: pose,
            kind: JointKind::Fixed,
        });
        self.tip = tip.to_string();
        self.masses.push(mass);
    }

    /// Clamps `q` into the joint limits, `margin` radians inside each.
    pub fn clamp(&self, q: &mut [f64], margin: f64) {
        for (value, limit) in q.iter_mut().zip(&self.limits) {
            *value = value.clamp(limit.lower + margin, limit.upper - margin);
        }
    }

    /// Whether `q` lies within the joint limits (inclusive, with tolerance `tol`).
    pub fn within_limits(&self, q: &[f64], tol: f64) -> bool {
        q.iter()
            .zip(&self.limits)
            .all(|(v, l)| *v >= l.lower - tol && *v <= l.upper + tol)
    }
}

/// The range (rad, either side of zero) the model gives a continuous joint: two turns of travel,
/// so that a path may cross ±π from any start within a turn; rapier leaves the joint unlimited.
pub const CONTINUOUS_TRAVEL: f64 = std::f64::consts::TAU;

/// A URDF `<origin xyz rpy>` as an isometry (roll about X, then pitch about Y, then yaw about Z,
/// in fixed axes), or `None` when not finite.
pub fn pose_from_urdf(pose: &urdf_rs::Pose) -> Option<Isometry3<f64>> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    if ![x, y, z, roll, pitch, yaw].iter().all(|v| v.is_finite()) {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    ))
}

/// A URDF `<inertia>` as a symmetric matrix, or why it is not finite.
fn inertia_tensor(i: &urdf_rs::Inertia) -> std::result::Result<Matrix3<f64>, String> {
    let values = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    if !values.iter().all(|v| v.is_finite()) {
        return Err(format!("inertia must be finite, got {values:?}"));
    }
    Ok(Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    ))
}

/// Whether `inertia` is a rigid body's: positive definite, its principal moments obeying the
/// triangle inequality (within a relative 1e-4 for rounded values); else what is wrong.
fn check_inertia(inertia: &Matrix3<f64>) -> std::result::Result<(), String> {
    let moments = inertia.symmetric_eigenvalues();
    let largest = moments.amax();
    if moments.min() <= 0.0 || largest == 0.0 {
        return Err(format!(
            "is not positive definite (principal moments {:.3e}, {:.3e}, {:.3e} kg·m²)",
            moments[0], moments[1], moments[2]
        ));
    }
    let sum = moments.sum();
    let tolerance = 1e-4 * largest;
    if let Some(k) = (0..3).find(|&k| moments[k] > sum - moments[k] + tolerance) {
        return Err(format!(
            "violates the triangle inequality: principal moment {:.3e} exceeds the sum {:.3e} \
             of the other two",
            moments[k],
            sum - moments[k]
        ));
    }
    Ok(())
}

/// The chain frame `link` hangs off (walking up its parent joints, each at its zero position)
/// and the link's pose in that frame; `None` when the walk never meets the chain.
fn attachment(
    robot: &urdf_rs::Robot,
    link: &str,
    frame_of_link: &HashMap<&str, usize>,
) -> Option<(usize, Isometry3<f64>)> {
    let mut pose = Isometry3::identity();
    let mut name = link;
    for _ in 0..=robot.joints.len() {
        if let Some(frame) = frame_of_link.get(name) {
            return Some((*frame, pose));
        }
        let joint = robot.joints.iter().find(|j| j.child.link == name)?;
        pose = pose_from_urdf(&joint.origin)? * pose;
        name = joint.parent.link.as_str();
    }
    None
}

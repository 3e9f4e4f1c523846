//! Joint-space tracking of a tip path. Before an episode runs, IK turns the tip path into a
//! planned joint path (one solve per control tick, warm-started), whose velocities and
//! accelerations come from central differences over a few ticks. Each tick then commands, per
//! joint `i`,
//!
//! `tau_i = tau_ff,i + kp_i (q_d - q) + kv_i (qdot_d - qdot) + (kp_i / T_i) ∫ (q_d - q) dt`
//!
//! where `tau_ff = M(q_d) qddot_d + C(q_d, qdot_d) qdot_d + g(q_d)` is the inverse dynamics of
//! the description's own rigid-body model along the plan (plus the rotor inertia and joint
//! damping the arm is simulated with) and the integral removes what that model does not know
//! (payload, link masses). The PD part runs inside rapier as an implicit joint motor (stable
//! at stiff gains), its target offset by `(tau_ff + tau_i) / kp`; rapier clamps the total at
//! the description's effort limit. The integral is clamped to [`INTEGRAL_SHARE`] of the effort
//! (anti-windup) and bled off with time constant [`INTEGRAL_BLEED`] during a protective stop,
//! so that pressing into an obstacle does not store a push released when contact ends.

use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::arm::{ArmModel, GRAVITY};
use crate::error::{Result, SimError};
use crate::ik::{self, IkOptions};
use crate::perturbation::ControlFaults;
use crate::world::World;

/// A tip path: positions (and velocities) over time, with a fixed tool orientation or one per
/// sample (slerp between samples).
#[derive(Clone, Debug)]
pub struct TipPath {
    times: Vec<f64>,
    positions: Vec<Point3<f64>>,
    velocities: Vec<Vector3<f64>>,
    /// Orientation held along the path, or the first of `orientations`.
    pub orientation: UnitQuaternion<f64>,
    /// The orientation at every sample (a pose path), if it turns.
    orientations: Option<Vec<UnitQuaternion<f64>>>,
}

impl TipPath {
    /// A path from a 3-D trajectory (world frame, metres) holding `orientation`.
    pub fn new(
        trajectory: &lfd_core::Trajectory,
        orientation: UnitQuaternion<f64>,
    ) -> Result<Self> {
        if trajectory.dim() != 3 {
            return Err(SimError::Invalid(format!(
                "a tip path needs a 3-D trajectory, got {} dimensions",
                trajectory.dim()
            )));
        }
        let p = trajectory.positions();
        let v = trajectory.velocities();
        let n = trajectory.len();
        Ok(Self {
            times: trajectory.times().to_vec(),
            positions: (0..n)
                .map(|i| Point3::new(p[(0, i)], p[(1, i)], p[(2, i)]))
                .collect(),
            velocities: (0..n)
                .map(|i| Vector3::new(v[(0, i)], v[(1, i)], v[(2, i)]))
                .collect(),
            orientation,
            orientations: None,
        })
    }

    /// A path from a pose trajectory (world frame, metres): the tool turns as it says.
    pub fn from_poses(poses: &lfd_core::pose::PoseTrajectory) -> Result<Self> {
        let orientations = poses.orientations().to_vec();
        let mut path = Self::new(poses.position(), orientations[0])?;
        path.orientations = Some(orientations);
        Ok(path)
    }

    /// Tool orientation at time `t` (slerp between samples; held outside the path's times).
    pub fn orientation_at(&self, t: f64) -> UnitQuaternion<f64> {
        let Some(q) = &self.orientations else {
            return self.orientation;
        };
        let n = self.times.len();
        if n == 1 || t <= self.times[0] {
            return q[0];
        }
        if t >= self.times[n - 1] {
            return q[n - 1];
        }
        let k = self.times.partition_point(|&s| s <= t).clamp(1, n - 1) - 1;
        let s = (t - self.times[k]) / (self.times[k + 1] - self.times[k]);
        q[k].slerp(&q[k + 1], s)
    }

    /// Time of the first point.
    pub fn start_time(&self) -> f64 {
        self.times[0]
    }

    /// Time of the last point.
    pub fn end_time(&self) -> f64 {
        *self.times.last().expect("a trajectory has a point")
    }

    /// Tip position at time `t` (cubic Hermite between samples; held outside the path's times).
    pub fn position(&self, t: f64) -> Point3<f64> {
        let n = self.times.len();
        if n == 1 || t <= self.times[0] {
            return self.positions[0];
        }
        if t >= self.times[n - 1] {
            return self.positions[n - 1];
        }
        let k = self.times.partition_point(|&s| s <= t).clamp(1, n - 1) - 1;
        let h = self.times[k + 1] - self.times[k];
        let s = (t - self.times[k]) / h;
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        let p = self.positions[k].coords * h00
            + self.velocities[k] * (h10 * h)
            + self.positions[k + 1].coords * h01
            + self.velocities[k + 1] * (h11 * h);
        Point3::from(p)
    }

    /// The same path run `factor` times slower from the same start time.
    pub fn slowed(&self, factor: f64) -> Self {
        let t0 = self.start_time();
        Self {
            times: self.times.iter().map(|t| t0 + (t - t0) * factor).collect(),
            positions: self.positions.clone(),
            velocities: self.velocities.iter().map(|v| v / factor).collect(),
            orientation: self.orientation,
            orientations: self.orientations.clone(),
        }
    }

    /// Tip pose at time `t`.
    pub fn pose(&self, t: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.position(t).coords),
            self.orientation_at(t),
        )
    }
}

/// Why an episode stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum Abort {
    /// IK could not reach the target at time `time` (error in metres), or the joint path is
    /// faster than the arm ([`Abort::TooFast`]).
    Unreachable {
        /// Simulated time (s).
        time: f64,
        /// Remaining IK position error (m).
        position_error: f64,
    },
    /// The planned joint path needs a joint faster than its velocity limit, even slowed down
    /// [`MAX_SLOWDOWN`] times.
    TooFast {
        /// Simulated time (s).
        time: f64,
        /// The joint's name.
        joint: String,
        /// The speed the plan needs (rad/s).
        speed: f64,
        /// The description's velocity limit (rad/s).
        limit: f64,
    },
    /// The simulation blew up.
    Unstable {
        /// Simulated time (s).
        time: f64,
        /// What was seen.
        message: String,
    },
}

impl Abort {
    /// Whether the simulation blew up (rather than IK failing).
    pub fn is_unstable(&self) -> bool {
        matches!(self, Abort::Unstable { .. })
    }

    /// What an episode this ended reports, whatever the task: its class (`unstable` for a
    /// blow-up, otherwise `unreachable`), no tracking measure, and the reason.
    pub fn verdict<C>(&self, unstable: C, unreachable: C) -> (C, TrackingReport, Option<String>) {
        let class = if self.is_unstable() {
            unstable
        } else {
            unreachable
        };
        let untracked = TrackingReport {
            rms_error: f64::NAN,
            ..TrackingReport::default()
        };
        (class, untracked, Some(self.to_string()))
    }
}

impl std::fmt::Display for Abort {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Abort::Unreachable {
                time,
                position_error,
            } => write!(
                f,
                "IK misses the target by {:.1} mm at t = {time:.3} s",
                position_error * 1e3
            ),
            Abort::TooFast {
                time,
                joint,
                speed,
                limit,
            } => write!(
                f,
                "joint `{joint}` would turn at {speed:.2} rad/s at t = {time:.3} s, {:.1} times \
                 its velocity limit of {limit} rad/s (URDF <limit velocity>): slowing the path \
                 down more than {MAX_SLOWDOWN} times is refused (an abrupt path?)",
                speed / limit
            ),
            Abort::Unstable { time, message } => write!(f, "at t = {time:.3} s: {message}"),
        }
    }
}

/// Share of a joint's effort limit the integral term may hold (anti-windup).
pub const INTEGRAL_SHARE: f64 = 0.25;

/// Time constant (s) with which a protective stop bleeds the integral term off.
pub const INTEGRAL_BLEED: f64 = 0.05;

/// Solves at most that [`Tracker::place`] repeats to let the null-space pull settle.
const NULL_SPACE_SETTLE: usize = 100;

/// Half-width (ticks) of the central differences that give the plan's velocities and
/// accelerations: wide enough that IK's sub-micrometre residuals do not become accelerations.
const DIFFERENCE_TICKS: usize = 4;

/// Tracking error over the ticks of one phase of a path.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhaseTracking {
    /// The phase's name (`transfer`, `hover`, `descent` …).
    pub phase: String,
    /// Root-mean-square tip error over its ticks (m).
    pub rms_error: f64,
    /// Ticks counted.
    pub ticks: usize,
}

impl PhaseTracking {
    /// The RMS error (m) of the phase named `phase` in `phases`, if the path entered it.
    pub fn rms_of(phases: &[PhaseTracking], phase: &str) -> Option<f64> {
        phases
            .iter()
            .find(|p| p.phase == phase)
            .map(|p| p.rms_error)
    }
}

/// Tracking statistics of one episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackingReport {
    /// Root-mean-square distance between the tip's target and its simulated position (m), over
    /// the ticks while the path runs (until a protective stop).
    pub rms_error: f64,
    /// Largest such distance (m).
    pub max_error: f64,
    /// Ticks simulated.
    pub ticks: usize,
    /// The same RMS per phase of the path, in the order the task names them (phases the path
    /// never entered left out).
    pub phases: Vec<PhaseTracking>,
}

/// The joint path IK plans for a tip path: a configuration per control tick, with velocities
/// and accelerations.
#[derive(Clone, Debug)]
pub struct JointPlan {
    /// Configuration at tick `k` (the path's start time plus `k` ticks), `k = 0` the placement.
    pub positions: Vec<DVector<f64>>,
    dt: f64,
}

impl JointPlan {
    /// Configuration, velocity and acceleration at tick `k` (held at the last tick beyond it).
    pub fn state(&self, k: usize) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
        let last = self.positions.len() - 1;
        let at = |i: isize| &self.positions[i.clamp(0, last as isize) as usize];
        let k = k.min(last) as isize;
        let h = DIFFERENCE_TICKS as isize;
        let span = h as f64 * self.dt;
        let (before, here, after) = (at(k - h), at(k), at(k + h));
        let velocity = (after - before) / (2.0 * span);
        let acceleration = (after - here * 2.0 + before) / (span * span);
        (here.clone(), velocity, acceleration)
    }

    /// Where a joint's planned speed comes closest to (or goes farthest past) its velocity
    /// limit.
    pub fn fastest(&self, model: &ArmModel) -> Fastest {
        let mut fastest = Fastest::default();
        for k in 0..self.positions.len() {
            let (_, velocity, _) = self.state(k);
            for (j, (v, limit)) in velocity.iter().zip(&model.limits).enumerate() {
                let ratio = v.abs() / limit.velocity;
                if ratio > fastest.ratio {
                    fastest = Fastest {
                        ratio,
                        tick: k,
                        joint: j,
                        speed: v.abs(),
                    };
                }
            }
        }
        fastest
    }
}

/// The fastest joint of a [`JointPlan`] against its velocity limit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Fastest {
    /// Its speed over its limit.
    pub ratio: f64,
    /// The tick.
    pub tick: usize,
    /// The joint's index in `q`.
    pub joint: usize,
    /// Its speed (rad/s).
    pub speed: f64,
}

/// A tip path with the joint path IK planned for it, slowed down where the arm's velocity
/// limits asked for it.
#[derive(Clone, Debug)]
pub struct PlannedPath {
    /// The tip path the arm follows (the given one, or it slowed down).
    pub path: TipPath,
    /// The joint path, a configuration per control tick.
    pub joints: JointPlan,
    /// How many times slower than asked the path runs (1: as asked).
    pub slowdown: f64,
}

/// The slowdown of a path that ran as planned (serde's default for older records).
pub fn as_planned() -> f64 {
    1.0
}

/// Share of each joint's velocity limit a planned path may use.
pub const SPEED_SHARE: f64 = 0.9;

/// The most a path is slowed down to keep within the velocity limits; a path needing more is
/// refused ([`Abort::TooFast`]).
pub const MAX_SLOWDOWN: f64 = 4.0;

/// Drives the arm's tip along a [`TipPath`].
pub struct Tracker {
    /// IK settings used every tick.
    pub ik: IkOptions,
    /// Posture the null space is pulled towards.
    pub posture: DVector<f64>,
    /// Faults between the controller and the arm (servo delay, tip-target noise); none by
    /// default.
    pub faults: ControlFaults,
    /// Where the next plan starts: the configuration [`Tracker::place`] put the arm in.
    q_ik: DVector<f64>,
    /// The integral of the joint error (rad·s), indexed like `q`.
    integral: DVector<f64>,
}

impl Tracker {
    /// A tracker that starts from the arm's current configuration.
    pub fn new(world: &World, posture: DVector<f64>) -> Self {
        let q = world.configuration();
        Self {
            ik: IkOptions::default(),
            posture,
            faults: ControlFaults::default(),
            integral: DVector::zeros(q.len()),
            q_ik: q,
        }
    }

    /// The integral term's torques now (N·m), indexed like `q`.
    pub fn integral_torques(&self, world: &World) -> DVector<f64> {
        DVector::from_fn(self.integral.len(), |i, _| {
            world.arm.gains[i].ki() * self.integral[i]
        })
    }

    /// Moves the arm (teleports, at rest) to the configuration that puts the tip at `pose`.
    pub fn place(&mut self, world: &mut World, pose: &Isometry3<f64>) -> Result<()> {
        let options = IkOptions {
            max_iters: 400,
            ..self.ik
        };
        let mut solution = ik::solve(&world.model, pose, &self.posture, &self.posture, &options);
        // settle the redundant motion where the per-tick pull towards the posture would take
        // it, so that the path does not start with a fast elbow swing (the pull's fixed point
        // does not depend on its gain: a full pull gets there in a few solves)
        let settle = IkOptions {
            posture_gain: 1.0,
            ..self.ik
        };
        for _ in 0..NULL_SPACE_SETTLE {
            let next = ik::solve(&world.model, pose, &solution.q, &self.posture, &settle);
            let change = (&next.q - &solution.q).amax();
            if !next.reached {
                break;
            }
            solution = next;
            if change < 1e-9 {
                break;
            }
        }
        if !solution.reached {
            return Err(SimError::Unreachable(format!(
                "tip pose {:?} is out of reach (IK error {:.2} mm, {:.3} rad)",
                pose.translation.vector.as_slice(),
                solution.position_error * 1e3,
                solution.orientation_error
            )));
        }
        world.set_configuration(&solution.q);
        self.q_ik = solution.q;
        self.integral.fill(0.0);
        Ok(())
    }

    /// Plans the joint path of `path` from the current IK configuration, one solve per tick
    /// of `dt`; where a joint would exceed [`SPEED_SHARE`] of its velocity limit, the path is
    /// slowed down to keep within it (by at most [`MAX_SLOWDOWN`]: a path that needs more is
    /// refused). Fails where IK cannot reach a target.
    pub fn plan(
        &self,
        model: &ArmModel,
        path: &TipPath,
        dt: f64,
    ) -> std::result::Result<PlannedPath, Abort> {
        let joints = self.plan_joints(model, path, dt)?;
        let fastest = joints.fastest(model);
        if fastest.ratio <= SPEED_SHARE {
            return Ok(PlannedPath {
                path: path.clone(),
                joints,
                slowdown: 1.0,
            });
        }
        let needed = fastest.ratio / SPEED_SHARE;
        if needed > MAX_SLOWDOWN {
            return Err(Abort::TooFast {
                time: path.start_time() + fastest.tick as f64 * dt,
                joint: model.joint_names[fastest.joint].clone(),
                speed: fastest.speed,
                limit: model.limits[fastest.joint].velocity,
            });
        }
        // a little beyond the ratio: the slowed plan's differences round differently
        let slowdown = needed * 1.02;
        let slowed = path.slowed(slowdown);
        let joints = self.plan_joints(model, &slowed, dt)?;
        Ok(PlannedPath {
            path: slowed,
            joints,
            slowdown,
        })
    }

    /// IK at every tick of `path`, warm-started from the current configuration.
    fn plan_joints(
        &self,
        model: &ArmModel,
        path: &TipPath,
        dt: f64,
    ) -> std::result::Result<JointPlan, Abort> {
        let ticks = ((path.end_time() - path.start_time()) / dt).ceil() as usize;
        let mut positions = Vec::with_capacity(ticks + 1);
        positions.push(self.q_ik.clone());
        for k in 1..=ticks {
            let time = path.start_time() + k as f64 * dt;
            let previous = positions.last().expect("the plan starts placed");
            let solution = ik::solve(model, &path.pose(time), previous, &self.posture, &self.ik);
            if !solution.reached {
                return Err(Abort::Unreachable {
                    time,
                    position_error: solution.position_error,
                });
            }
            positions.push(solution.q);
        }
        Ok(JointPlan { positions, dt })
    }

    /// One control tick towards the plan's tick `k` (`target` its tip pose, for the tip-noise
    /// fault), then one physics step.
    pub fn tick(
        &mut self,
        world: &mut World,
        plan: &JointPlan,
        k: usize,
        target: &Isometry3<f64>,
        time: f64,
    ) -> std::result::Result<(), Abort> {
        let (q_d, qdot_d, qddot_d) = plan.state(k);
        let dt = world.dt();
        let noise = self.faults.tip_noise();
        // the noisy target moves the servos' position targets only; velocities stay those of
        // the plan (differentiated noise would be a 0.2 m/s command from 0.2 mm)
        let q_servo = if noise == Vector3::zeros() {
            q_d.clone()
        } else {
            let noisy = Isometry3::from_parts(
                Translation3::from(target.translation.vector + noise),
                target.rotation,
            );
            ik::solve(&world.model, &noisy, &q_d, &self.posture, &self.ik).q
        };
        let feed_forward = self.feed_forward(world, &q_servo, &qdot_d, &qddot_d);
        self.integrate(world, &q_servo, dt);
        let torques = feed_forward + self.integral_torques(world);
        let targets = DVector::from_fn(q_servo.len(), |i, _| {
            q_servo[i] + torques[i] / world.arm.gains[i].kp
        });
        let (targets, velocity) = self.faults.delay(targets, qdot_d);
        world.set_servo_targets(&targets, &velocity);
        world
            .step()
            .map_err(|e| Abort::Unstable { time, message: e.0 })
    }

    /// One tick that holds configuration `q` (gravity compensated, the integral bleeding off),
    /// then one step: what a protective stop does.
    pub fn hold(
        &mut self,
        world: &mut World,
        q: &DVector<f64>,
        time: f64,
    ) -> std::result::Result<(), Abort> {
        let dt = world.dt();
        self.integral *= (-dt / INTEGRAL_BLEED).exp();
        let gravity = world.model.gravity_torques(q.as_slice(), &GRAVITY);
        let torques = gravity + self.integral_torques(world);
        let targets = DVector::from_fn(q.len(), |i, _| q[i] + torques[i] / world.arm.gains[i].kp);
        let (targets, velocity) = self.faults.delay(targets, DVector::zeros(q.len()));
        world.set_servo_targets(&targets, &velocity);
        world
            .step()
            .map_err(|e| Abort::Unstable { time, message: e.0 })
    }

    /// The model's torques along the plan: rigid-body inverse dynamics plus the simulated
    /// rotor inertia and joint damping.
    fn feed_forward(
        &self,
        world: &World,
        q: &DVector<f64>,
        qdot: &DVector<f64>,
        qddot: &DVector<f64>,
    ) -> DVector<f64> {
        let rigid =
            world
                .model
                .inverse_dynamics(q.as_slice(), qdot.as_slice(), qddot.as_slice(), &GRAVITY);
        rigid + qddot * world.arm.armature + qdot * world.arm.joint_damping
    }

    /// Adds this tick's joint error to the integral, each joint's held within its share of the
    /// effort limit.
    fn integrate(&mut self, world: &World, q_d: &DVector<f64>, dt: f64) {
        let q = world.configuration();
        for i in 0..self.integral.len() {
            let ki = world.arm.gains[i].ki();
            let bound = INTEGRAL_SHARE * world.model.limits[i].effort / ki.max(f64::MIN_POSITIVE);
            self.integral[i] = (self.integral[i] + (q_d[i] - q[i]) * dt).clamp(-bound, bound);
        }
    }
}

/// The phases of a path [`follow`] reports tracking for: their names, and which one a tip
/// target (at a time) belongs to, as an index into them.
#[derive(Clone, Copy)]
pub struct Phases<'a> {
    /// The phases' names, in order.
    pub names: &'a [&'static str],
    /// The phase of a target at a time.
    pub of: &'a dyn Fn(f64, &Point3<f64>) -> usize,
}

/// What the observer of [`follow`] asks for after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Keep following the path.
    Continue,
    /// Protective stop: hold the configuration reached now until the episode ends.
    Stop,
}

/// Follows a planned path from its start (the arm already placed there), then holds its end for
/// `settle` seconds; `observe` sees the world after every step and may order a protective stop
/// (the arm then holds where it is until the episode's end); `phase` names the phase of the
/// path a tip target belongs to (an index into `phases`), for the per-phase tracking errors.
/// Returns tracking statistics or why the episode ended early.
#[allow(clippy::too_many_arguments)]
pub fn follow(
    world: &mut World,
    tracker: &mut Tracker,
    planned: &PlannedPath,
    settle: f64,
    tip_link: &str,
    tip_offset: &Isometry3<f64>,
    phases: Phases<'_>,
    mut observe: impl FnMut(&World, f64) -> Command,
) -> std::result::Result<TrackingReport, Abort> {
    let dt = world.dt();
    let (path, plan) = (&planned.path, &planned.joints);
    let duration = path.end_time() - path.start_time();
    let ticks = ((duration + settle) / dt).ceil() as usize;
    let path_ticks = (duration / dt).ceil() as usize;
    let Phases {
        names,
        of: phase_of,
    } = phases;
    let mut phase_sums = vec![(0.0, 0usize); names.len()];
    let mut sum2 = 0.0;
    let mut max_error: f64 = 0.0;
    let mut stopped_at: Option<DVector<f64>> = None;
    let mut tracked_ticks = 0;
    for k in 0..ticks {
        let time = path.start_time() + (k + 1) as f64 * dt;
        let target = path.pose(time);
        match &stopped_at {
            Some(q) => tracker.hold(world, q, time)?,
            None => tracker.tick(world, plan, k + 1, &target, time)?,
        }
        if k < path_ticks
            && stopped_at.is_none()
            && let Some(link) = world.link_pose(tip_link)
        {
            let tip = link * tip_offset;
            let error = (tip.translation.vector - target.translation.vector).norm();
            sum2 += error * error;
            max_error = max_error.max(error);
            tracked_ticks += 1;
            let phase = phase_of(time, &Point3::from(target.translation.vector));
            if let Some((sum, count)) = phase_sums.get_mut(phase) {
                *sum += error * error;
                *count += 1;
            }
        }
        if observe(world, time) == Command::Stop && stopped_at.is_none() {
            stopped_at = Some(world.configuration());
        }
    }
    Ok(TrackingReport {
        rms_error: (sum2 / tracked_ticks.max(1) as f64).sqrt(),
        max_error,
        ticks,
        phases: names
            .iter()
            .zip(phase_sums)
            .filter(|(_, (_, count))| *count > 0)
            .map(|(phase, (sum, count))| PhaseTracking {
                phase: phase.to_string(),
                rms_error: (sum / count as f64).sqrt(),
                ticks: count,
            })
            .collect(),
    })
}

/// A sample of a task scene after one physics step, for recorders.
pub struct SceneFrame<'a> {
    /// Simulated time (s).
    pub time: f64,
    /// The world.
    pub world: &'a World,
    /// Tip target (m).
    pub target: Point3<f64>,
    /// Simulated tip (m).
    pub tip: Point3<f64>,
    /// Contact points between the tool and the task's object this step (m).
    pub contacts: Vec<Point3<f64>>,
    /// Task quantities per step, by name (e.g. `insertion_depth`).
    pub scalars: Vec<(&'static str, f64)>,
    /// Moving task objects: name, pose and box half extents (m).
    pub objects: Vec<(&'static str, Isometry3<f64>, [f64; 3])>,
    /// Axes to draw this step: name, origin (m) and unit direction (e.g. the tool's axis).
    pub axes: Vec<(&'static str, Point3<f64>, Vector3<f64>)>,
}

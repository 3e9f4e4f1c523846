//! Cartesian tracking: each control tick solves IK for the tip's target on the trajectory and
//! sets the joint servos to the solution plus the gravity torque divided by the stiffness (without
//! that term the tip sags by millimetres, more than a hole's clearance).

use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::arm::GRAVITY;
use crate::error::{Result, SimError};
use crate::ik::{self, IkOptions};
use crate::perturbation::ControlFaults;
use crate::world::World;

/// A tip path: positions (and velocities) over time with a fixed tool orientation.
#[derive(Clone, Debug)]
pub struct TipPath {
    times: Vec<f64>,
    positions: Vec<Point3<f64>>,
    velocities: Vec<Vector3<f64>>,
    /// Orientation held along the path.
    pub orientation: UnitQuaternion<f64>,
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
        })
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

    /// Tip pose at time `t`.
    pub fn pose(&self, t: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.position(t).coords),
            self.orientation,
        )
    }
}

/// Why an episode stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum Abort {
    /// IK could not reach the target at time `time` (error in metres).
    Unreachable {
        /// Simulated time (s).
        time: f64,
        /// Remaining IK position error (m).
        position_error: f64,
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
            Abort::Unstable { time, message } => write!(f, "at t = {time:.3} s: {message}"),
        }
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
}

/// Drives the arm's tip along a [`TipPath`].
pub struct Tracker {
    /// IK settings used every tick.
    pub ik: IkOptions,
    /// Posture the null space is pulled towards.
    pub posture: DVector<f64>,
    /// Faults between the controller and the arm (servo delay, tip-target noise); none by
    /// default.
    pub faults: ControlFaults,
    q_ik: DVector<f64>,
}

impl Tracker {
    /// A tracker that starts from the arm's current configuration.
    pub fn new(world: &World, posture: DVector<f64>) -> Self {
        Self {
            ik: IkOptions::default(),
            posture,
            faults: ControlFaults::default(),
            q_ik: world.configuration(),
        }
    }

    /// Moves the arm (teleports, at rest) to the configuration that puts the tip at `pose`.
    pub fn place(&mut self, world: &mut World, pose: &Isometry3<f64>) -> Result<()> {
        let options = IkOptions {
            max_iters: 400,
            ..self.ik
        };
        let solution = ik::solve(&world.model, pose, &self.posture, &self.posture, &options);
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
        Ok(())
    }

    /// One control tick towards `target`, then one physics step.
    pub fn tick(
        &mut self,
        world: &mut World,
        target: &Isometry3<f64>,
        time: f64,
    ) -> std::result::Result<(), Abort> {
        let solution = ik::solve(&world.model, target, &self.q_ik, &self.posture, &self.ik);
        if !solution.reached {
            return Err(Abort::Unreachable {
                time,
                position_error: solution.position_error,
            });
        }
        let dt = world.dt();
        let velocity = (&solution.q - &self.q_ik) / dt;
        let noise = self.faults.tip_noise();
        // the noisy target moves the servos' position targets only; velocities stay those of
        // the path (differentiated noise would be a 0.2 m/s command from 0.2 mm)
        let q_servo = if noise == Vector3::zeros() {
            solution.q.clone()
        } else {
            let noisy = Isometry3::from_parts(
                Translation3::from(target.translation.vector + noise),
                target.rotation,
            );
            ik::solve(&world.model, &noisy, &solution.q, &self.posture, &self.ik).q
        };
        let gravity = world.model.gravity_torques(q_servo.as_slice(), &GRAVITY);
        let targets = DVector::from_fn(q_servo.len(), |i, _| {
            q_servo[i] + gravity[i] / world.arm.gains[i].kp
        });
        let (targets, velocity) = self.faults.delay(targets, velocity);
        world.set_servo_targets(&targets, &velocity);
        self.q_ik = solution.q;
        world
            .step()
            .map_err(|e| Abort::Unstable { time, message: e.0 })
    }

    /// One tick that holds configuration `q` (with gravity compensation), then one step: what a
    /// protective stop does.
    pub fn hold(
        &mut self,
        world: &mut World,
        q: &DVector<f64>,
        time: f64,
    ) -> std::result::Result<(), Abort> {
        let gravity = world.model.gravity_torques(q.as_slice(), &GRAVITY);
        let targets = DVector::from_fn(q.len(), |i, _| q[i] + gravity[i] / world.arm.gains[i].kp);
        let (targets, velocity) = self.faults.delay(targets, DVector::zeros(q.len()));
        world.set_servo_targets(&targets, &velocity);
        self.q_ik = q.clone();
        world
            .step()
            .map_err(|e| Abort::Unstable { time, message: e.0 })
    }
}

/// What the observer of [`follow`] asks for after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Keep following the path.
    Continue,
    /// Protective stop: hold the configuration reached now until the episode ends.
    Stop,
}

/// Follows `path` from its start (the arm already placed there), then holds its end for
/// `settle` seconds; `observe` sees the world after every step and may order a protective stop
/// (the arm then holds where it is until the episode's end). Returns tracking statistics or why
/// the episode ended early.
pub fn follow(
    world: &mut World,
    tracker: &mut Tracker,
    path: &TipPath,
    settle: f64,
    tip_link: &str,
    tip_offset: &Isometry3<f64>,
    mut observe: impl FnMut(&World, f64) -> Command,
) -> std::result::Result<TrackingReport, Abort> {
    let dt = world.dt();
    let duration = path.end_time() - path.start_time();
    let ticks = ((duration + settle) / dt).ceil() as usize;
    let path_ticks = (duration / dt).ceil() as usize;
    let mut sum2 = 0.0;
    let mut max_error: f64 = 0.0;
    let mut stopped_at: Option<DVector<f64>> = None;
    let mut tracked_ticks = 0;
    for k in 0..ticks {
        let time = path.start_time() + (k + 1) as f64 * dt;
        let target = path.pose(time);
        match &stopped_at {
            Some(q) => tracker.hold(world, q, time)?,
            None => tracker.tick(world, &target, time)?,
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
        }
        if observe(world, time) == Command::Stop && stopped_at.is_none() {
            stopped_at = Some(world.configuration());
        }
    }
    Ok(TrackingReport {
        rms_error: (sum2 / tracked_ticks.max(1) as f64).sqrt(),
        max_error,
        ticks,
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
}

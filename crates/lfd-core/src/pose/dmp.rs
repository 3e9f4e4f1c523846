//! The quaternion DMP with a GP forcing term (after Ude et al. 2014), and [`PoseDmp`]: the
//! position DMP beside it under one `Theta`.
//!
//! ```text
//! tau²·w_dot = Kp·log(g ⊗ q⁻¹) - tau·Kv·w + s·M·f(s)      (world-frame angular velocity w)
//! q_{n+1}    = exp(dt·w_{n+1}) ⊗ q_n
//! ```
//!
//! The error to the goal is the rotation vector of `g ⊗ q⁻¹` on the sphere of quaternions (up to
//! a full turn, so a demonstration turning 270° is carried as 270°, not as -90°). The
//! discretisation is the position DMP's ([`crate::dmp`]): semi-implicit Euler from rest, the
//! targets `f(s_n)` solving that update for the demonstration (backward rotation vectors
//! `log(q_n ⊗ q_{n-1}⁻¹)/dt`), so that with `lambda -> 0` the demonstration is reproduced exactly.
//!
//! `M` carries the forcing term to a new start and goal by the similarity turning the demo's
//! start-to-goal rotation vector onto the new one (the identity when the demonstration ends in
//! its starting orientation). Per-axis scaling is not offered: it divides by each axis's share
//! of the turn, which is zero for any turn about a coordinate plane's normal.
//!
//! The spring leaves a small residual at the last sample (as the position DMP's does); it is
//! removed by turning sample `n` by `β(n/(N-1))·r`, `r = log(g ⊗ q_{N-1}⁻¹)` and `β` the
//! minimum-jerk blend `10u³ - 15u⁴ + 6u⁵`, so the start is untouched and the goal is met to
//! rounding. A new goal's sign (which way round it is reached) is the one whose start-to-goal
//! rotation vector is nearer the demonstration's.
//!
//! Derivatives with respect to `Theta` are exact, as for position: forward-mode dual numbers
//! through the rollout, the correction and the logarithms.

use faer::Mat;
use nalgebra::{DMatrix, Isometry3, Matrix3, UnitQuaternion, Vector3};
use num_dual::{DualNum, DualSVec64};

use super::coordinates::PoseCoordinates;
use super::quaternion::{self, array, conj, exp, log, mul, normalize};
use super::trajectory::PoseTrajectory;
use crate::dmp::{
    DmpClock, DmpParams, ForcingScaling, GpDmp, ThetaDerivatives, TrajectoryTangent, dual_forcing,
};
use crate::error::{Result, ensure_finite};
use crate::gp;
use crate::linalg::SolveOptions;
use crate::theta::{Theta, ThetaBounds};
use crate::trajectory::{Trajectory, central_differences, evenly_spaced};

/// Below this turn (rad) a demonstration ends in its starting orientation: its forcing term is
/// carried to any new start and goal unchanged.
pub const CLOSED_TURN: f64 = 1e-6;

/// World-frame turns of every orientation along `k_h` and `lambda` (`3 x N` each, rad per unit
/// parameter): `dq = ½ δ ⊗ q`.
#[derive(Clone, Debug, PartialEq)]
pub struct OrientationDerivatives {
    /// Along `k_h`.
    pub k_h: DMatrix<f64>,
    /// Along `lambda`.
    pub lambda: DMatrix<f64>,
}

/// A quaternion DMP with GP forcing term learned from one demonstration's orientations.
#[derive(Clone, Debug)]
pub struct QuaternionDmp {
    params: DmpParams,
    bounds: ThetaBounds,
    times: Vec<f64>,
    dt: f64,
    tau: f64,
    phase: Vec<f64>,
    /// Training targets `f(s_n)`, `(N-1) x 3`.
    targets: Mat<f64>,
    demo: Vec<UnitQuaternion<f64>>,
    /// The demonstration's start-to-goal rotation vector.
    demo_turn: Vector3<f64>,
    solve: SolveOptions,
}

impl QuaternionDmp {
    /// Learns the forcing term from `demo`'s orientations with default constants and bounds.
    /// A demonstration whose times are not uniform is first resampled to as many uniform
    /// samples (slerp between neighbours).
    pub fn fit(demo: &PoseTrajectory) -> Result<Self> {
        QuaternionDmp::fit_with(demo, DmpParams::default(), ThetaBounds::DEFAULT)
    }

    /// As [`QuaternionDmp::fit`] with given constants (their `scaling` is not used; see the
    /// module's documentation) and bounds.
    pub fn fit_with(demo: &PoseTrajectory, params: DmpParams, bounds: ThetaBounds) -> Result<Self> {
        let n = demo.len();
        crate::dmp::check_demo_length(n)?;
        let demo = if evenly_spaced(demo.position().times(), 1e-9) {
            demo.clone()
        } else {
            demo.resample(n)?
        };
        params.check()?;
        let DmpClock {
            times,
            dt,
            tau,
            phase,
        } = DmpClock::of(demo.position().times(), &params)?;
        let q = demo.orientations();
        let g = q[n - 1];
        let omega = |j: usize| {
            if j == 0 {
                Vector3::zeros()
            } else {
                quaternion::turn(&q[j - 1], &q[j]) / dt
            }
        };
        let mut targets = Mat::<f64>::zeros(n - 1, 3);
        for k in 0..n - 1 {
            let (w, w_next) = (omega(k), omega(k + 1));
            let a = (w_next - w) / dt;
            let e = quaternion::turn(&q[k], &g);
            let f = (a * tau * tau - e * params.kp + w * (tau * params.kv)) / phase[k];
            for d in 0..3 {
                targets[(k, d)] = f[d];
            }
        }
        ensure_finite(
            "quaternion DMP forcing targets",
            (0..3).flat_map(|d| targets.col_as_slice(d).iter()),
        )?;
        Ok(QuaternionDmp {
            params,
            bounds,
            demo_turn: quaternion::turn(&q[0], &g),
            times,
            dt,
            tau,
            phase,
            targets,
            demo: q.to_vec(),
            solve: SolveOptions::default(),
        })
    }

    /// The demonstration's orientations (uniformly resampled if they were not).
    pub fn demo(&self) -> &[UnitQuaternion<f64>] {
        &self.demo
    }

    /// The sample times of every adaptation.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// `goal`, its sign chosen so that the turn from `start` is nearest the demonstration's.
    fn signed_goal(&self, start: &UnitQuaternion<f64>, goal: &UnitQuaternion<f64>) -> [f64; 4] {
        let flipped = UnitQuaternion::new_unchecked(-goal.into_inner());
        let a = (quaternion::turn(start, goal) - self.demo_turn).norm();
        let b = (quaternion::turn(start, &flipped) - self.demo_turn).norm();
        array(if b < a { &flipped } else { goal })
    }

    fn forcing_map(&self, start: &UnitQuaternion<f64>, goal: [f64; 4]) -> Matrix3<f64> {
        if self.demo_turn.norm() < CLOSED_TURN {
            return Matrix3::identity();
        }
        let new = Vector3::from(log(mul(goal, conj(array(start)))));
        let m = crate::dmp::similarity_between(
            &nalgebra::DVector::from_column_slice(self.demo_turn.as_slice()),
            &nalgebra::DVector::from_column_slice(new.as_slice()),
        );
        Matrix3::from_fn(|i, j| m[(i, j)])
    }

    /// Adapts the demonstration to a new start and goal orientation.
    pub fn adapt(
        &self,
        theta: Theta,
        start: &UnitQuaternion<f64>,
        goal: &UnitQuaternion<f64>,
    ) -> Result<Vec<UnitQuaternion<f64>>> {
        check_quaternions(start, goal)?;
        theta.check(&self.bounds)?;
        let p = gp::predict_at_inputs_with(&self.phase, &self.targets, theta, false, self.solve)?;
        self.orientations_from(&p, 0, start, goal)
    }

    /// The rollout to `start` and `goal` with the forcing term in columns `column..column + 3`
    /// of `p` (a prediction at this DMP's phase).
    fn orientations_from(
        &self,
        p: &gp::GpPrediction,
        column: usize,
        start: &UnitQuaternion<f64>,
        goal: &UnitQuaternion<f64>,
    ) -> Result<Vec<UnitQuaternion<f64>>> {
        let goal = self.signed_goal(start, goal);
        let out = self.rollout(array(start), goal, self.forcing_map(start, goal), |k, d| {
            p.mean[(k, column + d)]
        });
        out.into_iter().map(finite_unit).collect()
    }

    /// Adapts and returns the exact world-frame derivatives of every orientation.
    pub fn adapt_with_derivatives(
        &self,
        theta: Theta,
        start: &UnitQuaternion<f64>,
        goal: &UnitQuaternion<f64>,
    ) -> Result<(Vec<UnitQuaternion<f64>>, OrientationDerivatives)> {
        check_quaternions(start, goal)?;
        theta.check(&self.bounds)?;
        let p = gp::predict_at_inputs_with(&self.phase, &self.targets, theta, true, self.solve)?;
        let dual = self.dual_from(&p, 0, start, goal);
        let orientations = dual
            .iter()
            .map(|q| finite_unit(q.map(|c| c.re)))
            .collect::<Result<Vec<_>>>()?;
        let part = |i: usize| {
            DMatrix::from_fn(3, dual.len(), |d, k| {
                let q = dual[k];
                let re = q.map(|c| c.re);
                let eps = q.map(|c| c.eps.0.map_or(0.0, |e| e[i]));
                // δ = 2·vec(dq ⊗ q⁻¹)
                2.0 * mul(eps, conj(re))[d + 1]
            })
        };
        Ok((
            orientations,
            OrientationDerivatives {
                k_h: part(0),
                lambda: part(1),
            },
        ))
    }

    /// The rollout in dual numbers seeded with the `Theta` derivatives of columns
    /// `column..column + 3` of `p`.
    fn dual_from(
        &self,
        p: &gp::GpPrediction,
        column: usize,
        start: &UnitQuaternion<f64>,
        goal: &UnitQuaternion<f64>,
    ) -> Vec<[DualSVec64<2>; 4]> {
        let goal = self.signed_goal(start, goal);
        self.rollout(
            array(start),
            goal,
            self.forcing_map(start, goal),
            dual_forcing(p, column),
        )
    }

    fn rollout<T: DualNum<Primitive = f64> + Copy>(
        &self,
        start: [f64; 4],
        goal: [f64; 4],
        map: Matrix3<f64>,
        f: impl Fn(usize, usize) -> T,
    ) -> Vec<[T; 4]> {
        let n = self.times.len();
        let DmpParams { kp, kv, .. } = self.params;
        let (tau, dt) = (self.tau, self.dt);
        let g = goal.map(T::from);
        let mut q = start.map(T::from);
        let mut w = [T::from(0.0); 3];
        let mut out = Vec::with_capacity(n);
        out.push(q);
        for k in 0..n - 1 {
            let e = log(mul(g, conj(q)));
            let mut a = [T::from(0.0); 3];
            for d in 0..3 {
                let mut forcing = T::from(0.0);
                for j in 0..3 {
                    let m = map[(d, j)];
                    if m != 0.0 {
                        forcing += f(k, j) * (self.phase[k] * m);
                    }
                }
                a[d] = (e[d] * kp - w[d] * (tau * kv) + forcing) * (1.0 / (tau * tau));
            }
            for d in 0..3 {
                w[d] += a[d] * dt;
            }
            q = normalize(mul(exp(w.map(|c| c * dt)), q));
            out.push(q);
        }
        let r = log(mul(g, conj(out[n - 1])));
        for (i, q) in out.iter_mut().enumerate() {
            let u = i as f64 / (n - 1) as f64;
            let blend = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            *q = normalize(mul(exp(r.map(|c| c * blend)), *q));
        }
        out
    }
}

fn check_quaternions(start: &UnitQuaternion<f64>, goal: &UnitQuaternion<f64>) -> Result<()> {
    ensure_finite("DMP start orientation", start.coords.iter())?;
    ensure_finite("DMP goal orientation", goal.coords.iter())
}

fn finite_unit(q: [f64; 4]) -> Result<UnitQuaternion<f64>> {
    ensure_finite("quaternion DMP rollout", q.iter())?;
    Ok(quaternion::unit(q))
}

/// A position DMP and a quaternion DMP learned from one pose demonstration, adapted under one
/// `Theta` (both share the phase and the GP kernel).
#[derive(Clone, Debug)]
pub struct PoseDmp {
    position: GpDmp,
    orientation: QuaternionDmp,
    demo: PoseTrajectory,
    /// Both parts' forcing targets side by side, `(N-1) x 6`: one GP solve serves both.
    targets: Mat<f64>,
}

impl PoseDmp {
    /// Learns both parts from `demo` (uniformly resampled first if it is not), the position's
    /// forcing term carried to new endpoints by `scaling`.
    pub fn fit(demo: &PoseTrajectory, scaling: ForcingScaling) -> Result<Self> {
        let demo = if evenly_spaced(demo.position().times(), 1e-9) {
            demo.clone()
        } else {
            demo.resample(demo.len())?
        };
        let position = GpDmp::fit_scaled(demo.position(), scaling)?;
        let orientation = QuaternionDmp::fit(&demo)?;
        // one clock: the same uniform times and alpha
        debug_assert_eq!(position.phase(), orientation.phase.as_slice());
        let targets = Mat::<f64>::from_fn(orientation.phase.len(), 6, |k, d| {
            if d < 3 {
                position.targets[(k, d)]
            } else {
                orientation.targets[(k, d - 3)]
            }
        });
        Ok(PoseDmp {
            position,
            orientation,
            demo,
            targets,
        })
    }

    /// The GP forcing term of both parts at `theta` (with its derivatives if asked), after
    /// checking `theta` and the endpoints.
    fn forcing(
        &self,
        theta: Theta,
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
        derivatives: bool,
    ) -> Result<gp::GpPrediction> {
        self.position
            .check_endpoints(&position_of(start), &position_of(goal))?;
        check_quaternions(&start.rotation, &goal.rotation)?;
        theta.check(&self.position.bounds())?;
        gp::predict_at_inputs_with(
            self.position.phase(),
            &self.targets,
            theta,
            derivatives,
            self.position.solve,
        )
    }

    /// The demonstration (uniformly resampled if it was not).
    pub fn demo(&self) -> &PoseTrajectory {
        &self.demo
    }

    /// The position part.
    pub fn position(&self) -> &GpDmp {
        &self.position
    }

    /// The orientation part.
    pub fn orientation(&self) -> &QuaternionDmp {
        &self.orientation
    }

    /// Adapts to a new start and goal pose.
    pub fn adapt(
        &self,
        theta: Theta,
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
    ) -> Result<PoseTrajectory> {
        let (positions, orientations) = self.adapt_parts(theta, start, goal)?;
        pose_of(&positions, &orientations)
    }

    /// Both parts adapted: the positions and the orientations.
    fn adapt_parts(
        &self,
        theta: Theta,
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
    ) -> Result<(Trajectory, Vec<UnitQuaternion<f64>>)> {
        let p = self.forcing(theta, start, goal, false)?;
        let positions = self
            .position
            .adapt_from(&p, 0, &position_of(start), &position_of(goal))?;
        let orientations =
            self.orientation
                .orientations_from(&p, 3, &start.rotation, &goal.rotation)?;
        Ok((positions, orientations))
    }

    /// The adaptation in `coordinates` (6-D, see [`PoseCoordinates`]; velocities are the
    /// coordinates' central differences), as the tuner scores it.
    pub fn adapt_coordinates(
        &self,
        theta: Theta,
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
        coordinates: &PoseCoordinates,
    ) -> Result<Trajectory> {
        let (positions, orientations) = self.adapt_parts(theta, start, goal)?;
        let q: Vec<[f64; 4]> = orientations.iter().map(array).collect();
        let tangent = tangent_rows(&q, coordinates);
        let value = DMatrix::from_fn(6, q.len(), |r, k| {
            if r < 3 {
                positions.positions()[(r, k)]
            } else {
                tangent[k][r - 3]
            }
        });
        ensure_finite("pose DMP rollout", value.iter())?;
        Trajectory::from_positions(self.orientation.times().to_vec(), value)
    }

    /// [`PoseDmp::adapt_coordinates`] with its exact `Theta` derivatives.
    pub fn adapt_coordinates_with_derivatives(
        &self,
        theta: Theta,
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
        coordinates: &PoseCoordinates,
    ) -> Result<(Trajectory, ThetaDerivatives)> {
        let p = self.forcing(theta, start, goal, true)?;
        let (positions, pd) =
            self.position
                .derivatives_from(&p, 0, &position_of(start), &position_of(goal))?;
        let dual = self
            .orientation
            .dual_from(&p, 3, &start.rotation, &goal.rotation);
        let tangent = tangent_rows(&dual, coordinates);
        let n = dual.len();
        let mut value = DMatrix::zeros(6, n);
        let mut d = [DMatrix::zeros(6, n), DMatrix::zeros(6, n)];
        for (k, v) in tangent.iter().enumerate() {
            for r in 0..3 {
                value[(r, k)] = positions.positions()[(r, k)];
                value[(3 + r, k)] = v[r].re;
                d[0][(r, k)] = pd.k_h.positions[(r, k)];
                d[1][(r, k)] = pd.lambda.positions[(r, k)];
                for (i, di) in d.iter_mut().enumerate() {
                    di[(3 + r, k)] = v[r].eps.0.map_or(0.0, |e| e[i]);
                }
            }
        }
        ensure_finite("pose DMP rollout", value.iter())?;
        let times = self.orientation.times();
        let tangent = |p: &DMatrix<f64>| TrajectoryTangent {
            velocities: central_differences(times, p),
            positions: p.clone(),
        };
        let derivatives = ThetaDerivatives {
            k_h: tangent(&d[0]),
            lambda: tangent(&d[1]),
        };
        Ok((
            Trajectory::from_positions(times.to_vec(), value)?,
            derivatives,
        ))
    }
}

/// `ρ·log(q ⊗ q_b⁻¹)` of every orientation, the path's sign put in the base's hemisphere at its
/// first sample (as [`PoseCoordinates::encode`] does).
fn tangent_rows<T: DualNum<Primitive = f64> + Copy>(
    q: &[[T; 4]],
    coordinates: &PoseCoordinates,
) -> Vec<[T; 3]> {
    let base = array(&coordinates.base());
    let sign = if mul(q[0].map(|c| c.re()), conj(base))[0] < 0.0 {
        -1.0
    } else {
        1.0
    };
    let base = base.map(T::from);
    q.iter()
        .map(|q| log(mul(q.map(|c| c * sign), conj(base))).map(|c| c * coordinates.length()))
        .collect()
}

fn position_of(pose: &Isometry3<f64>) -> nalgebra::DVector<f64> {
    nalgebra::DVector::from_column_slice(pose.translation.vector.as_slice())
}

fn pose_of(positions: &Trajectory, orientations: &[UnitQuaternion<f64>]) -> Result<PoseTrajectory> {
    let quaternions: Vec<_> = orientations.iter().map(|q| q.into_inner()).collect();
    PoseTrajectory::new(
        positions.times().to_vec(),
        positions.positions().clone(),
        &quaternions,
    )
}

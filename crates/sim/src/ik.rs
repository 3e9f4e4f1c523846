//! Inverse kinematics of the tip pose: damped least squares on [`ArmModel`]'s Jacobian, with
//! joint limits and a null-space pull towards a preferred posture (the arm has 7 joints for a
//! 6-D task, so without it the elbow drifts).

use nalgebra::{DVector, Isometry3, Matrix6, Vector6};

use crate::arm::ArmModel;

/// Knobs of [`solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOptions {
    /// Damping of the least-squares step (m); small keeps accuracy, large keeps steps short
    /// near singularities.
    pub damping: f64,
    /// Iterations at most.
    pub max_iters: usize,
    /// Position tolerance (m).
    pub epsilon_linear: f64,
    /// Orientation tolerance (rad).
    pub epsilon_angular: f64,
    /// Gain of the null-space pull towards the preferred posture (applied once per solve).
    pub posture_gain: f64,
    /// Distance kept from each joint limit (rad).
    pub limit_margin: f64,
    /// Largest position error (m) at which a target still counts as reached.
    pub reach_linear: f64,
    /// Largest orientation error (rad) at which a target still counts as reached.
    pub reach_angular: f64,
    /// Weight of the orientation rows against the position rows (m per rad) in each step;
    /// below 1 a solve first moves the tip into place, which converges from far more seeds.
    pub orientation_weight: f64,
    /// Largest joint move of one iteration (rad); longer steps are shortened, so that a solve
    /// from far away walks instead of jumping onto the joint limits.
    pub max_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            damping: 0.01,
            max_iters: 12,
            epsilon_linear: 1e-6,
            epsilon_angular: 1e-5,
            posture_gain: 0.05,
            limit_margin: 1e-3,
            reach_linear: 5e-4,
            reach_angular: 5e-3,
            orientation_weight: 1.0,
            max_step: f64::INFINITY,
        }
    }
}

/// What [`solve`] found.
#[derive(Clone, Debug)]
pub struct IkSolution {
    /// The configuration.
    pub q: DVector<f64>,
    /// Remaining tip position error (m).
    pub position_error: f64,
    /// Remaining tip orientation error (rad).
    pub orientation_error: f64,
    /// Whether both errors are within the reach tolerances.
    pub reached: bool,
}

/// The 6-D error `[position; rotation vector]` that moves `current` onto `target` (world frame).
pub fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Solves for `q` with the tip at `target`, starting from `q_start` (a warm start: pass the
/// previous tick's solution) and pulling redundant motion towards `posture`.
pub fn solve(
    arm: &ArmModel,
    target: &Isometry3<f64>,
    q_start: &DVector<f64>,
    posture: &DVector<f64>,
    options: &IkOptions,
) -> IkSolution {
    let n = arm.dof();
    let mut q = q_start.clone();
    arm.clamp(q.as_mut_slice(), options.limit_margin);
    let damping2 = options.damping * options.damping;
    let mut error = Vector6::zeros();
    for iteration in 0..options.max_iters {
        let (tip, mut jacobian) = arm.tip_jacobian(q.as_slice());
        error = pose_error(&tip, target);
        // the first iteration always takes the posture pull: skipped whenever the target
        // moved less than the tolerance, the redundant joints would lurch in steps
        if iteration > 0
            && error.fixed_rows::<3>(0).norm() < options.epsilon_linear
            && error.fixed_rows::<3>(3).norm() < options.epsilon_angular
        {
            break;
        }
        if options.orientation_weight != 1.0 {
            let w = options.orientation_weight;
            jacobian.fixed_rows_mut::<3>(3).scale_mut(w);
            error.fixed_rows_mut::<3>(3).scale_mut(w);
        }
        let jjt = &jacobian * jacobian.transpose() + Matrix6::identity() * damping2;
        let Some(jjt_inv) = jjt.try_inverse() else {
            break;
        };
        let pseudo_inverse = jacobian.transpose() * jjt_inv;
        let mut step = &pseudo_inverse * error;
        // Null-space motion towards the posture, once per solve: it disturbs the tip only to
        // second order, which the following iterations remove.
        if iteration == 0 {
            let null = DVector::from_fn(n, |i, _| posture[i] - q[i]) * options.posture_gain;
            step += &null - &pseudo_inverse * (&jacobian * &null);
        }
        let longest = step.amax();
        if longest > options.max_step {
            step *= options.max_step / longest;
        }
        q += step;
        arm.clamp(q.as_mut_slice(), options.limit_margin);
    }
    let tip = arm.tip_pose(q.as_slice());
    error = if error.iter().all(|v| v.is_finite()) {
        pose_error(&tip, target)
    } else {
        error
    };
    let position_error = error.fixed_rows::<3>(0).norm();
    let orientation_error = error.fixed_rows::<3>(3).norm();
    IkSolution {
        reached: position_error <= options.reach_linear
            && orientation_error <= options.reach_angular,
        q,
        position_error,
        orientation_error,
    }
}

//! The project's own pose demonstrations: a seeded, scripted pour. A cup held upright is carried
//! in an arc to above a bowl while it turns to face it, tipped about its horizontal axis and
//! held. Timing, arc, the tip angle and a fading hand wobble vary from seed to seed.

use std::f64::consts::PI;

use nalgebra::{DMatrix, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::trajectory::PoseTrajectory;
use crate::error::Result;
use crate::trajectory::{Trajectory, min_jerk};

/// `count` pours over 3 s at 100 Hz (metres, radians), seeded by `seed`: from (0.45, -0.2, 0.25)
/// to above a bowl at (0.55, 0.15, 0.3), the cup turned 0.6 rad about the vertical on the way
/// and tipped by 1.9–2.3 rad about its own forward axis from 40 % of the motion on.
pub fn pour_demos(count: usize, seed: u64) -> Result<Vec<PoseTrajectory>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let tip = rng.random_range(1.9..2.3);
            let arc = rng.random_range(0.04..0.08);
            let tip_start = rng.random_range(0.35..0.45);
            let wobble = rng.random_range(0.01..0.03);
            let wobble_phase = rng.random_range(0.0..2.0 * PI);
            let n = 301;
            let times = Trajectory::uniform_times(0.0, 3.0, n);
            let start = Vector3::new(0.45, -0.2, 0.25);
            let end = Vector3::new(0.55, 0.15, 0.3);
            let mut positions = DMatrix::zeros(3, n);
            let mut quaternions = Vec::with_capacity(n);
            for (k, t) in times.iter().enumerate() {
                let u = t / 3.0;
                let s = min_jerk(u);
                let p = start + (end - start) * s + Vector3::z() * (arc * 4.0 * s * (1.0 - s));
                positions.set_column(k, &p);
                let heading = UnitQuaternion::from_scaled_axis(Vector3::z() * (0.6 * s));
                let tipping = min_jerk(((u - tip_start) / (1.0 - tip_start)).clamp(0.0, 1.0));
                let forward = heading * Vector3::x();
                let fade = (PI * s).sin().powi(2);
                let hand = UnitQuaternion::from_scaled_axis(
                    Vector3::y() * (wobble * fade * (4.0 * PI * s + wobble_phase).sin()),
                );
                let q =
                    UnitQuaternion::from_scaled_axis(forward * (tip * tipping)) * heading * hand;
                quaternions.push(q.into_inner());
            }
            PoseTrajectory::new(times, positions, &quaternions)
        })
        .collect()
}

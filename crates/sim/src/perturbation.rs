//! Physical faults a scene can be run under: what the controller's model of the world does not
//! know. The controller keeps the nominal model (its gravity compensation uses the URDF's
//! masses), so a perturbation is a real mismatch, as on a robot whose payload, surfaces,
//! bus latency or sensing differ from its description.

use crate::error::InvalidValue;
use std::collections::VecDeque;

use nalgebra::{DVector, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::world::World;

/// One declared perturbation; [`Perturbation::NONE`] is the nominal scene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Perturbation {
    /// Factor on every arm link's mass and rotational inertia (the controller's gravity model
    /// keeps the URDF's).
    pub link_mass_scale: f64,
    /// Factor on the tool's mass and inertia (a payload the description does not know; the
    /// controller's model keeps the scenario's tool).
    pub tool_mass_scale: f64,
    /// Factor on every friction coefficient of the scene (arm, tool, table, objects).
    pub friction_scale: f64,
    /// Time between computing a servo target and the servo receiving it (ms), rounded to
    /// whole physics steps.
    pub servo_delay_ms: f64,
    /// Standard deviation per axis (mm) of Gaussian noise on the tip's target, drawn
    /// independently every control tick: sensing noise entering the reference.
    pub tip_noise_mm: f64,
    /// Seed of the tip noise.
    pub seed: u64,
}

impl Default for Perturbation {
    fn default() -> Self {
        Self::NONE
    }
}

/// Largest servo delay accepted (ms): far beyond any arm's bus latency.
pub const MAX_SERVO_DELAY_MS: f64 = 1000.0;

impl Perturbation {
    /// The nominal scene.
    pub const NONE: Self = Self {
        link_mass_scale: 1.0,
        tool_mass_scale: 1.0,
        friction_scale: 1.0,
        servo_delay_ms: 0.0,
        tip_noise_mm: 0.0,
        seed: 0,
    };

    /// Whether this is the nominal scene.
    pub fn is_none(&self) -> bool {
        self.link_mass_scale == 1.0
            && self.tool_mass_scale == 1.0
            && self.friction_scale == 1.0
            && self.servo_delay_ms == 0.0
            && self.tip_noise_mm == 0.0
    }

    /// Checks every field: scales finite and above 0, delay in [0, 1000] ms, noise finite and
    /// at least 0. The message names the field.
    pub fn validate(&self, what: &str) -> Result<(), InvalidValue> {
        for (field, value) in [
            ("link_mass_scale", self.link_mass_scale),
            ("tool_mass_scale", self.tool_mass_scale),
            ("friction_scale", self.friction_scale),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(InvalidValue(format!(
                    "{what}.{field} must be a finite factor above 0, got {value}"
                )));
            }
        }
        if !(0.0..=MAX_SERVO_DELAY_MS).contains(&self.servo_delay_ms) {
            return Err(InvalidValue(format!(
                "{what}.servo_delay_ms must lie in [0, {MAX_SERVO_DELAY_MS}], got {}",
                self.servo_delay_ms
            )));
        }
        if !(self.tip_noise_mm.is_finite() && self.tip_noise_mm >= 0.0) {
            return Err(InvalidValue(format!(
                "{what}.tip_noise_mm must be finite and at least 0, got {}",
                self.tip_noise_mm
            )));
        }
        Ok(())
    }

    /// A short name: `nominal`, or the fields that differ from it (`mass x1.2`, `delay 5 ms`).
    pub fn name(&self) -> String {
        let mut parts = Vec::new();
        if self.link_mass_scale != 1.0 {
            parts.push(format!("mass x{}", self.link_mass_scale));
        }
        if self.tool_mass_scale != 1.0 {
            parts.push(format!("tool mass x{}", self.tool_mass_scale));
        }
        if self.friction_scale != 1.0 {
            parts.push(format!("friction x{}", self.friction_scale));
        }
        if self.servo_delay_ms != 0.0 {
            parts.push(format!("delay {} ms", self.servo_delay_ms));
        }
        if self.tip_noise_mm != 0.0 {
            parts.push(format!("tip noise {} mm", self.tip_noise_mm));
        }
        if parts.is_empty() {
            "nominal".into()
        } else {
            parts.join(", ")
        }
    }

    /// Scales the arm's link masses, the tool's mass and every collider's friction of a built
    /// scene.
    pub fn apply(&self, world: &mut World) {
        type Real = rapier3d::math::Real;
        let physics = &mut world.physics;
        // a tool is a bar collider with its own mass, or links whose bodies carry it
        let tool_bodies: Vec<_> = world
            .arm
            .tool
            .iter()
            .filter_map(|c| physics.colliders.get(*c))
            .filter(|c| c.mass() == 0.0)
            .filter_map(|c| c.parent())
            .collect();
        for body in world.arm.bodies.values() {
            let mut scale = self.link_mass_scale;
            if tool_bodies.contains(body) {
                scale *= self.tool_mass_scale;
            }
            if scale == 1.0 {
                continue;
            }
            let Some(rb) = physics.bodies.get_mut(*body) else {
                continue;
            };
            // a body just inserted has its mass folded in at the first step: do it now; what
            // the body carries beyond its colliders' own mass is the description's inertial
            rb.recompute_mass_properties_from_colliders(&physics.colliders);
            let colliders = rb
                .colliders()
                .iter()
                .filter_map(|c| physics.colliders.get(*c))
                .map(|c| {
                    let pose = c.position_wrt_parent().copied().unwrap_or_default();
                    c.mass_properties().transform_by(&pose)
                })
                .fold(rapier3d::prelude::MassProperties::default(), |a, b| a + b);
            let mut own = rb.mass_properties().local_mprops - colliders;
            let mass = own.mass();
            if mass > 0.0 {
                own.set_mass(mass * scale as Real, true);
                rb.set_additional_mass_properties(own, true);
            }
        }
        if self.tool_mass_scale != 1.0 {
            for handle in &world.arm.tool {
                if let Some(collider) = physics.colliders.get_mut(*handle)
                    && collider.mass() > 0.0
                {
                    let mass = collider.mass();
                    collider.set_mass(mass * self.tool_mass_scale as Real);
                }
            }
        }
        if self.friction_scale != 1.0 {
            for (_, collider) in physics.colliders.iter_mut() {
                let friction = collider.friction();
                collider.set_friction(friction * self.friction_scale as Real);
            }
        }
    }

    /// What the controller sees of this perturbation: the servo delay in steps of `dt` and
    /// the seeded tip noise.
    pub fn control(&self, dt: f64) -> ControlFaults {
        ControlFaults {
            delay_steps: (self.servo_delay_ms * 1e-3 / dt).round() as usize,
            queue: VecDeque::new(),
            noise: (self.tip_noise_mm > 0.0).then(|| {
                (
                    Normal::new(0.0, self.tip_noise_mm * 1e-3)
                        .expect("validated: finite and above 0"),
                    rand_chacha::ChaCha8Rng::seed_from_u64(self.seed),
                )
            }),
        }
    }
}

/// The controller-side part of a [`Perturbation`]: delayed servo targets and noisy tip targets.
#[derive(Clone, Debug, Default)]
pub struct ControlFaults {
    delay_steps: usize,
    queue: VecDeque<(DVector<f64>, DVector<f64>)>,
    noise: Option<(Normal<f64>, rand_chacha::ChaCha8Rng)>,
}

impl ControlFaults {
    /// The tip target's displacement this tick (m).
    pub fn tip_noise(&mut self) -> Vector3<f64> {
        match &mut self.noise {
            Some((normal, rng)) => Vector3::from_fn(|_, _| normal.sample(rng)),
            None => Vector3::zeros(),
        }
    }

    /// Servo targets (positions, velocities) computed now in, the ones the servos receive now
    /// out: those of `delay_steps` ticks ago (the first ones until the line fills).
    pub fn delay(
        &mut self,
        targets: DVector<f64>,
        velocities: DVector<f64>,
    ) -> (DVector<f64>, DVector<f64>) {
        if self.delay_steps == 0 {
            return (targets, velocities);
        }
        if self.queue.is_empty() {
            // before the first command arrives the servos hold the first target
            for _ in 0..self.delay_steps {
                self.queue
                    .push_back((targets.clone(), DVector::zeros(velocities.len())));
            }
        }
        self.queue.push_back((targets, velocities));
        self.queue
            .pop_front()
            .expect("the line holds delay_steps + 1 commands")
    }
}

/// The declared perturbations of `regress --perturb`: link masses -50 %, -20 %, +20 % and
/// +50 %, the tool's mass doubled (a payload), friction x0.5 and x1.5, a servo delay of 2 and
/// of 5 ms, tip-target noise of 0.2 mm.
pub fn declared(seed: u64) -> Vec<Perturbation> {
    let p = |f: &dyn Fn(&mut Perturbation)| {
        let mut q = Perturbation {
            seed,
            ..Perturbation::NONE
        };
        f(&mut q);
        q
    };
    vec![
        p(&|q| q.link_mass_scale = 0.5),
        p(&|q| q.link_mass_scale = 0.8),
        p(&|q| q.link_mass_scale = 1.2),
        p(&|q| q.link_mass_scale = 1.5),
        p(&|q| q.tool_mass_scale = 2.0),
        p(&|q| q.friction_scale = 0.5),
        p(&|q| q.friction_scale = 1.5),
        p(&|q| q.servo_delay_ms = 2.0),
        p(&|q| q.servo_delay_ms = 5.0),
        p(&|q| q.tip_noise_mm = 0.2),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delay_hands_on_the_targets_of_earlier_ticks() {
        let mut faults = Perturbation {
            servo_delay_ms: 2.0,
            ..Perturbation::NONE
        }
        .control(1e-3);
        let v = |x: f64| DVector::from_element(1, x);
        let received: Vec<f64> = (1..=5)
            .map(|k| faults.delay(v(k as f64), v(0.0)).0[0])
            .collect();
        assert_eq!(received, [1.0, 1.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn bad_fields_are_named() {
        let bad = Perturbation {
            friction_scale: f64::NAN,
            ..Perturbation::NONE
        };
        assert!(
            bad.validate("perturbation")
                .unwrap_err()
                .0
                .contains("friction_scale")
        );
        let bad = Perturbation {
            servo_delay_ms: -1.0,
            ..Perturbation::NONE
        };
        assert!(
            bad.validate("perturbation")
                .unwrap_err()
                .0
                .contains("servo_delay_ms")
        );
        assert_eq!(Perturbation::NONE.name(), "nominal");
        assert_eq!(declared(0).len(), 10);
    }
}

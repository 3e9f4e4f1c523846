//! Before any run: is every place a scene needs the tool at reachable, and does every object
//! stand clear of the arm's base? A scenario that fails is refused with the field named,
//! instead of being run and reported as an outcome.
//!
//! Reach is decided by the same IK a run uses to place the arm (from the home posture, the
//! task's tool orientation); the base is the horizontal extent of the colliders of the links
//! that rest on the table, taken from the loaded robot.

use crate::error::OutOfReach;
use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion};

use crate::arm::ArmModel;
use crate::ik::{self, IkOptions};
use crate::world::{World, groups};

/// The arm as the pre-check sees it.
pub struct Workspace {
    model: ArmModel,
    home: DVector<f64>,
    /// Radius (m) about the base's vertical axis that the base links occupy.
    pub base_radius: f64,
    base: Point3<f64>,
}

impl Workspace {
    /// The workspace of the arm in `world`, with `home` as IK's start and posture.
    pub fn of(world: &World, home: &DVector<f64>) -> Self {
        let base = Point3::from(world.model.base.translation.vector);
        let mut base_radius: f64 = 0.0;
        for (_, collider) in world.physics.colliders.iter() {
            if collider.collision_groups() != groups::of(groups::BASE) {
                continue;
            }
            let aabb = collider.compute_aabb();
            for x in [aabb.mins.x, aabb.maxs.x] {
                for y in [aabb.mins.y, aabb.maxs.y] {
                    let r = ((x as f64 - base.x).powi(2) + (y as f64 - base.y).powi(2)).sqrt();
                    base_radius = base_radius.max(r);
                }
            }
        }
        Self {
            model: world.model.clone(),
            home: home.clone(),
            base_radius,
            base,
        }
    }

    /// `Err` with the IK's remaining error (mm) when the tool cannot be placed at `point` with
    /// `orientation`.
    pub fn reach(
        &self,
        point: [f64; 3],
        orientation: UnitQuaternion<f64>,
    ) -> Result<(), OutOfReach> {
        let pose =
            Isometry3::from_parts(Translation3::new(point[0], point[1], point[2]), orientation);
        let options = IkOptions {
            max_iters: 400,
            ..IkOptions::default()
        };
        let solution = ik::solve(&self.model, &pose, &self.home, &self.home, &options);
        if solution.reached {
            Ok(())
        } else {
            Err(OutOfReach(format!(
                "{point:?} is out of the arm's reach with the task's tool orientation (IK misses \
                 it by {:.1} mm)",
                solution.position_error * 1e3
            )))
        }
    }

    /// `Err` when an object centred at `centre` (m, horizontal) reaching `half_extent` from it
    /// overlaps the arm's base.
    pub fn clear_of_base(&self, centre: [f64; 2], half_extent: f64) -> Result<(), OutOfReach> {
        let distance =
            ((centre[0] - self.base.x).powi(2) + (centre[1] - self.base.y).powi(2)).sqrt();
        if distance - half_extent < self.base_radius {
            Err(OutOfReach(format!(
                "{centre:?} puts the object inside the arm's base (its edge {:.0} mm from the \
                 base axis; the base occupies {:.0} mm)",
                (distance - half_extent) * 1e3,
                self.base_radius * 1e3
            )))
        } else {
            Ok(())
        }
    }
}

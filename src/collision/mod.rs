//! Collision of particles with the static scene model (METHOD.md section 3).
//!
//! Why it exists: floodsph uses no boundary particles; after each drift the solver hands the
//! particles to a [`Collider`], which keeps every particle on the fluid's side of the model and
//! inside the domain. Two methods implement it: the distance method (4.2, through the
//! nearest-face grid) and the intersection method (4.1, segment against a BVH of triangles).

use crate::geometry::Vec3;

/// What a collision pass did, for the run's statistics.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct CollisionStats {
    /// Particles whose velocity or position the pass changed.
    pub corrected: usize,
}

/// Keeps particles out of the model after the solver moved them from `old_positions` to
/// `positions` in `dt` seconds. Implementations correct `positions` and `velocities` in place and
/// must be deterministic whatever the thread count.
pub trait Collider: Sync {
    fn resolve(
        &self,
        old_positions: &[Vec3],
        positions: &mut [Vec3],
        velocities: &mut [Vec3],
        dt: f64,
    ) -> CollisionStats;
}

/// No model: the fluid is only bounded by the domain box.
pub struct NoCollider;

impl Collider for NoCollider {
    fn resolve(&self, _: &[Vec3], _: &mut [Vec3], _: &mut [Vec3], _: f64) -> CollisionStats {
        CollisionStats::default()
    }
}

//! Collision of particles with the static scene model (METHOD.md section 3).
//!
//! Why it exists: floodsph uses no boundary particles; after each drift the solver hands the
//! particles to a [`Collider`], which keeps every particle on the fluid's side of the model.
//! Two methods implement it:
//! - [`distance::DistanceCollider`], the distance method (METHOD.md 4.2, Eq 20), over any
//!   [`SurfaceField`](crate::geometry::SurfaceField) (the nearest-face grid in production);
//! - [`intersection::IntersectionCollider`], the intersection method (4.1, Eq 19): the segment
//!   `x(t) → x(t+Δt)` against a BVH of the triangles ([`crate::bvh`]).
//!
//! # Which side the fluid is on
//! The model is a static triangle mesh whose faces are wound so that their normals point
//! *outward* (the convention of [`SurfaceQuery`](crate::geometry::SurfaceQuery): signed distance
//! positive where the normals point). [`FluidSide`] says where the water is:
//! - [`FluidSide::Inside`]: a container (the box tank). The fluid is where the signed distance is
//!   negative, behind the outward normals.
//! - [`FluidSide::Outside`]: obstacles the water flows around (a city on its ground plane). The
//!   fluid is where the signed distance is positive.
//!
//! Internally both colliders flip the normal so that **`n` always points into the fluid** and the
//! "fluid distance" (signed distance as seen from the fluid) is positive on the fluid's side; the
//! equations of METHOD.md are then written once for both cases.
//!
//! # The domain
//! Colliders handle the model only. The solver removes particles that leave the domain box;
//! [`domain::DomainBox`] gives it the deterministic test for that.
//!
//! Not here: moving obstacles, friction models beyond the restitution of Eqs 19–20, two-way
//! coupling (the model never moves).

pub mod distance;
pub mod domain;
pub mod intersection;
pub mod shapes;

use crate::cli::{Classify, ExitKind};
use crate::geometry::Vec3;

pub use distance::{DistanceCollider, DistanceConfig};
pub use domain::DomainBox;
pub use intersection::{IntersectionCollider, IntersectionConfig};

/// Where the fluid is with respect to the model's outward face normals (scene names:
/// `"outside"`, `"inside"`).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FluidSide {
    /// Fluid where the outward normals point (obstacles: a city, its ground plane).
    Outside,
    /// Fluid behind the outward normals (a container: the box tank).
    Inside,
}

impl FluidSide {
    /// The normal turned to point into the fluid.
    #[inline]
    pub fn fluid_normal(self, outward: Vec3) -> Vec3 {
        match self {
            FluidSide::Outside => outward,
            FluidSide::Inside => -outward,
        }
    }

    /// The signed distance as seen from the fluid: positive on the fluid's side, m.
    #[inline]
    pub fn fluid_distance(self, signed_distance: f64) -> f64 {
        match self {
            FluidSide::Outside => signed_distance,
            FluidSide::Inside => -signed_distance,
        }
    }
}

/// What a collision pass did, for the run's statistics. Counts are integers, so their parallel
/// sum is the same at any thread count.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct CollisionStats {
    /// Particles whose velocity or position the pass changed.
    pub corrected: usize,
    /// Particles whose velocity was reflected (Eq 19, or the distance method's reflection).
    pub reflected: usize,
    /// Particles that received the distance method's push-out (Eq 20).
    pub pushed_out: usize,
    /// Particles moved back to the fluid side (intersection point, or projection onto the
    /// closest point after crossing a wall or ending behind the surface).
    pub projected: usize,
    /// Particles whose step crossed the surface (caught on the segment, e.g. a thin wall).
    pub crossings: usize,
    /// Particles whose bounded correction loop ran out (left at the last safe point found).
    pub unresolved: usize,
}

impl std::ops::Add for CollisionStats {
    type Output = CollisionStats;
    fn add(self, o: CollisionStats) -> CollisionStats {
        CollisionStats {
            corrected: self.corrected + o.corrected,
            reflected: self.reflected + o.reflected,
            pushed_out: self.pushed_out + o.pushed_out,
            projected: self.projected + o.projected,
            crossings: self.crossings + o.crossings,
            unresolved: self.unresolved + o.unresolved,
        }
    }
}

/// What happened to one particle (summed into [`CollisionStats`]).
#[derive(Copy, Clone, Debug, Default)]
pub(crate) struct Outcome {
    pub reflected: bool,
    pub pushed_out: bool,
    pub projected: bool,
    pub crossing: bool,
    pub unresolved: bool,
}

impl Outcome {
    pub(crate) fn stats(self) -> CollisionStats {
        let b = |x: bool| x as usize;
        CollisionStats {
            corrected: b(self.reflected || self.pushed_out || self.projected),
            reflected: b(self.reflected),
            pushed_out: b(self.pushed_out),
            projected: b(self.projected),
            crossings: b(self.crossing),
            unresolved: b(self.unresolved),
        }
    }
}

/// Runs `one(old, &mut x, &mut v)` on every particle in parallel and sums the outcomes. Each
/// particle is independent, and the sum is over integers: deterministic at any thread count.
pub(crate) fn resolve_each<F>(
    old_positions: &[Vec3],
    positions: &mut [Vec3],
    velocities: &mut [Vec3],
    one: F,
) -> CollisionStats
where
    F: Fn(&Vec3, &mut Vec3, &mut Vec3) -> Outcome + Sync,
{
    use rayon::prelude::*;
    assert_eq!(
        old_positions.len(),
        positions.len(),
        "old/new positions differ in length"
    );
    assert_eq!(
        positions.len(),
        velocities.len(),
        "positions/velocities differ in length"
    );
    positions
        .par_iter_mut()
        .zip(velocities.par_iter_mut())
        .zip(old_positions.par_iter())
        .with_min_len(256)
        .map(|((x, v), x0)| one(x0, x, v).stats())
        .reduce(CollisionStats::default, |a, b| a + b)
}

/// Reflects the normal component of `v` about the fluid normal `n` (unit) when it points into the
/// surface: `v ← v − (1 + factor)(v·n) n`. Returns whether it changed `v`.
#[inline]
pub(crate) fn reflect_into(v: &mut Vec3, n: &Vec3, factor: f64) -> bool {
    let vn = v.dot(n);
    if vn < 0.0 {
        *v -= (1.0 + factor) * vn * n;
        true
    } else {
        false
    }
}

/// A collider built from bad parameters or a bad mesh.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CollisionError {
    #[error("collision parameter `{name}` is {value}; expected {expected}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("building the collision mesh")]
    Mesh(#[from] crate::bvh::BvhError),
}

impl Classify for CollisionError {
    fn exit_kind(&self) -> ExitKind {
        ExitKind::BadInput
    }
}

pub(crate) fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), CollisionError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(CollisionError::InvalidParameter {
            name,
            value,
            expected,
        })
    }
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

    /// The wall model the solver's density and force passes add to their sums; `None` (the
    /// paper's methods) adds nothing.
    fn walls(&self) -> Option<&dyn crate::walls::WallModel> {
        None
    }
}

/// No model: the fluid is only bounded by the domain box.
pub struct NoCollider;

impl Collider for NoCollider {
    fn resolve(&self, _: &[Vec3], _: &mut [Vec3], _: &mut [Vec3], _: f64) -> CollisionStats {
        CollisionStats::default()
    }
}

//! The distance method of collision (METHOD.md 4.2, Eq 20), made robust against tunnelling.
//!
//! Why it exists: it is the paper's fast method: one distance query per particle (the
//! nearest-face grid, through any [`SurfaceField`]) instead of a segment–mesh intersection.
//!
//! # Response (per particle, after the drift), with `n` the normal pointing into the fluid and
//! `dist` the distance to the surface on the fluid side
//! 1. **Crossing** (tunnelling through a wall thinner than the step, or into a solid): the step
//!    `x_old → x_new` is sphere-traced through the field (each query's distance is a ball free of
//!    surface, less `field_tolerance` for an inexact field; `None` means at least `d` free, which
//!    requires the field's band to be `≥ d`). A contact is a point within `ε/2` (+ the field
//!    tolerance) of the surface where the step moves into it and ends behind the contact face's
//!    plane. Then the particle is put back at that contact, `x = closest_point + ε n`, and its
//!    normal velocity reflected (step 3's rule). If 64 trace steps do not settle it (a step
//!    grazing a surface), the last contact's tangent plane decides. The trace only runs when the
//!    step is longer than the (trusted) distance at the new position: otherwise no surface can
//!    lie on the segment, and a typical step costs one query.
//! 2. **Wrong side** (fluid distance < 0 at the end, e.g. a particle that started inside): it is
//!    projected to `closest_point + ε n` and its normal velocity reflected; repeated at most 4
//!    times (a concave corner may need two or three projections).
//! 3. **Eq 20 and Fig 1**, when `dist < d`:
//!    - if `v·n < 0` (moving towards the surface) the velocity is reflected with a larger angle of
//!      reflection than of incidence (Fig 1): the normal component is reversed and scaled by the
//!      restitution `c_R`, the tangential one kept: `v ← v − (1 + c_R)(v·n) n`. With `c_R < 1`
//!      the outgoing direction is flatter than the incoming one (`tan φ_r = tan φ_i / c_R`), which
//!      is the paper's `φ_r > φ_i`; this is also Eq 19 at zero penetration, so both methods share
//!      one restitution constant;
//!    - then the push-out of Eq 20 for every particle closer than `d` (moving in or out: the
//!      paper adds it to fight creeping under gravity and pressure), applied as an acceleration:
//!      `v ← v + c (2d − dist) n Δt`.
//!
//! # Units of the push-out gain `c`: 1/s², a spring, not a per-pass kick
//! Read literally, Eq 20 adds `c (2d − dist)` to the velocity once per pass, so its implied
//! acceleration `c (2d − dist)/Δt` grows as the step shrinks: measured here, a fluid block whose
//! bottom layer starts at `d/4` from the floor (every lattice block standing on a wall does)
//! is thrown off it at several m/s within a few hundred steps of 0.4 ms, and a dam break's front
//! ran twice as fast as the experiments. floodsph therefore multiplies the push-out by `Δt`: `c`
//! is the stiffness of a spring per unit mass, in 1/s², the result is the same at any time step
//! (the adaptive stepping changes Δt every step), and the paper's per-pass form is `c_paper =
//! c Δt`.
//!
//! Default `c = 2 g / d`: at the band's edge the spring holds a particle against gravity
//! (`c d = 2g` at `dist = d`), no more. Stiffer springs squeeze the fluid: measured in
//! `tests/simulate_physics.rs`, `c = 2 g (1 + H/h) / d` (meant to hold a column's bottom layer
//! against its pressure) raised a 0.4 m hydrostatic column to 9–14 kPa (ρ g H = 3.9 kPa) and
//! ran a dam-break front 70 % faster than the experiments; `2 g / d` gives a pressure gradient
//! within 5 % of ρ g and a front within the experiments' spread. Its period `2π/√c` (57 ms at
//! d = 4 cm) is resolved by any stable SPH step. [`DistanceConfig::for_support_radius`] uses it
//! with `d = h`.
//! Whatever `c`, the projection of step 2 guarantees that no particle leaks.
//!
//! Not here: the nearest-face grid itself (another module implements [`SurfaceField`]).

use super::{check, reflect_into, resolve_each, Collider, CollisionError, CollisionStats};
use super::{FluidSide, Outcome};
use crate::geometry::{SurfaceField, SurfaceQuery, Vec3};

/// Sphere-tracing steps per particle before the conservative fallback (tangent-plane test).
const MAX_TRACE: usize = 64;
/// Projections onto the closest point per particle (concave corners need up to three).
const MAX_PROJECT: usize = 4;

/// Parameters of the distance method.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct DistanceConfig {
    /// `d`, m: the band in which particles are reflected and pushed out (paper: `d = h`).
    pub collision_distance: f64,
    /// `c_R`, in [0, 1]: normal-velocity restitution of the reflection (paper's 0.45).
    pub restitution: f64,
    /// `c`, 1/s²: stiffness of the push-out spring, Eq 20 × Δt (see the module docs).
    pub push_out_gain: f64,
    /// `ε`, m: how far on the fluid side a projected particle is put, in (0, d).
    pub surface_offset: f64,
    /// How much the field's distance may exceed the true distance to the surface, m: 0 for an
    /// exact field (the [`SurfaceQuery`] contract); a field that answers with the distance to a
    /// face that is only *near*-nearest (e.g. one face stored per grid cell) sets the bound of
    /// that error, and the crossing trace then only trusts `distance − field_tolerance`.
    pub field_tolerance: f64,
}

impl DistanceConfig {
    /// The defaults for support radius `h`: `d = h`, `c_R = 0.45`, `c = 0.1 √(9.81 / h)`,
    /// `ε = 10⁻³ h`.
    pub fn for_support_radius(h: f64) -> Self {
        DistanceConfig {
            collision_distance: h,
            restitution: 0.45,
            push_out_gain: 2.0 * 9.81 / h,
            surface_offset: 1e-3 * h,
            field_tolerance: 0.0,
        }
    }

    pub fn validate(&self) -> Result<(), CollisionError> {
        let d = self.collision_distance;
        check("collision_distance", d, d > 0.0, "a positive length in m")?;
        let r = self.restitution;
        check("restitution", r, (0.0..=1.0).contains(&r), "in [0, 1]")?;
        let c = self.push_out_gain;
        check(
            "push_out_gain",
            c,
            c >= 0.0,
            "a non-negative stiffness in 1/s²",
        )?;
        let e = self.surface_offset;
        check(
            "surface_offset",
            e,
            e > 0.0 && e < d,
            "a positive length below collision_distance",
        )?;
        let f = self.field_tolerance;
        check("field_tolerance", f, f >= 0.0, "a non-negative length in m")
    }
}

/// The distance method over a surface field (the nearest-face grid, or an analytic field).
pub struct DistanceCollider<'a, F: SurfaceField> {
    field: &'a F,
    side: FluidSide,
    config: DistanceConfig,
}

impl<'a, F: SurfaceField> DistanceCollider<'a, F> {
    /// The field must answer (not `None`) everywhere within `config.collision_distance` of the
    /// surface: its band must be at least `d`.
    pub fn new(
        field: &'a F,
        side: FluidSide,
        config: DistanceConfig,
    ) -> Result<Self, CollisionError> {
        config.validate()?;
        Ok(DistanceCollider {
            field,
            side,
            config,
        })
    }

    pub fn config(&self) -> &DistanceConfig {
        &self.config
    }

    /// Fluid normal and fluid distance of a query.
    #[inline]
    fn oriented(&self, q: &SurfaceQuery) -> (Vec3, f64) {
        (
            self.side.fluid_normal(q.normal),
            self.side.fluid_distance(q.signed_distance),
        )
    }

    /// First contact of the segment `a → b` with the surface while moving into it, by sphere
    /// tracing: `Some(query at the contact)`.
    fn trace(&self, a: &Vec3, b: &Vec3) -> Option<SurfaceQuery> {
        let seg = b - a;
        let len = seg.norm();
        let dir = seg / len;
        let tol = 0.5 * self.config.surface_offset;
        let near = tol + self.config.field_tolerance;
        let mut s = 0.0;
        let mut last = None;
        for _ in 0..MAX_TRACE {
            let p = a + dir * s;
            match self.field.query(&p) {
                None => s += self.config.collision_distance,
                Some(q) => {
                    let (n, fd) = self.oriented(&q);
                    let entering = q.distance <= near
                        && dir.dot(&n) < 0.0
                        && (b - q.closest_point).dot(&n) < 0.0;
                    if fd < 0.0 || entering {
                        return Some(q);
                    }
                    s += (q.distance - self.config.field_tolerance).max(tol);
                    last = Some(q);
                }
            }
            if s >= len {
                return None;
            }
        }
        // Budget spent (grazing a surface): conservative test against the last tangent plane.
        let q = last?;
        let (n, _) = self.oriented(&q);
        ((b - q.closest_point).dot(&n) < 0.0).then_some(q)
    }

    /// Steps 1 and 2 of the response (crossing, wrong side): the particle ends on the fluid's
    /// side. Returns the outcome and the query at the final position, `None` in the query when
    /// the projections did not settle (`unresolved`) or the particle is beyond the band.
    fn guard_one(&self, x0: &Vec3, x: &mut Vec3, v: &mut Vec3) -> (Outcome, Option<SurfaceQuery>) {
        let cfg = &self.config;
        let mut out = Outcome::default();
        let mut q = self.field.query(x);
        let len = (*x - x0).norm();
        // A surface point on the segment is within `len` of the new position.
        let free = q.map_or(cfg.collision_distance, |q| q.distance - cfg.field_tolerance);
        if len > 0.0 && len >= free {
            if let Some(c) = self.trace(x0, x) {
                let (n, _) = self.oriented(&c);
                *x = c.closest_point + cfg.surface_offset * n;
                reflect_into(v, &n, cfg.restitution);
                out.crossing = true;
                out.projected = true;
                q = self.field.query(x);
            }
        }
        for _ in 0..MAX_PROJECT {
            let Some(qq) = q else {
                return (out, None);
            };
            let (n, fd) = self.oriented(&qq);
            if fd >= 0.0 {
                return (out, Some(qq));
            }
            *x = qq.closest_point + cfg.surface_offset * n;
            reflect_into(v, &n, cfg.restitution);
            out.projected = true;
            q = self.field.query(x);
        }
        // Four projections without a check after the last: left where the last one put it.
        out.unresolved = true;
        (out, None)
    }

    fn resolve_one(&self, x0: &Vec3, x: &mut Vec3, v: &mut Vec3, dt: f64) -> Outcome {
        let cfg = &self.config;
        let (mut out, q) = self.guard_one(x0, x, v);
        if let Some(qq) = q {
            let (n, fd) = self.oriented(&qq);
            if fd < cfg.collision_distance {
                out.reflected |= reflect_into(v, &n, cfg.restitution);
                *v += cfg.push_out_gain * (2.0 * cfg.collision_distance - fd) * dt * n;
                out.pushed_out = cfg.push_out_gain > 0.0;
            }
        }
        out
    }

    /// Only steps 1 and 2 (no reflection or push-out in the band): the last safety net of a wall
    /// model whose forces keep the fluid off the walls.
    pub fn guard(
        &self,
        old_positions: &[Vec3],
        positions: &mut [Vec3],
        velocities: &mut [Vec3],
    ) -> CollisionStats {
        resolve_each(old_positions, positions, velocities, |x0, x, v| {
            self.guard_one(x0, x, v).0
        })
    }
}

impl<F: SurfaceField> Collider for DistanceCollider<'_, F> {
    fn resolve(
        &self,
        old_positions: &[Vec3],
        positions: &mut [Vec3],
        velocities: &mut [Vec3],
        dt: f64,
    ) -> CollisionStats {
        resolve_each(old_positions, positions, velocities, |x0, x, v| {
            self.resolve_one(x0, x, v, dt)
        })
    }
}

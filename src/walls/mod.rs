//! Walls that are part of the SPH sums: the interface between a wall model and the solver's
//! density and force passes.
//!
//! Why it exists: the paper's two collision methods (METHOD.md 3) act on positions and
//! velocities after the drift and leave the sums alone; a wall model that carries pressure must
//! add the wall's share to each particle's density (Eq 4) and force (Eqs 14, 15). The solver
//! asks its [`Collider`](crate::collision::Collider) for a [`WallModel`]; the paper's methods
//! answer `None` and the passes add nothing, at no cost. [`bender2019`] is the model built on the
//! grid's boundary volume maps.
//!
//! The solver's passes (in this module, so that every wall model shares them):
//! 1. [`WallModel::sample`] after the neighbour search: the boundary fields of the solid
//!    ([`WallFields`]) at every particle within reach of a wall, in ascending particle order;
//! 2. [`add_density`] after the fluid's density sum: `ρ_i += ρ0 Λ_i` and the equation of state
//!    again for those particles;
//! 3. [`add_forces`] after the fluid's forces: the wall's pressure and friction accelerations
//!    (the equations are [`bender2019`]'s), and their equal and opposite forces on the model's
//!    objects (the loads).
//!
//! What it does not do: keep particles out of the model (the collider's leak guard does), move
//! walls.

pub mod bender2019;

use crate::eos::EquationOfState;
use crate::geometry::Vec3;
use crate::volume_map::WallFields;
use rayon::prelude::*;

/// The walls near the particles at one step, as structure of arrays in ascending particle
/// order (buffers reused across steps).
#[derive(Clone, Debug, Default)]
pub struct WallSamples {
    /// The particle each sample belongs to.
    pub particle: Vec<u32>,
    /// The boundary fields of the solid at the particle (never all zero).
    pub fields: Vec<WallFields>,
    /// The model object whose face is nearest the particle (index into the model's objects).
    pub object: Vec<u32>,
    /// Whether [`WallModel::sample`] fills `distance` (a grid query per sample:
    /// only DFSPH's wall pseudo-particle needs them, WCSPH leaves this off and pays nothing).
    pub with_surface: bool,
    /// With `with_surface`: the particle's distance to the nearest surface point, m (0 for a
    /// particle in the solid; infinite where the grid has no answer).
    pub distance: Vec<f64>,
    /// Scratch of [`add_forces`]: each sample's wall acceleration, m/s².
    accelerations: Vec<Vec3>,
}

impl WallSamples {
    pub fn clear(&mut self) {
        self.particle.clear();
        self.fields.clear();
        self.object.clear();
        self.distance.clear();
    }

    pub fn len(&self) -> usize {
        self.particle.len()
    }

    pub fn is_empty(&self) -> bool {
        self.particle.is_empty()
    }
}

/// A wall model the solver's passes add to their sums.
pub trait WallModel: Sync {
    /// Fills `samples` (cleared first) with every particle within reach of a wall, with the
    /// nearest surface point's distance when `samples.with_surface` asks.
    fn sample(&self, positions: &[Vec3], samples: &mut WallSamples);

    /// How many objects the loads are reported for (at least 1: the whole model).
    fn object_count(&self) -> usize;

    /// The wall friction in [0, 1]: 1 no-slip (the wall's viscous term on the whole velocity),
    /// 0 free slip (on the normal part only).
    fn friction(&self) -> f64;
}

/// What the force pass needs of the fluid.
pub struct FluidState<'a> {
    pub rest_density: f64,
    pub particle_mass: f64,
    /// μ, Pa·s.
    pub viscosity: f64,
    /// g, m/s².
    pub gravity: Vec3,
    pub density: &'a [f64],
    pub pressure: &'a [f64],
    pub velocity: &'a [Vec3],
    /// The solver's kernel gradient corrections, applied to the walls' pressure too (when on).
    pub correction: Option<&'a [nalgebra::Matrix3<f64>]>,
}

/// Step 2 of the module doc: the wall's share of the density, and the pressure again.
pub fn add_density(
    samples: &WallSamples,
    rest_density: f64,
    equation_of_state: &EquationOfState,
    density: &mut [f64],
    pressure: &mut [f64],
) {
    for (&i, fields) in samples.particle.iter().zip(&samples.fields) {
        let i = i as usize;
        density[i] += bender2019::density(fields, rest_density);
        pressure[i] = equation_of_state.pressure(density[i], rest_density);
    }
}

/// With the continuity equation, in place of step 2: the walls' term of `dρ/dt` for the samples
/// of the last force pass (the particles have not moved since).
pub fn add_density_rates(
    samples: &WallSamples,
    rest_density: f64,
    velocity: &[Vec3],
    rates: &mut [f64],
) {
    for (&i, fields) in samples.particle.iter().zip(&samples.fields) {
        let i = i as usize;
        rates[i] += bender2019::density_rate(fields, velocity[i], rest_density);
    }
}

/// Step 3 of the module doc: adds the wall accelerations to `acceleration` and the forces on
/// the model to `loads` (N, one per object; cleared and sized here). Deterministic: each
/// sample's acceleration is computed on its own, the sums run in sample order.
pub fn add_forces(
    samples: &mut WallSamples,
    friction: f64,
    fluid: &FluidState,
    acceleration: &mut [Vec3],
    loads: &mut Vec<Vec3>,
    objects: usize,
) {
    let mut scratch = std::mem::take(&mut samples.accelerations);
    samples
        .particle
        .par_iter()
        .zip(samples.fields.par_iter())
        .map(|(&i, fields)| bender2019::acceleration(fields, i as usize, friction, fluid))
        .collect_into_vec(&mut scratch);
    loads.clear();
    loads.resize(objects.max(1), Vec3::zeros());
    for ((&i, &object), a) in samples.particle.iter().zip(&samples.object).zip(&scratch) {
        acceleration[i as usize] += a;
        loads[object as usize] -= a * fluid.particle_mass;
    }
    samples.accelerations = scratch;
}

/// Per particle of `particles`, the object of its sample and the sample's wall acceleration
/// of the last [`add_forces`] (`u32::MAX` and zero for a particle without a sample).
pub fn terms_per_particle(samples: &WallSamples, particles: usize, terms: &mut Vec<(u32, Vec3)>) {
    terms.clear();
    terms.resize(particles, (u32::MAX, Vec3::zeros()));
    for ((&i, &object), a) in samples
        .particle
        .iter()
        .zip(&samples.object)
        .zip(&samples.accelerations)
    {
        terms[i as usize] = (object, *a);
    }
}

//! The SPH solver: one leap-frog step of the weakly compressible fluid (METHOD.md sections 1
//! and 2).
//!
//! What it does, per [`Solver::step`] (kick-drift-kick leap-frog, valid with a step that changes
//! between steps):
//! 1. `v += a dt/2` with the accelerations of the previous step;
//! 2. `x_old = x; x += v dt`; the [`Collider`] corrects `x` and `v` (METHOD.md section 3);
//! 3. particles outside the domain box (or with a non-finite position) are removed and counted;
//! 4. neighbour search by the chosen [`NeighbourMethod`]; with cell indexing the particles are
//!    permuted into cell order (`Particles::permute`) for memory locality;
//! 5. density, pressure and accelerations (`muller2003.rs`);
//! 6. `v += a dt/2`.
//!
//! [`Solver::next_dt`] picks the next step from the state (`timestep.rs`).
//!
//! On a rank of a distributed run ([`Solver::step_with_halo`], `crate::distributed`), the
//! [`Halo`]'s exchange runs between 3 and 4, and the other ranks' copies (ghosts) are dropped
//! after 5 (summation density) or, with the continuity density, after the next step's density
//! drift, which needs their mid-step velocities.
//!
//! Determinism: every pass is an indexed parallel map whose per-particle sums run over the
//! neighbours in ascending index; the reductions are maxima (exact in any order) or fixed-chunk
//! sums added in chunk order. The state after any number of steps is byte-identical whatever
//! the thread count (tests/sph_physics.rs).
//!
//! Artificial viscosity, measured (dam break: a 0.4 × 0.4 × 0.8 m column at s = 3 cm, 4 394
//! particles, h = 2 s, Tait c = 30 m/s, μ = 1e-3 Pa·s, in a 1.6 m tank with repulsive walls):
//! with α = 0 the flow is not stable: at t = 0.3 s the fastest particle moves at 14.6 m/s
//! (the column's free-fall scale √(2gH) is 4.0 m/s) and the rms velocity difference between
//! adjacent particles has grown from 0.6 to 3.6 m/s; with α = 0.05 the fastest particle stays
//! at 3.8–3.9 m/s until the surge hits the far wall, and the adjacent-particle velocity
//! difference stays at 0.15–0.5 m/s over 1 s. Hence the default
//! [`DEFAULT_ARTIFICIAL_VISCOSITY`] = 0.05; it is a separate parameter, 0 turns it off.
//!
//! What it does not do: boundary particles, inflow, or adding particles between steps without
//! calling [`Solver::initialise`] again.

mod bender2015;
mod halo;
mod muller2003;
mod parameters;
mod timestep;

pub use bender2015::{Solve, SolveReport, MIN_FILL};
pub use parameters::{
    lattice_cubic_gradient_scale, lattice_cubic_spline_scale, lattice_gradient_scale,
    lattice_wall_gradient_scale, lattice_wall_volume_scale, particle_mass_for_spacing,
    DensityModel, DfsphSettings, FluidParameters, SolverKind, SurfaceTension, TimeStepping,
    DEFAULT_ARTIFICIAL_VISCOSITY, DEFAULT_CFL, DEFAULT_DENSITY_TOLERANCE, DEFAULT_DFSPH_CFL,
    DEFAULT_DIVERGENCE_TOLERANCE, DEFAULT_FORCE_FACTOR, DEFAULT_MAX_ITERATIONS,
    DEFAULT_MAX_TIME_STEP, DEFAULT_MIN_TIME_STEP, DENSITY_MIN_ITERATIONS,
    DIVERGENCE_MIN_ITERATIONS,
};

use crate::cli::{Classify, ExitKind};
use crate::collision::Collider;
use crate::distributed::{Halo, Slab};
use crate::geometry::Vec3;
use crate::kernels::Kernels;
pub use crate::neighbours::NeighbourMethod;
use crate::neighbours::{NeighbourError, NeighbourSearch, CHUNK};
use crate::particles::{Particles, PermuteScratch};
use crate::walls::{WallModel, WallSamples};
use rayon::prelude::*;

/// Why a solver cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("fluid parameter {field}: expected {expected}")]
    Parameter { field: String, expected: String },
    #[error("neighbour search")]
    Neighbours(#[source] NeighbourError),
}

impl Classify for SolverError {
    fn exit_kind(&self) -> ExitKind {
        ExitKind::BadInput
    }
}

impl From<NeighbourError> for SolverError {
    fn from(error: NeighbourError) -> Self {
        SolverError::Neighbours(error)
    }
}

/// What one step did.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Particles removed for leaving the domain box in this step.
    pub removed: usize,
    /// Of those, particles whose position or velocity was not finite (a blow-up, which the
    /// driver reports rather than counting as an outflow).
    pub non_finite: usize,
    /// Particles left.
    pub particles: usize,
    /// Largest `|v|`, m/s, at the end of the step.
    pub max_speed: f64,
    /// Largest `|a|`, m/s², at the end of the step.
    pub max_acceleration: f64,
    /// Largest compression `(ρ − ρ0) / ρ0` (0 when no particle is denser than ρ0): the weakly
    /// compressible error. Density deficits are left out: a particle at a free surface or a wall
    /// lacks neighbours (no boundary particles), so its deficit measures the kernel's truncation,
    /// not the fluid's compressibility.
    pub max_compression: f64,
    /// Ordered neighbour pairs `(i, j)`, `i ≠ j` (twice the unordered pairs).
    pub neighbour_pairs: usize,
    /// `Σ ½ m |v|²`, J, at the end of the step.
    pub kinetic_energy: f64,
    /// Particles the collider corrected.
    pub collisions: usize,
    /// The DFSPH solves of the step (`None` for WCSPH).
    pub solve: Option<SolveReport>,
}

impl StepStats {
    /// Mean number of neighbours per particle.
    pub fn mean_neighbours(&self) -> f64 {
        if self.particles == 0 {
            0.0
        } else {
            self.neighbour_pairs as f64 / self.particles as f64
        }
    }
}

/// The SPH solver with its reused buffers.
pub struct Solver {
    params: FluidParameters,
    kernels: Kernels,
    search: NeighbourSearch,
    domain_min: Vec3,
    domain_max: Vec3,
    acceleration: Vec<Vec3>,
    keep: Vec<bool>,
    permute_scratch: PermuteScratch,
    energy_chunks: Vec<f64>,
    quotients: muller2003::Quotients,
    walls: WallSamples,
    /// The kernel gradient corrections of the last force pass (when on).
    corrections: Vec<muller2003::Matrix3>,
    /// Scratch: `dρ/dt` of every particle (continuity equation), kg/(m³ s).
    density_rate: Vec<f64>,
    /// The force of the fluid on each object of the model at the last force pass, N.
    loads: Vec<Vec3>,
    last: StepStats,
    /// The DFSPH solver (`None`: WCSPH). Boxed: most of its size is buffers anyway.
    dfsph: Option<Box<bender2015::Dfsph>>,
    /// With a [`Halo`]: which particles of the force pass this process owns.
    owned: Vec<bool>,
    /// The ghosts of the last force pass are still in the particles (the continuity density
    /// drifts with their velocities before the next drift drops them).
    ghosts: bool,
    /// With a [`Halo`] and walls in the sums: per particle, the object of its wall sample
    /// and the sample's acceleration (`u32::MAX` and zero without one).
    wall_terms: Vec<(u32, Vec3)>,
}

impl Solver {
    /// A solver for the fluid in the domain box (m); particles leaving it are removed.
    pub fn new(
        params: FluidParameters,
        method: NeighbourMethod,
        domain_min: Vec3,
        domain_max: Vec3,
    ) -> Result<Self, SolverError> {
        params
            .validate()
            .map_err(|(field, expected)| SolverError::Parameter { field, expected })?;
        let search = NeighbourSearch::new(method, params.support_radius, domain_min, domain_max)?;
        Ok(Solver {
            kernels: Kernels::new(params.support_radius),
            params,
            search,
            domain_min,
            domain_max,
            acceleration: Vec::new(),
            keep: Vec::new(),
            permute_scratch: PermuteScratch::default(),
            energy_chunks: Vec::new(),
            quotients: muller2003::Quotients::default(),
            walls: WallSamples::default(),
            corrections: Vec::new(),
            density_rate: Vec::new(),
            loads: Vec::new(),
            last: StepStats::default(),
            dfsph: None,
            owned: Vec::new(),
            ghosts: false,
            wall_terms: Vec::new(),
        })
    }

    /// The same solver advancing the fluid by DFSPH (`bender2015/`) with `settings`, on
    /// particles laid at `particle_spacing` (m, the CFL step's length), the CFL step's speed at
    /// least `wave_speed` (m/s: the gravity wave's over the deepest fluid, 0 for none; the
    /// module doc of `bender2015`). The pressure-gradient scale of the parameters applies to
    /// its pressure sums ([`lattice_cubic_gradient_scale`] makes them exact on the lattice);
    /// the kernel correction is not supported.
    pub fn with_dfsph(
        mut self,
        settings: DfsphSettings,
        particle_spacing: f64,
        wave_speed: f64,
    ) -> Result<Self, SolverError> {
        if self.params.kernel_correction {
            return Err(SolverError::Parameter {
                field: "kernel_correction".into(),
                expected: "off with DFSPH".into(),
            });
        }
        let h = self.params.support_radius;
        let beta = lattice_wall_volume_scale(particle_spacing, h);
        let gamma = lattice_wall_gradient_scale(particle_spacing, h);
        let scale = lattice_cubic_spline_scale(particle_spacing, h);
        // The wall pseudo-particle sits at the nearest surface point (bender2015's doc).
        self.walls.with_surface = true;
        self.dfsph = Some(Box::new(bender2015::Dfsph::new(
            settings,
            (particle_spacing, wave_speed),
            (beta, gamma, scale),
        )?));
        Ok(self)
    }

    /// The solver's kind, with its settings.
    pub fn kind(&self) -> SolverKind {
        match &self.dfsph {
            Some(dfsph) => SolverKind::Dfsph(*dfsph.settings()),
            None => SolverKind::Wcsph,
        }
    }

    /// The state a resumed DFSPH run needs besides the particles and accelerations: the solves'
    /// warm starts (empty for WCSPH).
    pub fn warm_start(&self) -> Vec<f64> {
        self.dfsph
            .as_ref()
            .map_or_else(Vec::new, |d| d.warm_start().collect())
    }

    /// Puts back [`warm_start`](Self::warm_start) after [`initialise`](Self::initialise);
    /// false, changing nothing, if it does not fit the particles.
    pub fn restore_warm_start(&mut self, values: &[f64], particles: &mut Particles) -> bool {
        match &mut self.dfsph {
            None => values.is_empty(),
            Some(dfsph) => {
                let fits = dfsph.restore_warm_start(values, particles.len());
                if fits {
                    dfsph.pressures(particles);
                }
                fits
            }
        }
    }

    pub fn parameters(&self) -> &FluidParameters {
        &self.params
    }

    pub fn method(&self) -> NeighbourMethod {
        self.search.method()
    }

    /// Removes particles outside the domain, checks the neighbour search can hold the rest
    /// (the cell-index key budget), and computes density, pressure and accelerations: the
    /// state [`step`](Self::step) starts from. Call again after adding particles.
    pub fn initialise(&mut self, particles: &mut Particles) -> Result<StepStats, SolverError> {
        self.initialise_with(particles, None)
    }

    /// [`initialise`](Self::initialise) with the walls of a wall model in the sums (the one the
    /// steps will use: `collider.walls()`).
    pub fn initialise_with(
        &mut self,
        particles: &mut Particles,
        walls: Option<&dyn WallModel>,
    ) -> Result<StepStats, SolverError> {
        let (removed, non_finite) = self.remove_outside(particles);
        self.search.reserve(particles.len())?;
        self.update(particles, walls)?;
        self.last.removed = removed;
        self.last.non_finite = non_finite;
        Ok(self.last)
    }

    /// The force of the fluid on each object of the model at the last step, N (empty without a
    /// wall model in the sums).
    pub fn wall_loads(&self) -> &[Vec3] {
        &self.loads
    }

    /// The particles within reach of a wall at the last step, and the walls' fields there.
    pub fn wall_samples(&self) -> &WallSamples {
        &self.walls
    }

    /// The accelerations of the last step, m/s², in the particles' current order.
    pub fn accelerations(&self) -> &[Vec3] {
        &self.acceleration
    }

    /// Puts back the accelerations of an interrupted run after [`initialise`](Self::initialise)
    /// (a resumed run must not recompute them: the viscous terms depend on the velocities, and
    /// the interrupted step computed them from the mid-step velocities, before its last
    /// half-kick). Returns false, changing nothing, if the count does not match the particles.
    pub fn restore_accelerations(&mut self, accelerations: &[Vec3]) -> bool {
        if accelerations.len() != self.acceleration.len() {
            return false;
        }
        self.acceleration.copy_from_slice(accelerations);
        self.last.max_acceleration = self
            .acceleration
            .par_iter()
            .map(|a| a.norm())
            .reduce(|| 0.0, f64::max);
        true
    }

    /// The next time step, s, from the state of the last step (or of `initialise`).
    pub fn next_dt(&self, stepping: &TimeStepping) -> f64 {
        if let Some(dfsph) = &self.dfsph {
            return dfsph.time_step(self.last.max_speed, self.last.max_acceleration);
        }
        timestep::time_step(
            stepping,
            &self.params,
            self.last.max_speed,
            self.last.max_acceleration,
        )
    }

    /// Advances the particles by `dt` seconds (see the module doc for the sequence).
    ///
    /// # Panics
    /// If particles were added since [`initialise`](Self::initialise) beyond what the
    /// cell-index keys can hold: call `initialise` after adding particles, it reports this as
    /// an error.
    pub fn step(
        &mut self,
        particles: &mut Particles,
        dt: f64,
        collider: &dyn Collider,
    ) -> StepStats {
        if self.dfsph.is_some() {
            return self.step_dfsph(particles, dt, collider);
        }
        self.step_in(particles, dt, collider, None)
    }

    fn step_in(
        &mut self,
        particles: &mut Particles,
        dt: f64,
        collider: &dyn Collider,
        halo: Option<&mut dyn Halo>,
    ) -> StepStats {
        let walls = collider.walls();
        if self.acceleration.len() != particles.len() {
            // Particles were added or removed by the caller: start from a consistent state.
            if let Err(error) = self.update(particles, walls) {
                panic!(
                    "{}: call Solver::initialise after adding particles",
                    crate::cli::chain(&error)
                );
            }
        }
        let half = 0.5 * dt;
        let continuity = self.params.density_model == DensityModel::Continuity;
        kick(&mut particles.velocity, &self.acceleration, half);
        if continuity {
            // The density drifts with the mid-step velocities, like the positions (on the
            // neighbour lists of the last force pass, still valid for these positions): with
            // the velocity kicked from it afterwards, the pair is velocity Verlet, stable for
            // the acoustic modes (kicking both at once is not: a column at rest without
            // density diffusion blew up within 0.13 s that way).
            self.drift_density(particles, walls, dt);
        }
        if self.ghosts {
            self.drop_ghosts(particles);
        }
        let (collision, (removed, non_finite)) = self.drift(particles, dt, collider);
        let slab = halo.map(|halo| {
            halo.exchange(particles);
            halo.slab()
        });
        if let Err(error) = self.update_forces(particles, walls, slab) {
            panic!(
                "{}: call Solver::initialise after adding particles",
                crate::cli::chain(&error)
            );
        }
        kick(&mut particles.velocity, &self.acceleration, half);
        self.measure(particles);
        self.last.removed = removed;
        self.last.non_finite = non_finite;
        self.last.collisions = collision.corrected;
        self.last
    }

    /// `x += v dt`, the collider, and the removal of particles outside the domain: what the
    /// collider did, and (removed, of which non-finite).
    fn drift(
        &mut self,
        particles: &mut Particles,
        dt: f64,
        collider: &dyn Collider,
    ) -> (crate::collision::CollisionStats, (usize, usize)) {
        // The permutation's vector scratch is free until the next neighbour search.
        let old_positions = self.permute_scratch.vectors();
        old_positions.clear();
        old_positions.extend_from_slice(&particles.position);
        particles
            .position
            .par_iter_mut()
            .zip(particles.velocity.par_iter())
            .for_each(|(x, v)| *x += v * dt);
        let collision = collider.resolve(
            old_positions,
            &mut particles.position,
            &mut particles.velocity,
            dt,
        );
        (collision, self.remove_outside(particles))
    }

    /// Neighbours, density, pressure, accelerations and the statistics.
    fn update(
        &mut self,
        particles: &mut Particles,
        walls: Option<&dyn WallModel>,
    ) -> Result<(), SolverError> {
        match self.dfsph.take() {
            Some(mut dfsph) => {
                let result = self.end_of_step(particles, walls, &mut dfsph, None);
                self.dfsph = Some(dfsph);
                result?;
            }
            None => self.update_forces(particles, walls, None)?,
        }
        self.measure(particles);
        Ok(())
    }

    /// `ρ += dρ/dt · dt` with the current velocities, on the lists of the last force pass.
    fn drift_density(&mut self, particles: &mut Particles, walls: Option<&dyn WallModel>, dt: f64) {
        self.density_rate.resize(particles.len(), 0.0);
        // 1/ρ_j of the last force pass: the densities have not changed since.
        muller2003::density_rates(
            &self.params,
            &self.kernels,
            self.search.lists(),
            &particles.position,
            &particles.velocity,
            (&particles.density, self.quotients.inverse_density()),
            &mut self.density_rate,
        );
        if walls.is_some() {
            crate::walls::add_density_rates(
                &self.walls,
                self.params.rest_density,
                &particles.velocity,
                &mut self.density_rate,
            );
        }
        kick_scalar(&mut particles.density, &self.density_rate, dt);
        // Liquid under tension has no pressure here (the equation of state clamps it), so a
        // density below the rest density only stores a deficit that would delay the pressure
        // of a splash landing back on water or on a wall; measured, such particles drifted to
        // 0 kg/m³ and blew a dam break up within 1.3 s. The floor keeps them at ρ0.
        let floor = self.params.rest_density;
        particles
            .density
            .par_iter_mut()
            .for_each(|rho| *rho = rho.max(floor));
    }

    /// Neighbours, density (summation) or pressure from the density (continuity), the walls'
    /// samples and terms, and the force pass.
    ///
    /// With the `slab` of a [`Halo`], `particles` holds this process's particles and its
    /// ghosts: see [`finish_halo_pass`](Self::finish_halo_pass) for what is kept after.
    fn update_forces(
        &mut self,
        particles: &mut Particles,
        walls: Option<&dyn WallModel>,
        slab: Option<Slab>,
    ) -> Result<(), SolverError> {
        self.neighbours(particles, |_| {})?;
        if let Some(slab) = slab {
            self.mark_owned(particles, slab);
        }
        let continuity = self.params.density_model == DensityModel::Continuity;
        if continuity {
            self.pressure_from_density(particles);
            match walls {
                Some(walls) => walls.sample(&particles.position, &mut self.walls),
                None => self.walls.clear(),
            }
        } else {
            self.summation_density(particles, walls);
        }
        let lists = self.search.lists();
        self.acceleration.resize(particles.len(), Vec3::zeros());
        self.quotients.update(&particles.density);
        let state = muller2003::State {
            lists,
            positions: &particles.position,
            velocities: &particles.velocity,
            pressure: &particles.pressure,
            quotients: &self.quotients,
            correction: None,
        };
        if self.params.kernel_correction {
            muller2003::gradient_corrections(
                &self.params,
                &self.kernels,
                &state,
                (&self.walls.particle, &self.walls.fields),
                self.params.pressure_gradient_scale,
                &mut self.corrections,
            );
        }
        let state = muller2003::State {
            correction: self
                .params
                .kernel_correction
                .then_some(&self.corrections[..]),
            ..state
        };
        // A rank's ghosts need no forces with the summation density (they go after this
        // pass); with the continuity density their kick feeds the next density drift.
        let only = (slab.is_some() && !continuity).then_some(&self.owned[..]);
        muller2003::accelerations(
            &self.params,
            &self.kernels,
            &state,
            &mut self.acceleration,
            only,
        );
        match walls {
            Some(walls) => {
                let fluid = crate::walls::FluidState {
                    correction: self
                        .params
                        .kernel_correction
                        .then_some(&self.corrections[..]),
                    rest_density: self.params.rest_density,
                    particle_mass: self.params.particle_mass,
                    viscosity: self.params.viscosity,
                    gravity: self.params.gravity,
                    density: &particles.density,
                    pressure: &particles.pressure,
                    velocity: &particles.velocity,
                };
                crate::walls::add_forces(
                    &mut self.walls,
                    walls.friction(),
                    &fluid,
                    &mut self.acceleration,
                    &mut self.loads,
                    walls.object_count(),
                );
            }
            None => self.loads.clear(),
        }
        if slab.is_some() {
            self.finish_halo_pass(particles, walls.is_some());
        }
        Ok(())
    }

    /// The neighbour lists of the particles' positions; with cell indexing the particles are
    /// permuted into cell order, and `also` is given the order (for the caller's per-particle
    /// state).
    fn neighbours(
        &mut self,
        particles: &mut Particles,
        mut also: impl FnMut(&[u32]),
    ) -> Result<(), SolverError> {
        let lists = self
            .search
            .build_ordered(&particles.position, Some(&particles.id))?;
        self.last.neighbour_pairs = lists.pair_count();
        if let Some(order) = self.search.order() {
            particles.permute(order, &mut self.permute_scratch);
            also(order);
        }
        Ok(())
    }

    /// Eq 4 with the walls' share (their samples taken here) and the equation of state.
    fn summation_density(&mut self, particles: &mut Particles, walls: Option<&dyn WallModel>) {
        muller2003::density_and_pressure(
            &self.params,
            &self.kernels,
            self.search.lists(),
            &particles.position,
            &mut particles.density,
            &mut particles.pressure,
        );
        match walls {
            Some(walls) => {
                walls.sample(&particles.position, &mut self.walls);
                crate::walls::add_density(
                    &self.walls,
                    self.params.rest_density,
                    &self.params.equation_of_state,
                    &mut particles.density,
                    &mut particles.pressure,
                );
            }
            None => self.walls.clear(),
        }
    }

    /// The equation of state on every particle's density.
    fn pressure_from_density(&self, particles: &mut Particles) {
        let (eos, rho0) = (self.params.equation_of_state, self.params.rest_density);
        particles
            .pressure
            .par_iter_mut()
            .zip(particles.density.par_iter())
            .for_each(|(p, &rho)| *p = eos.pressure(rho, rho0));
    }

    /// Maxima (exact in any order) and the kinetic energy (fixed chunks, summed in order).
    /// Of the particles this process owns, when it holds ghosts.
    fn measure(&mut self, particles: &Particles) {
        let max = |a: f64, b: f64| a.max(b);
        let (ghosts, owned) = (self.ghosts, &self.owned[..]);
        let own = |i: usize| !ghosts || owned[i];
        self.last.particles = if ghosts {
            owned.iter().filter(|&&o| o).count()
        } else {
            particles.len()
        };
        let largest = |values: &[Vec3]| {
            values
                .par_iter()
                .enumerate()
                .map(|(i, v)| if own(i) { v.norm() } else { 0.0 })
                .reduce(|| 0.0, max)
        };
        self.last.max_speed = largest(&particles.velocity);
        self.last.max_acceleration = largest(&self.acceleration);
        let rho0 = self.params.rest_density;
        self.last.max_compression = particles
            .density
            .par_iter()
            .enumerate()
            .map(|(i, rho)| {
                if own(i) {
                    ((rho - rho0) / rho0).max(0.0)
                } else {
                    0.0
                }
            })
            .reduce(|| 0.0, max);
        let m = self.params.particle_mass;
        self.energy_chunks.clear();
        particles
            .velocity
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                chunk
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| own(c * CHUNK + k))
                    .map(|(_, v)| 0.5 * m * v.norm_squared())
                    .sum::<f64>()
            })
            .collect_into_vec(&mut self.energy_chunks);
        self.last.kinetic_energy = self.energy_chunks.iter().sum();
    }

    /// Removes particles outside the domain box or with a non-finite position.
    /// Removes particles outside the domain box or with a non-finite position or velocity;
    /// returns (removed, of which non-finite).
    fn remove_outside(&mut self, particles: &mut Particles) -> (usize, usize) {
        let (min, max) = (self.domain_min, self.domain_max);
        self.keep.clear();
        particles
            .position
            .par_iter()
            .zip(particles.velocity.par_iter())
            .map(|(x, v)| {
                v.iter().all(|c| c.is_finite()) && (0..3).all(|a| x[a] >= min[a] && x[a] <= max[a])
            })
            .collect_into_vec(&mut self.keep);
        let removed = self.keep.iter().filter(|&&k| !k).count();
        if removed == 0 {
            return (0, 0);
        }
        let non_finite = particles
            .position
            .iter()
            .zip(&particles.velocity)
            .filter(|(x, v)| !(x.iter().all(|c| c.is_finite()) && v.iter().all(|c| c.is_finite())))
            .count();
        particles.retain(&self.keep);
        (removed, non_finite)
    }
}

fn kick_scalar(values: &mut [f64], rates: &[f64], dt: f64) {
    if dt != 0.0 {
        values
            .par_iter_mut()
            .zip(rates.par_iter())
            .for_each(|(v, r)| *v += r * dt);
    }
}

fn kick(velocities: &mut [Vec3], accelerations: &[Vec3], half_dt: f64) {
    velocities
        .par_iter_mut()
        .zip(accelerations.par_iter())
        .for_each(|(v, a)| *v += a * half_dt);
}

/// Cell-centred lattice points filling the box `[min, max]` at `spacing` (m): `⌊L/s⌋` layers
/// along an edge of length `L` (a tolerance of 1e-9 layers absorbs rounding, so `[0, 1]` at
/// 0.1 gives 10 layers), points at `min + (i + ½) s`, ordered x fastest, then y, then z.
pub fn lattice_block(min: Vec3, max: Vec3, spacing: f64) -> Vec<Vec3> {
    if !(spacing > 0.0 && spacing.is_finite()) {
        return Vec::new();
    }
    let layers = |a: usize| {
        let count = ((max[a] - min[a]) / spacing + 1e-9).floor();
        if count.is_finite() && count > 0.0 {
            count as usize
        } else {
            0
        }
    };
    let (nx, ny, nz) = (layers(0), layers(1), layers(2));
    let mut points = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                points.push(
                    min + Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * spacing,
                );
            }
        }
    }
    points
}

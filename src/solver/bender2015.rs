//! Divergence-free SPH (Bender & Koschier 2015, "Divergence-free smoothed particle
//! hydrodynamics", SCA; 2017, "Divergence-free SPH for incompressible and viscous fluids",
//! TVCG): an incompressible solver that keeps the density at the rest density and the velocity
//! field free of divergence by two pressure solves per step, and steps with the flow speed
//! instead of the speed of sound.
//!
//! One [`Solver::step`] of size `dt` (the paper's Algorithm 1, rotated so that a step ends with
//! the state the next one and the time-step choice need, as the WCSPH step does):
//! 1. `v* = v + dt a_np` with the non-pressure accelerations of the end of the last step;
//! 2. the constant-density solve (Algorithm 3) on the lists, densities and factors of the end
//!    of the last step, warm-started with the last step's pressures;
//! 3. `x += dt v`; the collider (the volume-map walls' leak guard, or the paper's distance and
//!    intersection methods) corrects positions and velocities; particles leaving the domain are
//!    removed;
//! 4. neighbours (permuted into cell order), the density `ρ_i = Σ_j m W_ij + ρ_b,i` (the
//!    wall's pseudo-particle below), the factors `α_i`;
//! 5. the divergence-free solve (Algorithm 2), warm-started with half the last step's;
//! 6. the non-pressure accelerations `a_np` for the next step: gravity, the explicit viscosity
//!    Laplacian and artificial viscosity and surface tension of `muller2003` (with zero
//!    pressure), the volume-map walls' friction (`walls`, with zero pressure and no
//!    hydrostatic extrapolation into the wall: the walls' pressure is the solves').
//!
//! Equations (`m` the particle mass, `∇W_ij` the poly6 gradient: the density is the poly6 sum,
//! so the solves predict its change with its own derivative; `s` the pressure-gradient scale,
//! [`super::lattice_poly6_gradient_scale`]):
//! - the walls, after SPlisHSPlasH's volume maps with DFSPH: ONE pseudo-particle per fluid
//!   particle at the nearest surface point `x_b = x_i − d n` (`d`, `n` from the grid's
//!   nearest-face query, taken by the walls' sampling only for DFSPH), of volume
//!   `V_b = β Λ_i / W_s(s_p/2)` (`W_s` the spiky kernel, `β` of
//!   [`super::lattice_wall_volume_scale`], 0.8896 at `h = 2 s_p`): its density
//!   `ρ_b = ρ0 V_b W_s(d) = ρ0 β Λ_i ((h − d) / (h − s_p/2))³` equals the volume map's `β ρ0 Λ`
//!   for the initial lattice's wall layer (which so starts at ρ0: unscaled, 2.4 % over, and the
//!   first solve threw the box dam break up at 4 m/s) and rises steeply towards the wall. Its
//!   gradient `B_i = ∇ρ_b / ρ0 = β (W_s(d)/W_s(s_p/2)) G_i + V_b ∇W_s(x_i − x_b)`, the second
//!   term along `−G_i/|G_i|` (the volume map's direction, smooth at edges and corners; the
//!   nearest face's normal where `G_i = 0`), `G_i` the volume map's gradient. Measured, why
//!   not the volume map's own density `β ρ0 Λ_i` and gradient `β G_i`: a wall layer's density
//!   *falls* as it nears a flat wall (at half a spacing, `∂/∂d` of the fluid sum is
//!   +0.527 / s_p and of `β Λ` −0.423 / s_p), the constraint cannot repel it and the 0.4 m
//!   column boiled at 2-3 m/s; with the density `β ρ0 Λ` kept and only the gradient replaced by
//!   the pseudo-particle's (`Λ / W(d)` its volume, as the issue planned) the prediction repels
//!   but the density does not follow: the floor layer sank to 0.1 mm off the floor, peak
//!   compression 30 %; with `ρ_b` but the gradient's `G_i` term left out (SPlisHSPlasH's
//!   `V_b ∇W`) the solve still predicts a fall of density towards the wall (0.38 against the
//!   fluid's 0.527 / s_p) and the column blew up within 0.03 s, and with `n` the nearest face's
//!   normal in place of `−G/|G|` the corner particles were driven into the walls;
//! - density rate `Dρ_i/Dt = Σ_j m (v_i − v_j)·∇W_ij + ρ0 v_i·B_i` (walls at rest);
//! - pressure acceleration, with `κ_i = p_i / ρ_i²`:
//!   `a_i = −s Σ_j m (κ_i + κ_j) ∇W_ij − κ_i ρ0 B_i`: the transpose of the density's gradient
//!   (the consistent projection, SPlisHSPlasH's form, the wall's term with the particle's own
//!   `κ_i` once, as its `1.0 · k_i`). Measured on the hydrostatic column: the
//!   pressure-mirrored wall term of `walls::bender2019` (`2 κ_i ρ_i G_i`, with the density rate
//!   unchanged) makes the Jacobi iteration diverge (the mean error stalls at 0.4-1.4 % within
//!   three steps), the consistent one converges in 2-20 iterations;
//! - the factor: the change of `Dρ_i/Dt` that `κ_i` alone makes is `−dt κ_i d_i`, with
//!   `d_i = (s S_i + ρ0 B_i)·(S_i + ρ0 B_i) + s Σ_j |m ∇W_ij|²`, `S_i = Σ_j m ∇W_ij` (the wall
//!   in the sum of gradients, not in the sum of squares: it does not move); the solves use
//!   `1 / d_i` (0 where `d_i` is not positive: a particle without neighbours);
//! - constant-density solve: residual `r_i = ρ_i + dt Dρ_i/Dt − ρ0`, increment
//!   `κ_i += r_i / (dt² d_i)` where `r_i > 0`; in the first iteration only, an expanding
//!   particle gives back half of its step, `κ_i += max(r_i / (2 dt² d_i), −κ_i)`; until the mean
//!   `⟨max(r_i, 0)⟩ / ρ0` is at most `density_tolerance`;
//! - divergence-free solve: `r_i = max(Dρ_i/Dt, 0)` (0 for a particle whose neighbourhood is
//!   less than [`MIN_FILL`] full: free-surface particles, which SPlisHSPlasH leaves out the
//!   same way), increment `κ_i += r_i / (dt d_i)`, until `⟨r_i⟩ dt / ρ0` is at most
//!   `divergence_tolerance`.
//!
//! Each iteration is a Jacobi step over all particles (every particle's increment from the
//! same residuals, then every velocity from the same increments): indexed parallel maps that
//! sum each particle's neighbours in ascending order, and means over fixed chunks summed in
//! chunk order, so the state is byte-identical whatever the thread count. The pressure written
//! to the frames is `(κ_i + κ^v_i) ρ_i²`, both solves' pressures of the step.
//!
//! Time step: `dt = cfl · s_p / v_max` clamped to `[min_time_step, max_time_step]`, `s_p` the
//! particle spacing and `v_max = max |v| + max |a_np| · max_time_step` (what the non-pressure
//! forces can add within a step: a column at rest still has gravity).
//!
//! Loads: the walls' pressure impulses of both solves over the step, `m K_i ρ0 B_i / dt`
//! per sample (`K_i` the solve's total `κ_i`), plus the walls' friction.
//!
//! Why the give-back: with increments only ever positive, a warm-started `κ` that overshoots
//! is never taken back (the residual of an expanding particle is clamped at 0): measured on the
//! hydrostatic column with the wall form above, the column rose from 0.40 m to the tank's
//! 0.49 m within 0.2 s and boiled at 2-3 m/s; with the give-back it keeps its height (speeds
//! 0.6-0.9 m/s). Allowing negative increments in every iteration made the Jacobi iteration
//! diverge in the first step; halving the warm start instead left the column's solve
//! unconverged at `max_iterations`.
//!
//! Status (issue 11, second increment), measured: the bundled box dam break runs its 2 s
//! (928 steps, 2.09 + 1.19 iterations per step, mean compression in the frames 0.01 %, peak
//! 11.7 %); the small dam break of tests/data keeps its 250 particles (peak 16.6 %); the 0.4 m
//! hydrostatic column keeps its height, mean compression 0.016 % (the 0.1 % met) but
//! peak 3.5 % (1 % asked), and it still churns at 0.6-0.9 m/s with the layers' pressure off
//! `ρ g (H − z)` by tens of % (the acceptance tests in tests/dfsph.rs stay ignored).
//! Where the churn comes from, measured on that column (2 s): with `max_time_step = 0.0005`
//! (ten times more steps) it is no quieter, and the column *expands* (top 0.48 m, mean density
//! −16.6 %): the divergence-free solve, whose residual only counts compression, turns velocity
//! noise into expansion a step at a time (at those steps, without its warm start −10.7 %;
//! without the solve −0.16 %, but still 0.16 m/s); so the one-sided solves rectify, and the
//! constant-density solve alone churns too. A projected Jacobi iteration (two-sided residual,
//! the total `κ` clamped at 0, as IISPH does) diverges at ω = 0.7 and stalls at 0.038 % at ω =
//! 0.5 within 3 000 iterations. Heavier viscosity (2 Pa·s) halves the speeds (0.1 m/s) but does
//! not settle the column.
//! The kernel is the first cause, measured with an independent NumPy DFSPH that follows
//! SPlisHSPlasH's solver on the same column with boundary particles (not kept in the repo):
//! with poly6 and its gradient it expands as ours does (top 0.45 m, mean density −13 % at 2 s,
//! 0.2 m/s that does not decay); with the cubic spline it keeps its height and density (−0.05
//! %) and its speeds decay (0.29 → 0.11 m/s rms over 2 s) at 45 iterations per step. Here, the
//! cubic spline in the solves and the walls' pseudo-particle (3 s of the column, 1 000
//! iterations allowed): the mean signed density of the frames −0.1 % against −7.5 % with poly6,
//! top 0.40 m, speeds halved (0.4 m/s at most), but they do not decay (0.11 → 0.16 m/s rms) and
//! the constant-density solve takes 61 iterations per step (2.4 with poly6, which converges
//! quickly because the expanded column is mostly below ρ0). Without gravity the column is
//! quiet (0.014 m/s rms from the initial lattice's 0.4 % wall compression). What is left: the
//! cubic spline throughout with a wall pseudo-particle made for it (this one's density profile
//! is the spiky kernel's), and a faster solve (the 61 iterations), then the churn. The same
//! reference, measured since: damped to 0.02 m/s rms over 0.6 s and released, the column is
//! back at 0.05-0.09 m/s within 0.2 s (max dt 1, 2.5 and 5 ms alike), its layer pressures +5-10
//! % over `ρ g (H − z)`: SPlisHSPlasH's one-sided solves do not hold a still column still; and
//! the volume map's own density and gradient (exact integrals) blow the column up with either
//! kernel.
//!
//! What it does not do: the implicit viscosity of Weiler et al. 2018 (the explicit Laplacian
//! is used), the kernel gradient correction (refused by the scene), the continuity density,
//! boundary particles, moving walls.

use super::parameters::{
    DfsphSettings, FluidParameters, DENSITY_MIN_ITERATIONS, DIVERGENCE_MIN_ITERATIONS,
};
use super::{kick, muller2003, Solver, SolverError, StepStats};
use crate::collision::Collider;
use crate::geometry::Vec3;
use crate::kernels::Kernels;
use crate::neighbours::{NeighbourLists, CHUNK};
use crate::particles::Particles;
use crate::walls::{WallModel, WallSamples};
use rayon::prelude::*;

/// Lattice sites within `h = 2 s` of a site, itself included (r² < 4 s²: 1 + 6 + 12 + 8).
const LATTICE_SITES: f64 = 27.0;

/// The divergence-free solve leaves out particles whose neighbourhood is less full than this:
/// `(n_i + 1) / 27 + Λ_i`, `n_i` the fluid neighbours and `Λ_i` the walls' volume (a particle on
/// the floor counts its wall). SPlisHSPlasH's rule is fewer than 20 neighbours of its 27 at the
/// same support: 20 / 27 = 0.74.
pub const MIN_FILL: f64 = 0.75;

/// Which of the two pressure solves.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Solve {
    /// The constant-density solve (the density error).
    Density,
    /// The divergence-free solve (the density's rate of change).
    Divergence,
}

impl Solve {
    /// The solve's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Solve::Density => "constant-density",
            Solve::Divergence => "divergence-free",
        }
    }

    /// The scene key of its tolerance.
    pub fn tolerance_key(self) -> &'static str {
        match self {
            Solve::Density => "solver.density_tolerance",
            Solve::Divergence => "solver.divergence_tolerance",
        }
    }
}

/// What the two solves of one step did.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct SolveReport {
    pub density_iterations: u32,
    pub divergence_iterations: u32,
    /// The mean predicted compression the constant-density solve reached, `⟨r⟩ / ρ0`.
    pub density_error: f64,
    /// The divergence-free solve's `⟨r⟩ dt / ρ0`.
    pub divergence_error: f64,
    /// The solve that stopped at `max_iterations` above its tolerance, with the error reached.
    pub unconverged: Option<(Solve, f64)>,
}

/// The DFSPH solver's settings and per-particle buffers (reused across steps), in the
/// particles' memory order.
#[derive(Debug)]
pub(crate) struct Dfsph {
    settings: DfsphSettings,
    /// The particle spacing `s_p`, m, of the CFL step.
    spacing: f64,
    /// β of [`super::lattice_wall_volume_scale`] on the walls' volume (the pseudo-particle's).
    wall_volume_scale: f64,
    /// `1 / d_i`, m⁸/kg².
    factor: Vec<f64>,
    /// The constant-density solve's `κ_i = p_i / ρ_i²` of the last step (the warm start),
    /// m⁵/(kg s²).
    kappa: Vec<f64>,
    /// The divergence-free solve's `κ^v_i`, the same units.
    kappa_divergence: Vec<f64>,
    /// Scratch: one iteration's increments of `κ`.
    increment: Vec<f64>,
    /// Scratch: the residuals `r_i`.
    residual: Vec<f64>,
    /// The wall pseudo-particle's `B_i` (module doc), 1/m, 0 away from the walls.
    wall_gradient: Vec<Vec3>,
    /// `Λ_i`, 0 away from the walls.
    wall_volume: Vec<f64>,
    /// Zeros: the pressure of the non-pressure pass.
    zero_pressure: Vec<f64>,
    chunk_sums: Vec<f64>,
    /// The walls' non-pressure forces on the model's objects, N, from the last `a_np`.
    non_pressure_loads: Vec<Vec3>,
    /// Scratch of [`permute`](Self::permute).
    gather: Vec<f64>,
}

/// What the passes read of the fluid (fixed during a solve).
struct Fluid<'a> {
    kernels: &'a Kernels,
    mass: f64,
    rest_density: f64,
    gradient_scale: f64,
    lists: &'a NeighbourLists,
    positions: &'a [Vec3],
    density: &'a [f64],
    wall_gradient: &'a [Vec3],
    wall_volume: &'a [f64],
}

impl<'a> Fluid<'a> {
    fn new(
        (kernels, params, lists): (&'a Kernels, &FluidParameters, &'a NeighbourLists),
        (positions, density): (&'a [Vec3], &'a [f64]),
        (wall_gradient, wall_volume): (&'a [Vec3], &'a [f64]),
    ) -> Self {
        Fluid {
            kernels,
            mass: params.particle_mass,
            rest_density: params.rest_density,
            gradient_scale: params.pressure_gradient_scale,
            lists,
            positions,
            density,
            wall_gradient,
            wall_volume,
        }
    }
}

impl Dfsph {
    /// Runs `f` with the fluid's view of the state; the walls' arrays are lent out of `self`
    /// for the call, so that `f` may also change the solver's other buffers.
    fn with_fluid<R>(
        &mut self,
        shared: (&Kernels, &FluidParameters, &NeighbourLists),
        particles: (&[Vec3], &[f64]),
        f: impl FnOnce(&mut Dfsph, &Fluid) -> R,
    ) -> R {
        let wall_gradient = std::mem::take(&mut self.wall_gradient);
        let wall_volume = std::mem::take(&mut self.wall_volume);
        let result = f(
            self,
            &Fluid::new(shared, particles, (&wall_gradient, &wall_volume)),
        );
        self.wall_gradient = wall_gradient;
        self.wall_volume = wall_volume;
        result
    }

    pub fn new(
        settings: DfsphSettings,
        spacing: f64,
        wall_volume_scale: f64,
    ) -> Result<Self, SolverError> {
        settings
            .validate()
            .map_err(|(field, expected)| SolverError::Parameter {
                field: format!("solver.{field}"),
                expected,
            })?;
        if !(spacing > 0.0 && spacing.is_finite()) {
            return Err(SolverError::Parameter {
                field: "particle_spacing".into(),
                expected: format!("a positive number of m, got {spacing}"),
            });
        }
        Ok(Dfsph {
            settings,
            spacing,
            wall_volume_scale,
            factor: Vec::new(),
            kappa: Vec::new(),
            kappa_divergence: Vec::new(),
            increment: Vec::new(),
            residual: Vec::new(),
            wall_gradient: Vec::new(),
            wall_volume: Vec::new(),
            zero_pressure: Vec::new(),
            chunk_sums: Vec::new(),
            non_pressure_loads: Vec::new(),
            gather: Vec::new(),
        })
    }

    pub fn settings(&self) -> &DfsphSettings {
        &self.settings
    }

    /// The step, s, for the state's fastest particle (m/s) and largest non-pressure
    /// acceleration (m/s²): see the module doc.
    pub fn time_step(&self, max_speed: f64, max_acceleration: f64) -> f64 {
        let s = &self.settings;
        let v_max = max_speed + max_acceleration * s.max_time_step;
        let dt = if v_max > 0.0 {
            s.cfl * self.spacing / v_max
        } else {
            s.max_time_step
        };
        dt.clamp(s.min_time_step, s.max_time_step)
    }

    /// The warm starts `κ` then `κ^v`, one value per particle each (the checkpoint's).
    pub fn warm_start(&self) -> impl Iterator<Item = f64> + '_ {
        self.kappa.iter().chain(&self.kappa_divergence).copied()
    }

    /// Puts back [`warm_start`](Self::warm_start)'s values; false if they do not fit `n`
    /// particles.
    pub fn restore_warm_start(&mut self, values: &[f64], n: usize) -> bool {
        if values.len() != 2 * n {
            return false;
        }
        self.kappa.clear();
        self.kappa.extend_from_slice(&values[..n]);
        self.kappa_divergence.clear();
        self.kappa_divergence.extend_from_slice(&values[n..]);
        true
    }

    /// The warm starts follow the particles into cell order.
    fn permute(&mut self, order: &[u32]) {
        for values in [&mut self.kappa, &mut self.kappa_divergence] {
            if values.len() == order.len() {
                self.gather.clear();
                self.gather
                    .extend(order.iter().map(|&i| values[i as usize]));
                std::mem::swap(values, &mut self.gather);
            }
        }
    }

    /// The warm starts of the particles kept (`keep` per particle).
    fn retain(&mut self, keep: &[bool]) {
        for values in [&mut self.kappa, &mut self.kappa_divergence] {
            if values.len() == keep.len() {
                crate::particles::retain_marked(values, keep);
            }
        }
    }

    /// Sizes the per-particle buffers to `n` particles (new particles start without pressure)
    /// and spreads the wall samples over them: `Λ_i`, the pseudo-particle's `V_b ∇W_ib`, and
    /// its density in place of the volume map's `β ρ0 Λ_i` (added by the density pass) in
    /// `density`.
    fn prepare(
        &mut self,
        n: usize,
        walls: &WallSamples,
        (h, rho0): (f64, f64),
        density: &mut [f64],
    ) {
        self.kappa.resize(n, 0.0);
        self.kappa_divergence.resize(n, 0.0);
        self.increment.resize(n, 0.0);
        self.residual.resize(n, 0.0);
        self.zero_pressure.clear();
        self.zero_pressure.resize(n, 0.0);
        self.wall_gradient.clear();
        self.wall_gradient.resize(n, Vec3::zeros());
        self.wall_volume.clear();
        self.wall_volume.resize(n, 0.0);
        let beta = self.wall_volume_scale;
        let surface = walls.distance.len() == walls.len();
        let reference = h - 0.5 * self.spacing;
        for (k, (&i, fields)) in walls.particle.iter().zip(&walls.fields).enumerate() {
            let (i, volume) = (i as usize, fields.volume * beta);
            self.wall_volume[i] = volume;
            let distance = if surface {
                walls.distance[k]
            } else {
                f64::INFINITY
            };
            if distance.is_finite() {
                // The pseudo-particle (module doc): `ρ_b = ρ0 β Λ ((h − d) / (h − s/2))³`, the
                // density pass added `ρ0 β Λ`; `B_i` its gradient over ρ0.
                let d = distance.min(h);
                let ratio = (h - d) / reference;
                density[i] += rho0 * volume * (ratio * ratio * ratio - 1.0);
                let g = fields.gradient.norm();
                let n = if g > 0.0 {
                    -fields.gradient / g
                } else {
                    walls.normal[k]
                };
                self.wall_gradient[i] = fields.gradient * (beta * ratio * ratio * ratio)
                    - n * (3.0 * volume * ratio * ratio / reference);
            } else {
                // No nearest point (a wall model without it, or beyond the grid's band): the
                // volume map's own density and gradient.
                self.wall_gradient[i] = fields.gradient * beta;
            }
        }
    }

    /// `1 / d_i` of every particle (module doc).
    fn factors(&mut self, fluid: &Fluid) {
        let (m, s, rho0) = (fluid.mass, fluid.gradient_scale, fluid.rest_density);
        // Below this `d_i` a particle has (nearly) no neighbours: an interior particle's is
        // about 30 (m |∇W|)² with m |∇W| of order ρ0 / h.
        let floor = 1e-6 * (rho0 / fluid.kernels.support_radius).powi(2);
        let row = |i: usize| {
            let x_i = fluid.positions[i];
            let mut sum = Vec3::zeros();
            let mut squares = 0.0;
            for &j in fluid.lists.neighbours(i) {
                let x_ij = x_i - fluid.positions[j as usize];
                let g = gradient(fluid.kernels, &x_ij) * m;
                sum += g;
                squares += g.norm_squared();
            }
            let wall = fluid.wall_gradient[i];
            let d = (sum * s + wall * rho0).dot(&(sum + wall * rho0)) + s * squares;
            if d > floor {
                1.0 / d
            } else {
                0.0
            }
        };
        self.factor.resize(fluid.positions.len(), 0.0);
        self.factor
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, f)| *f = row(i));
    }

    /// Runs one solve (module doc) on `velocities`; adds the walls' pressure forces on the
    /// model to `loads` (N per object). Returns the iterations and the error reached, and
    /// whether it reached its tolerance.
    fn solve(
        &mut self,
        solve: Solve,
        fluid: &Fluid,
        dt: f64,
        velocities: &mut [Vec3],
        (walls, loads): (&WallSamples, &mut [Vec3]),
    ) -> (u32, f64, bool) {
        let (tolerance, min_iterations, warm) = match solve {
            Solve::Density => (self.settings.density_tolerance, DENSITY_MIN_ITERATIONS, 1.0),
            // Half the last step's (SPlisHSPlasH's): the divergence left at a step's end is
            // mostly new, the full warm start overshoots it.
            Solve::Divergence => (
                self.settings.divergence_tolerance,
                DIVERGENCE_MIN_ITERATIONS,
                0.5,
            ),
        };
        let mut total = std::mem::take(match solve {
            Solve::Density => &mut self.kappa,
            Solve::Divergence => &mut self.kappa_divergence,
        });
        total.par_iter_mut().for_each(|k| *k *= warm);
        apply_pressure(fluid, &total, dt, velocities);
        let mut error = self.residuals(solve, fluid, velocities, dt);
        let mut iterations = 0;
        // κ per unit residual: r / (dt² d) or r / (dt d).
        let per_residual = match solve {
            Solve::Density => 1.0 / (dt * dt),
            Solve::Divergence => 1.0 / dt,
        };
        let mut give_back = true;
        let converged = loop {
            if iterations >= min_iterations && error <= tolerance {
                break true;
            }
            if iterations >= self.settings.max_iterations {
                break false;
            }
            // A negative residual (the constant-density solve's expansion) lowers `κ_i`, never
            // below 0: the warm start must be able to give back what it overshot. Measured on
            // the hydrostatic column: with increments clamped at 0 instead, a warm-started `κ`
            // that lifts the column is never taken back, the column rose from 0.40 m to the
            // tank's 0.49 m within 0.2 s and boiled at 2-3 m/s.
            self.increment
                .par_iter_mut()
                .zip(total.par_iter_mut())
                .zip(self.residual.par_iter().zip(self.factor.par_iter()))
                .for_each(|((k, t), (r, f))| {
                    let step = r * f * per_residual;
                    *k = if step >= 0.0 {
                        step
                    } else if give_back {
                        (0.5 * step).max(-*t)
                    } else {
                        0.0
                    };
                    *t += *k;
                });
            give_back = false;
            apply_pressure(fluid, &self.increment, dt, velocities);
            error = self.residuals(solve, fluid, velocities, dt);
            iterations += 1;
        };
        // The walls' share of the solve's velocity change, as forces on the model over the step.
        let m = fluid.mass;
        for (&i, &object) in walls.particle.iter().zip(&walls.object) {
            let i = i as usize;
            loads[object as usize] += fluid.wall_gradient[i] * (m * total[i] * fluid.rest_density);
        }
        match solve {
            Solve::Density => self.kappa = total,
            Solve::Divergence => self.kappa_divergence = total,
        }
        (iterations, error, converged)
    }

    /// The residuals into `self.residual`; returns the solve's error (module doc).
    fn residuals(&mut self, solve: Solve, fluid: &Fluid, velocities: &[Vec3], dt: f64) -> f64 {
        let rho0 = fluid.rest_density;
        let row = |i: usize| {
            let rate = density_rate(fluid, velocities, i);
            match solve {
                Solve::Density => fluid.density[i] + dt * rate - rho0,
                Solve::Divergence => {
                    let fill = (fluid.lists.neighbours(i).len() + 1) as f64 / LATTICE_SITES
                        + fluid.wall_volume[i];
                    if fill < MIN_FILL {
                        0.0
                    } else {
                        rate.max(0.0)
                    }
                }
            }
        };
        self.residual
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| *r = row(i));
        self.chunk_sums.clear();
        self.residual
            .par_chunks(CHUNK)
            .map(|chunk| chunk.iter().map(|r| r.max(0.0)).sum::<f64>())
            .collect_into_vec(&mut self.chunk_sums);
        let n = self.residual.len().max(1) as f64;
        let mean = self.chunk_sums.iter().sum::<f64>() / n / rho0;
        match solve {
            Solve::Density => mean,
            Solve::Divergence => mean * dt,
        }
    }
}

/// The kernel gradient of the solves (module doc: the density's own).
#[inline(always)]
fn gradient(kernels: &Kernels, x_ij: &Vec3) -> Vec3 {
    kernels.poly6_gradient(x_ij, x_ij.norm_squared())
}

/// `Dρ_i/Dt` (module doc), kg/(m³ s).
#[inline]
fn density_rate(fluid: &Fluid, velocities: &[Vec3], i: usize) -> f64 {
    let (x_i, v_i) = (fluid.positions[i], velocities[i]);
    let mut rate = 0.0;
    for &j in fluid.lists.neighbours(i) {
        let j = j as usize;
        rate += (v_i - velocities[j]).dot(&gradient(fluid.kernels, &(x_i - fluid.positions[j])));
    }
    rate * fluid.mass + fluid.rest_density * v_i.dot(&fluid.wall_gradient[i])
}

/// `v_i += dt a_i` with the pressure accelerations of `kappa` (module doc).
fn apply_pressure(fluid: &Fluid, kappa: &[f64], dt: f64, velocities: &mut [Vec3]) {
    let scaled_mass = fluid.mass * fluid.gradient_scale;
    velocities.par_iter_mut().enumerate().for_each(|(i, v)| {
        let x_i = fluid.positions[i];
        let k_i = kappa[i];
        let mut sum = Vec3::zeros();
        for &j in fluid.lists.neighbours(i) {
            let j = j as usize;
            let k = k_i + kappa[j];
            if k != 0.0 {
                sum += gradient(fluid.kernels, &(x_i - fluid.positions[j])) * k;
            }
        }
        let wall = fluid.wall_gradient[i] * (k_i * fluid.rest_density);
        *v -= (sum * scaled_mass + wall) * dt;
    });
}

/// A step cannot go on without a consistent state (see [`Solver::step`]'s panics).
fn fail(error: SolverError) -> ! {
    panic!(
        "{}: call Solver::initialise after adding particles",
        crate::cli::chain(&error)
    )
}

impl Solver {
    /// The DFSPH step (module doc).
    pub(super) fn step_dfsph(
        &mut self,
        particles: &mut Particles,
        dt: f64,
        collider: &dyn Collider,
    ) -> StepStats {
        let walls = collider.walls();
        let mut dfsph = self.dfsph.take().expect("a DFSPH solver");
        if self.acceleration.len() != particles.len() {
            // Particles were added or removed by the caller: start from a consistent state.
            if let Err(error) = self.end_of_step(particles, walls, &mut dfsph, None) {
                fail(error);
            }
        }
        kick(&mut particles.velocity, &self.acceleration, dt);
        self.loads.clone_from(&dfsph.non_pressure_loads);
        let (iterations, error, converged) = dfsph.with_fluid(
            (&self.kernels, &self.params, self.search.lists()),
            (&particles.position, &particles.density),
            |dfsph, fluid| {
                dfsph.solve(
                    Solve::Density,
                    fluid,
                    dt,
                    &mut particles.velocity,
                    (&self.walls, &mut self.loads),
                )
            },
        );
        let mut report = SolveReport {
            density_iterations: iterations,
            density_error: error,
            unconverged: (!converged).then_some((Solve::Density, error)),
            ..SolveReport::default()
        };

        let (collision, (removed, non_finite)) = self.drift(particles, dt, collider);
        if removed > 0 {
            dfsph.retain(&self.keep);
        }
        match self.end_of_step(particles, walls, &mut dfsph, Some(dt)) {
            Ok(Some((iterations, error, converged))) => {
                report.divergence_iterations = iterations;
                report.divergence_error = error;
                if !converged && report.unconverged.is_none() {
                    report.unconverged = Some((Solve::Divergence, error));
                }
            }
            Ok(None) => {}
            Err(error) => fail(error),
        }
        self.dfsph = Some(dfsph);
        self.measure(particles);
        self.last.removed = removed;
        self.last.non_finite = non_finite;
        self.last.collisions = collision.corrected;
        self.last.solve = Some(report);
        self.last
    }

    /// Steps 4 to 6 of the module doc (the divergence-free solve only with a step size):
    /// neighbours, density, factors, [divergence-free solve,] pressures, non-pressure
    /// accelerations. The state [`Solver::initialise`] leaves, and each step ends with.
    pub(super) fn end_of_step(
        &mut self,
        particles: &mut Particles,
        walls: Option<&dyn WallModel>,
        dfsph: &mut Dfsph,
        divergence_dt: Option<f64>,
    ) -> Result<Option<(u32, f64, bool)>, SolverError> {
        self.neighbours(particles, |order| dfsph.permute(order))?;
        self.summation_density(particles, walls, dfsph.wall_volume_scale);
        let n = particles.len();
        dfsph.prepare(
            n,
            &self.walls,
            (self.params.support_radius, self.params.rest_density),
            &mut particles.density,
        );
        let divergence = dfsph.with_fluid(
            (&self.kernels, &self.params, self.search.lists()),
            (&particles.position, &particles.density),
            |dfsph, fluid| {
                dfsph.factors(fluid);
                divergence_dt.map(|dt| {
                    dfsph.solve(
                        Solve::Divergence,
                        fluid,
                        dt,
                        &mut particles.velocity,
                        (&self.walls, &mut self.loads),
                    )
                })
            },
        );
        dfsph.pressures(particles);
        self.non_pressure_accelerations(particles, walls, dfsph);
        if divergence_dt.is_none() {
            self.loads.clone_from(&dfsph.non_pressure_loads);
        }
        Ok(divergence)
    }

    /// Step 6 of the module doc into `self.acceleration`, the walls' share of it into
    /// `dfsph.non_pressure_loads`.
    fn non_pressure_accelerations(
        &mut self,
        particles: &Particles,
        walls: Option<&dyn WallModel>,
        dfsph: &mut Dfsph,
    ) {
        self.acceleration.resize(particles.len(), Vec3::zeros());
        self.quotients.update(&particles.density);
        let state = muller2003::State {
            lists: self.search.lists(),
            positions: &particles.position,
            velocities: &particles.velocity,
            pressure: &dfsph.zero_pressure,
            quotients: &self.quotients,
            correction: None,
        };
        muller2003::accelerations(
            &self.params,
            &self.kernels,
            &state,
            &mut self.acceleration,
            None,
        );
        match walls {
            Some(walls) => crate::walls::add_forces(
                &mut self.walls,
                walls.friction(),
                &self.params.wall_fluid(particles, &dfsph.zero_pressure),
                &mut self.acceleration,
                &mut dfsph.non_pressure_loads,
                walls.object_count(),
            ),
            None => dfsph.non_pressure_loads.clear(),
        }
    }
}

impl Dfsph {
    /// The frames' pressure: `(κ_i + κ^v_i) ρ_i²`, Pa.
    pub(super) fn pressures(&self, particles: &mut Particles) {
        particles
            .pressure
            .par_iter_mut()
            .zip(particles.density.par_iter())
            .zip(self.kappa.par_iter().zip(self.kappa_divergence.par_iter()))
            .for_each(|((p, rho), (k, kv))| *p = (k + kv) * rho * rho);
    }
}

impl FluidParameters {
    /// The walls' view of the fluid with the given pressures (no kernel correction).
    pub(crate) fn wall_fluid<'a>(
        &self,
        particles: &'a Particles,
        pressure: &'a [f64],
    ) -> crate::walls::FluidState<'a> {
        crate::walls::FluidState {
            correction: None,
            rest_density: self.rest_density,
            particle_mass: self.particle_mass,
            viscosity: self.viscosity,
            // No hydrostatic extrapolation into the wall: with the consistent projection the
            // walls' pressure is the solves' (module doc); the pass keeps the friction.
            gravity: Vec3::zeros(),
            density: &particles.density,
            pressure,
            velocity: &particles.velocity,
        }
    }
}

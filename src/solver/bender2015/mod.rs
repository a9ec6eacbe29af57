//! Divergence-free SPH (Bender & Koschier 2015, "Divergence-free smoothed particle
//! hydrodynamics", SCA; 2017, "Divergence-free SPH for incompressible and viscous fluids",
//! TVCG): an incompressible solver that keeps the density at the rest density and the velocity
//! field free of divergence by pressure solves each step, and steps with the flow speed
//! instead of the speed of sound.
//!
//! One [`Solver::step`] of size `dt` (the paper's Algorithm 1, rotated so that a step ends with
//! the state the next one and the time-step choice need, as the WCSPH step does):
//! 1. `v* = v + dt a_np` with the non-pressure accelerations of the end of the last step;
//! 2. the constant-density solve (Algorithm 3) on the lists, densities and factors of the end
//!    of the last step, warm-started with the last step's pressures, for the density's rate
//!    alone; then the density correction (below) for the density error, into a velocity `c`;
//! 3. `x += dt (v + c)`; the collider (the volume-map walls' leak guard, or the paper's
//!    distance and intersection methods) corrects positions and velocities; particles leaving
//!    the domain are removed; `c` is taken out of `v` again;
//! 4. neighbours (permuted into cell order), the density `ρ_i = Σ_j m c_W W_ij + ρ_b,i` (the
//!    wall's pseudo-particle below), the factors;
//! 5. the divergence-free solve (Algorithm 2), warm-started with half the last step's;
//! 6. the non-pressure accelerations `a_np` for the next step: gravity, the explicit viscosity
//!    Laplacian and artificial viscosity and surface tension of `muller2003` (with zero
//!    pressure), the volume-map walls' friction (`walls`, with zero pressure and no
//!    hydrostatic extrapolation into the wall: the walls' pressure is the solves').
//!
//! The kernel is the cubic spline (`Kernels::cubic_spline`, SPlisHSPlasH's), times
//! `c_W` of [`super::lattice_cubic_spline_scale`] (1.0098 at `h = 2 s_p`) so that the calibrated
//! particle mass gives the rest density on the initial lattice. Measured, why not the paper's
//! poly6 (with its own gradient, as the earlier increments did): the 0.4 m column at rest
//! expanded (top 0.45-0.48 m, mean density −7.5 to −16.6 %), as an independent NumPy DFSPH
//! with boundary particles did with poly6 and did not with the cubic spline; with it the column
//! keeps its height. Its gradient peaks inside the nearest-neighbour distance, poly6's beyond
//! it, so that poly6's repulsion weakens as particles close in.
//!
//! Equations (`m` the particle mass, `∇W_ij` the scaled cubic spline's gradient, `s` the
//! pressure-gradient scale of [`super::lattice_cubic_gradient_scale`], 0.9803 at `h = 2 s_p`):
//! - the walls' density, after SPlisHSPlasH's volume maps with DFSPH: ONE pseudo-particle per
//!   fluid particle at the nearest surface point, at the distance `d` of the grid's
//!   nearest-face query (taken by the walls' sampling only for DFSPH), of density
//!   `ρ_b = ρ0 β Λ_i ((h − d) / (h − s_p/2))^k`, `β` of [`super::lattice_wall_volume_scale`]
//!   (the cubic spline's deficit at a lattice layer half a spacing from a flat wall over the
//!   volume map's `Λ` there: 0.69 at `h = 2 s_p`), so the initial lattice's wall layer starts
//!   at ρ0; `k` = [`WALL_PROFILE_POWER`]. The profile must rise faster than the fluid's own
//!   sum falls as a particle nears the wall (0.515 ρ0 / s_p at a lattice layer), or the
//!   density correction cannot repel it. Measured on the column at rest (the last second of
//!   2 s, the pressures below): with the volume map's own `β ρ0 Λ` the layers were off by 10 %
//!   (interior) and 16 % (walls) of `ρ g H`; `k` = 2, 3, 4, 5, 6, 8 left them off by 4.4 / 5.8,
//!   5.4 / 5.2, 2.9 / 0.8, 3.6 / 1.0, 3.1 / 0.9, 3.8 / 2.1 % and peaked the density at 3.0,
//!   3.2, 0.60, 0.44, 0.37, 3.8 %;
//! - the walls' pressure: the particle's own mirrored into the wall (`p_b = p_i`, the pair
//!   form's `κ_i + κ_b = 2 κ_i`) plus its hydrostatic extrapolation (Adami, Hu & Adams 2012,
//!   `p_b = p_i + ρ0 g·(x_b − x_i)`, as the WCSPH walls of `walls::bender2019`): the term
//!   `−s κ_i ρ0 B_i` below with `B_i = 2 γ G_i`, `G_i` the volume map's gradient and `γ` of
//!   [`super::lattice_wall_gradient_scale`] (1.0746 at `h = 2 s_p`, so that on the lattice
//!   the mirrored term cancels a layer's fluid sum `2 κ_i S_i` as the missing sites would),
//!   and `−M_i g` with the non-pressure accelerations, `M_i` the volume map's moment (exact,
//!   unscaled, as WCSPH's). Measured on the column: the single `κ_i` on the profile's
//!   gradient (the earlier increment) left the floor's layer +21-27 % over `ρ g (H − z)` and
//!   the side walls' +3-13 %; the mirror without the extrapolation 6 % (interior) and 14 %
//!   (walls), with the density at 1.1 % mean; with it 3.6 % and 0.95 %, the density at 0.024 %
//!   mean; with `M` scaled up to the lattice's share (1.204) 4.5 % and 3.9 %; `γ` 7 % lower
//!   or higher (2.0 or 2.3 in place of 2.149 on `G`) 2.5 / 3.7 % and 5.9 / 5.4 %;
//! - density rate `Dρ_i/Dt = Σ_j m (v_i − v_j)·∇W_ij + ρ0 v_i·B_i` (walls at rest): `J v`. The
//!   walls' term is the mirrored pressure's work conjugate (twice the wall's own, as the WCSPH
//!   walls' continuity density), not the gradient of `ρ_b`: at a lattice layer
//!   `ρ0 |B_i| = 1.02 ρ0 / s_p` against `|∇ρ_b| = 0.83 ρ0 / s_p`. The density correction (below)
//!   moves particles onto the density itself, so its operator has the walls' density gradient
//!   `B^ρ_i = ∇ρ_b / ρ0 = β P G_i + (k β Λ_i P / (h − d)) G_i / |G_i|` in place of `B_i`
//!   (`P` the profile, `G_i / |G_i|` into the wall): its own `J^ρ`, symmetric the same way.
//!   Measured, with `B_i` in the correction: a thin flume (8 particles across, `s_p = 3.3 mm`,
//!   a 0.2 m column; the report's Martin & Moyce case at a/s = 30) compressed its frames by
//!   0.51 % on average, peaking at 75 % at the tank's edges; with `B^ρ_i` 0.41 % and 49 %; the
//!   column's layers (4 s, the last 2.5) 4.5 % (interior) and 1.3 % (walls) against 3.4 % and
//!   1.0 %, peak compression 1.1 % against 0.34 %;
//! - pressure acceleration, with `κ_i = p_i / ρ_i²`:
//!   `a_i = −s (Σ_j m (κ_i + κ_j) ∇W_ij + κ_i ρ0 B_i) = −s (Jᵀ κ)_i`, the transpose of `J`
//!   (the consistent projection, SPlisHSPlasH's form). The scale on both terms keeps the
//!   solves' operator `s J Jᵀ` symmetric, which the conjugate gradients need;
//! - the factor `d_i = s (|S_i + ρ0 B_i|² + Σ_j |m ∇W_ij|²)`, `S_i = Σ_j m ∇W_ij`: the
//!   diagonal of `s J Jᵀ`, the preconditioner (0 where `d_i` is not positive: a particle
//!   without neighbours); the correction's with `B^ρ_i`.
//!
//! The solves, each a preconditioned conjugate-gradient iteration on `c s J Jᵀ` (`c = dt²`
//! for a density residual, `dt` for a rate) restricted to its unknowns, the others held at
//! `κ = 0`; each iteration one pass of `Jᵀ` and one of `J`:
//! - constant-density: residual `dt Dρ_i/Dt` (with `v*`), unknowns the particles with pressure
//!   after the last step or predicted compression (`ρ_i + dt Dρ_i/Dt > ρ0`), warm-started with
//!   the last step's `κ`, until the mean predicted compression `⟨max(ρ_i + dt Dρ_i/Dt − ρ0,
//!   0)⟩ / ρ0` (SPlisHSPlasH's measure) is at most `density_tolerance`;
//! - density correction: residual `ρ_i − ρ0` (with `c = 0`), unknowns the compressed
//!   particles, from `κ = 0`, [`CORRECTION_ITERATIONS`] iterations (or fewer, at the density
//!   tolerance). Its velocity `c` moves the particles and is not kept: the density error is
//!   corrected in position (post-stabilisation). Measured on the column, with the error in the
//!   constant-density solve's residual (DFSPH's, which keeps the correcting velocity) the
//!   column's energy rose (½ v² + g z from 1.962 to 1.970 J/kg over 2 s) and it churned at
//!   0.13-0.15 m/s rms; in position it settles (0.008 m/s). Why 2 iterations: to the tolerance
//!   the correction took 8-12 per step; with 1 the column's density peaked at 8.4 %, with 2 at
//!   0.34-1.0 %, with the converged correction at 0.59 % (the 32 805-particle dam break's first
//!   0.2 s, before the pair gradients below: 18.1, 16.8 and 40.7 s). Iterating further only
//!   where the correction's mean error stays above 10 or 1 times the tolerance lowered the thin
//!   flume's mean (0.41 → 0.32, 0.24 %) and raised its peak (49 → 83, 149 %);
//! - divergence-free: residual `Dρ_i/Dt`, unknowns the particles whose neighbourhood is
//!   [`MIN_FILL`] full and those compressing, warm-started with half the last step's, until
//!   `⟨max(Dρ_i/Dt, 0)⟩ dt / ρ0` is at most `divergence_tolerance`.
//!
//! Why two-sided residuals on a set of unknowns, and conjugate gradients: the one-sided
//! solves (a residual clamped at 0, SPlisHSPlasH's) turn velocity noise into expansion a step
//! at a time: measured on the column, with the cubic spline the one-sided constant-density
//! Jacobi iteration let it rise to 0.46-0.48 m. Jacobi on the two-sided residual diverged, and
//! projected Jacobi (the total `κ` clamped at 0, IISPH's) stalled at 0.038 % after 3 000
//! iterations.
//!
//! The kernel gradients `∇W_ij` of every pair are computed once per step, after the
//! neighbours, and kept in f32 beside the lists (12 bytes per pair, about 330 per particle):
//! the positions do not change from the factors and the divergence-free solve at a step's end
//! to the constant-density solve and the correction of the next, and every iteration reads
//! them twice. Measured on the 32 805-particle dam break's first 0.2 s: 0.43× the wall time of
//! evaluating the cubic spline in each pass (3 runs each); f32 moved the column's figures
//! within their noise (peak compression 0.34 → 0.37 %, layer pressures the same to 0.2 %).
//! The pair `j, i` stores exactly the negated gradient of `i, j`, so `s J Jᵀ` stays symmetric.
//!
//! Every pass is an indexed parallel map that sums each particle's neighbours in ascending
//! order, and every mean and dot product sums fixed chunks in chunk order, so the state is
//! byte-identical whatever the thread count. The pressure written to the frames is
//! `(κ_i + κ^v_i) ρ_i²`, the constant-density and divergence-free solves' pressures of the
//! step (the correction is not a pressure: it moves particles).
//!
//! Time step: `dt = cfl · s_p / v_max` clamped to `[min_time_step, max_time_step]`, `s_p` the
//! particle spacing and `v_max = max(max |v| + max |a_np| · max_time_step, √(|g| D))`: what
//! the non-pressure forces can add within a step (a column at rest still has gravity), and at
//! least the speed of a gravity wave over `D`, the deepest fluid block's depth along `g`
//! ([`crate::simulation::setup::gravity_wave_speed`]). A flow faster than the wave (a dam
//! break's front, at `√(2 g D)`) steps as before.
//!
//! Why the wave speed: without it a column at rest steps at `max_time_step` (5 ms), and the
//! 0.4 m column (`α = 0.05`) blew up at 15 and 20 particles across within 0.5 s. The
//! constant-density solve, converged on its mean, let the column sink onto its floor a little
//! every step; the correction (a few iterations, in position only) cannot lift a compression
//! that smooth; the bottom layers packed into a heap at 20-30 % over ρ0 that the upper column
//! fell onto at 0.2-0.3 m/s, the floor's pressure down to a tenth of `ρ g H`. No tolerance,
//! iteration budget or warm start of the solves changed that. With the floor
//! (`cfl · s_p / √(g D)`: 4.0, 2.7 and 2.0 ms at 10, 15 and 20 across; 520, 760 and 1 001 steps
//! in 2 s, against 300 at 10 across without it) all three settle (0.008, 0.008, 0.005 m/s
//! rms): mean compression 0.019, 0.009, 0.008 %, peak 0.40, 2.4, 21 %, layer pressures within
//! 2.8 / 0.8, 5.0 / 1.5, 5.3 / 5.3 % of `ρ g H` (interior / walls; the 20's top at 0.408 m).
//! Rejected: the density error, or its neighbourhood-smoothed part, in the constant-density
//! solve's residual (SPlisHSPlasH's form, kept in the velocity): it stabilised 15 across but
//! put 10 across 2-6 % off and bounced the 20 across column (1.1 m/s upward in one step).
//!
//! The frames' interval is divided into equal steps ([`crate::simulation::land_on`]): a step
//! half its neighbours' length doubled the floor's load in one step and left a third in the
//! next.
//!
//! Loads: the walls' pressure forces of the two solves, `m s K_i ρ0 B_i` per sample (`K_i`
//! the solve's total `κ_i`), plus the walls' non-pressure pass: `−m M_i g` and the friction.
//!
//! Status (issue 11, sixth increment), measured: the 0.4 m hydrostatic column (10 particles
//! across, `artificial_viscosity = 0.05`, the last second of 2 s) settles at 0.008 m/s rms,
//! top 0.401 m, mean compression 0.019 %, peak 0.40 %, the floor's load the weight to 0.01 %;
//! its layer pressures next to the walls are within 0.78 % of `ρ g H` of `ρ g (H − z)`, inside
//! up to 2.8 % over (the issue asks 1 % everywhere: the acceptance test in tests/dfsph.rs stays
//! ignored). The small dam break of tests/data: mean compression 0.18 %, peak 24 %. Cost, as
//! the summary line counts it (the constant-density iterations including the correction's):
//! 3.5 + 1.0 per step on the column (520 steps in 2 s); 4.0 + 1.0 on a 32 805-particle dam break
//! (scenes/box/dam_break_walls.toml at `particle_spacing = 0.011`; frames' mean compression
//! 0.055 %, peak 14 %), whose 1 s takes 1 032 steps and 38 s on 2 cores. `make report` sets it beside WCSPH
//! on the hydrostatic column and the Martin & Moyce flume (error against wall time). The
//! same column at 15 and 20 across runs since the wave-speed floor of the step (above), but
//! its layers are up to 5 % of `ρ g H` off and single particles at 20 across are compressed by
//! 21 %.
//!
//! What it does not do: the implicit viscosity of Weiler et al. 2018 (the explicit Laplacian
//! is used), the kernel gradient correction (refused by the scene), the continuity density,
//! boundary particles, moving walls.

use super::parameters::{DfsphSettings, FluidParameters};
use super::{kick, muller2003, Solver, SolverError, StepStats};

mod solve;
use crate::collision::Collider;
use crate::geometry::Vec3;
use crate::kernels::Kernels;
use crate::neighbours::NeighbourLists;
use crate::particles::Particles;
use crate::walls::{WallModel, WallSamples};
use rayon::prelude::*;

/// The power `k` of the walls' pseudo-particle's density profile (module doc).
const WALL_PROFILE_POWER: i32 = 5;

/// The conjugate-gradient iterations of the density correction per step (module doc).
const CORRECTION_ITERATIONS: u32 = 2;

/// Lattice sites within `h = 2 s` of a site, itself included (r² < 4 s²: 1 + 6 + 12 + 8).
const LATTICE_SITES: f64 = 27.0;

/// The divergence-free solve's unknowns are the particles whose neighbourhood is at least this
/// full (and those compressing): `(n_i + 1) / 27 + Λ_i`, `n_i` the fluid neighbours and `Λ_i` the walls' volume (a particle on
/// the floor counts its wall). SPlisHSPlasH's rule is fewer than 20 neighbours of its 27 at the
/// same support: 20 / 27 = 0.74.
pub const MIN_FILL: f64 = 0.75;

/// Which solve of a step (the module doc: the correction moves particles, it is no pressure).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Solve {
    /// The constant-density solve (the density's rate under the last step's pressures).
    Density,
    /// The divergence-free solve (the density's rate of change).
    Divergence,
    /// The density error's correction, applied to the positions only.
    Correction,
}

impl Solve {
    /// The solve's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Solve::Density => "constant-density",
            Solve::Divergence => "divergence-free",
            Solve::Correction => "density correction",
        }
    }

    /// The scene key of its tolerance.
    pub fn tolerance_key(self) -> &'static str {
        match self {
            Solve::Density | Solve::Correction => "solver.density_tolerance",
            Solve::Divergence => "solver.divergence_tolerance",
        }
    }
}

/// What the solves of one step did (the correction counted with the constant-density solve).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct SolveReport {
    pub density_iterations: u32,
    pub divergence_iterations: u32,
    /// The mean predicted compression the step reached, `⟨r⟩ / ρ0`: the larger of the
    /// constant-density solve's and the correction's.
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
    /// The CFL step's floor on the speed, m/s: the gravity wave's `√(|g| D)` (module doc).
    wave_speed: f64,
    /// β of [`super::lattice_wall_volume_scale`] on the walls' volume (the pseudo-particle's).
    wall_volume_scale: f64,
    /// γ of [`super::lattice_wall_gradient_scale`] on the volume map's gradient.
    wall_gradient_scale: f64,
    /// `c` of [`super::lattice_cubic_spline_scale`].
    kernel_scale: f64,
    /// `1 / d_i` of the pressure solves, and of the correction (its walls' term `B^ρ`),
    /// m⁸/kg².
    factor: Vec<f64>,
    correction_factor: Vec<f64>,
    /// The constant-density solve's `κ_i = p_i / ρ_i²` of the last step (the warm start),
    /// m⁵/(kg s²).
    kappa: Vec<f64>,
    /// The divergence-free solve's `κ^v_i`, the same units.
    kappa_divergence: Vec<f64>,
    /// Scratch: the density correction's `κ^c_i` (the same units; it starts from zero each
    /// step, and its velocity moves the particles and is not kept).
    kappa_correction: Vec<f64>,
    /// Scratch: one iteration's increments of `κ`.
    increment: Vec<f64>,
    /// Scratch: the residuals `r_i`.
    residual: Vec<f64>,
    /// Scratch of the conjugate-gradient solve: its direction `p`, `A p`, the velocity
    /// change of `p`, and which particles are unknowns.
    direction: Vec<f64>,
    product: Vec<f64>,
    change: Vec<Vec3>,
    active: Vec<bool>,
    /// The correction's velocity of the step (module doc), m/s.
    correction: Vec<Vec3>,
    /// `∇W_ij` of every pair of the lists, per list chunk, in f32 (the module doc).
    pair_gradients: Vec<PairGradients>,
    /// The walls' `B_i = 2 γ G_i` of the pressure solves (module doc), 1/m, 0 away from the
    /// walls.
    wall_gradient: Vec<Vec3>,
    /// `B^ρ_i = ∇ρ_b / ρ0` of the correction (module doc), 1/m.
    density_wall_gradient: Vec<Vec3>,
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

/// The kernel gradients of one chunk of the neighbour lists, pair by pair, 1/m⁴.
type PairGradients = Vec<[f32; 3]>;

/// What the passes read of the fluid (fixed during a solve).
#[derive(Clone, Copy)]
struct Fluid<'a> {
    kernels: &'a Kernels,
    mass: f64,
    rest_density: f64,
    gradient_scale: f64,
    lists: &'a NeighbourLists,
    positions: &'a [Vec3],
    density: &'a [f64],
    /// The walls' term of the solve's operator: `B_i` of the pressure solves, or `B^ρ_i` of
    /// the correction ([`Fluid::for_solve`]).
    wall_gradient: &'a [Vec3],
    /// `B^ρ_i`, the gradient of the walls' density over ρ0 (the correction's).
    density_wall_gradient: &'a [Vec3],
    wall_volume: &'a [f64],
    /// `∇W_ij` of every pair, per list chunk ([`Dfsph::fluid_density_and_gradients`]).
    gradients: &'a [PairGradients],
}

impl Fluid<'_> {
    /// The view of `solve`: the correction's operator has the walls' density gradient `B^ρ`
    /// (module doc).
    fn for_solve(&self, solve: Solve) -> Self {
        let mut fluid = *self;
        if solve == Solve::Correction {
            fluid.wall_gradient = self.density_wall_gradient;
        }
        fluid
    }

    /// The kernel gradients of particle `i`'s neighbours, in the order of its list.
    #[inline]
    fn gradients(&self, i: usize) -> &[[f32; 3]] {
        let (chunk, range) = self.lists.row_range(i);
        &self.gradients[chunk][range]
    }
}

impl<'a> Fluid<'a> {
    fn new(
        (kernels, params, lists): (&'a Kernels, &FluidParameters, &'a NeighbourLists),
        (positions, density): (&'a [Vec3], &'a [f64]),
        (wall_gradient, density_wall_gradient): (&'a [Vec3], &'a [Vec3]),
        (wall_volume, gradients): (&'a [f64], &'a [PairGradients]),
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
            density_wall_gradient,
            wall_volume,
            gradients,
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
        let density_wall_gradient = std::mem::take(&mut self.density_wall_gradient);
        let wall_volume = std::mem::take(&mut self.wall_volume);
        let gradients = std::mem::take(&mut self.pair_gradients);
        let result = f(
            self,
            &Fluid::new(
                shared,
                particles,
                (&wall_gradient, &density_wall_gradient),
                (&wall_volume, &gradients),
            ),
        );
        self.wall_gradient = wall_gradient;
        self.density_wall_gradient = density_wall_gradient;
        self.wall_volume = wall_volume;
        self.pair_gradients = gradients;
        result
    }

    pub fn new(
        settings: DfsphSettings,
        (spacing, wave_speed): (f64, f64),
        (wall_volume_scale, wall_gradient_scale, kernel_scale): (f64, f64, f64),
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
        if !(wave_speed >= 0.0 && wave_speed.is_finite()) {
            return Err(SolverError::Parameter {
                field: "gravity".into(),
                expected: format!("a finite gravity-wave speed, got {wave_speed} m/s"),
            });
        }
        Ok(Dfsph {
            settings,
            spacing,
            wave_speed,
            wall_volume_scale,
            wall_gradient_scale,
            kernel_scale,
            factor: Vec::new(),
            correction_factor: Vec::new(),
            kappa: Vec::new(),
            kappa_divergence: Vec::new(),
            kappa_correction: Vec::new(),
            increment: Vec::new(),
            residual: Vec::new(),
            direction: Vec::new(),
            product: Vec::new(),
            change: Vec::new(),
            active: Vec::new(),
            correction: Vec::new(),
            pair_gradients: Vec::new(),
            wall_gradient: Vec::new(),
            density_wall_gradient: Vec::new(),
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
        let v_max = (max_speed + max_acceleration * s.max_time_step).max(self.wave_speed);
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
    /// and spreads the wall samples over them: `Λ_i`, the pseudo-particle's gradient `B_i`,
    /// and its density added to the fluid's in `density`.
    fn prepare(
        &mut self,
        n: usize,
        walls: &WallSamples,
        (h, rho0): (f64, f64),
        density: &mut [f64],
    ) {
        self.kappa.resize(n, 0.0);
        self.kappa_divergence.resize(n, 0.0);
        self.kappa_correction.resize(n, 0.0);
        self.increment.resize(n, 0.0);
        self.residual.resize(n, 0.0);
        self.zero_pressure.clear();
        self.zero_pressure.resize(n, 0.0);
        self.wall_gradient.clear();
        self.wall_gradient.resize(n, Vec3::zeros());
        self.density_wall_gradient.clear();
        self.density_wall_gradient.resize(n, Vec3::zeros());
        self.wall_volume.clear();
        self.wall_volume.resize(n, 0.0);
        let beta = self.wall_volume_scale;
        // The pressure mirrored into the wall (module doc): the pair's `κ_i + κ_b = 2 κ_i`.
        let mirror = 2.0 * self.wall_gradient_scale;
        let surface = walls.distance.len() == walls.len();
        let reference = h - 0.5 * self.spacing;
        for (k, (&i, fields)) in walls.particle.iter().zip(&walls.fields).enumerate() {
            let (i, volume) = (i as usize, fields.volume * beta);
            self.wall_volume[i] = volume;
            self.wall_gradient[i] = fields.gradient * mirror;
            let distance = if surface {
                walls.distance[k]
            } else {
                f64::INFINITY
            };
            // The pseudo-particle's density (module doc), `ρ0 β Λ P`, `P = ((h − d) / (h − s/2))^k`,
            // and its gradient over ρ0, `B^ρ = β P G + k β Λ P / (h − d) (−n)`, `n = −G / |G|`;
            // without a nearest point (a wall model without it, or beyond the grid's band) the
            // volume map's own `ρ0 β Λ` and `β G`.
            let g = fields.gradient.norm();
            if distance.is_finite() && g > 0.0 {
                let d = distance.min(h);
                let ratio = (h - d) / reference;
                let slope = ratio.powi(WALL_PROFILE_POWER - 1);
                let profile = slope * ratio;
                density[i] += rho0 * volume * profile;
                self.density_wall_gradient[i] = fields.gradient
                    * (beta * profile
                        + f64::from(WALL_PROFILE_POWER) * volume * slope / (reference * g));
            } else {
                density[i] += rho0 * volume;
                self.density_wall_gradient[i] = fields.gradient * beta;
            }
        }
    }
}

/// `v_i += sign c_i`.
fn add_velocities(velocities: &mut [Vec3], change: &[Vec3], sign: f64) {
    velocities
        .par_iter_mut()
        .zip(change.par_iter())
        .for_each(|(v, c)| *v += c * sign);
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
        let mut correction = std::mem::take(&mut dfsph.correction);
        correction.clear();
        correction.resize(particles.len(), Vec3::zeros());
        let ((iterations, error, converged), (extra, correction_error, _)) = dfsph.with_fluid(
            (&self.kernels, &self.params, self.search.lists()),
            (&particles.position, &particles.density),
            |dfsph, fluid| {
                let density = dfsph.solve(
                    Solve::Density,
                    fluid,
                    dt,
                    &mut particles.velocity,
                    (&self.walls, &mut self.loads),
                );
                let correction = dfsph.solve(
                    Solve::Correction,
                    fluid,
                    dt,
                    &mut correction,
                    (&self.walls, &mut self.loads),
                );
                (density, correction)
            },
        );
        // The step's predicted compression is the correction's: the constant-density solve
        // has taken the rate's share out.
        let mut report = SolveReport {
            density_iterations: iterations + extra,
            density_error: error.max(correction_error),
            unconverged: (!converged).then_some((Solve::Density, error)),
            ..SolveReport::default()
        };

        // The correction moves the particles and is not kept in their velocities.
        add_velocities(&mut particles.velocity, &correction, 1.0);
        let (collision, (removed, non_finite)) = self.drift(particles, dt, collider);
        if removed > 0 {
            crate::particles::retain_marked(&mut correction, &self.keep);
        }
        add_velocities(&mut particles.velocity, &correction, -1.0);
        dfsph.correction = correction;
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
        dfsph.fluid_density_and_gradients(
            (
                &self.kernels,
                self.params.particle_mass,
                self.search.lists(),
            ),
            &particles.position,
            &mut particles.density,
        );
        match walls {
            Some(walls) => walls.sample(&particles.position, &mut self.walls),
            None => self.walls.clear(),
        }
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
            // The wall pressure's hydrostatic part (module doc): the solves' is the mirrored
            // `κ_i`, this pass adds `−M g` and the friction.
            gravity: self.gravity,
            density: &particles.density,
            pressure,
            velocity: &particles.velocity,
        }
    }
}

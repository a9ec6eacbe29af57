//! The pressure solves of DFSPH (the module doc of [`super`]: equations, unknowns, why
//! conjugate gradients): the factors `1 / d_i`, the residuals and errors, and the
//! preconditioned conjugate-gradient iteration on `c s J Jᵀ`, with the passes `J v` (the
//! density's rate) and `Jᵀ κ` (the pressure accelerations) it is made of.
//!
//! What it does not do: choose the unknowns' warm starts beyond the solve (the step's), or
//! write pressures and loads to the frames.

use super::{Dfsph, Fluid, Solve, CORRECTION_ITERATIONS, LATTICE_SITES, MIN_FILL};
use crate::geometry::Vec3;
use crate::kernels::Kernels;
use crate::neighbours::{NeighbourLists, CHUNK};
use crate::solver::parameters::{DENSITY_MIN_ITERATIONS, DIVERGENCE_MIN_ITERATIONS};
use crate::walls::WallSamples;
use rayon::prelude::*;

impl Dfsph {
    /// In one pass over the pairs of `lists`: the fluid's share of the density,
    /// `ρ_i = Σ_j m c W_ij` (the particle itself included), into `density`, and `∇W_ij` of
    /// every pair into `self.pair_gradients` (module doc: the positions do not change from the
    /// end of one step, the factors and the divergence-free solve, to the constant-density
    /// solve and the correction of the next).
    pub(super) fn fluid_density_and_gradients(
        &mut self,
        (kernels, mass, lists): (&Kernels, f64, &NeighbourLists),
        positions: &[Vec3],
        density: &mut [f64],
    ) {
        let scale = self.kernel_scale;
        let (own, scaled_mass) = (kernels.cubic_spline(0.0), mass * scale);
        let n = positions.len();
        self.pair_gradients.resize_with(n.div_ceil(CHUNK), Vec::new);
        self.pair_gradients
            .par_iter_mut()
            .zip(density.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (chunk, densities))| {
                let start = c * CHUNK;
                // The chunk's pairs end where its last row does.
                chunk.clear();
                chunk.reserve(lists.row_range(start + densities.len() - 1).1.end);
                for (i, rho) in (start..).zip(densities.iter_mut()) {
                    let x_i = positions[i];
                    let mut sum = own;
                    for &j in lists.neighbours(i) {
                        let x_ij = x_i - positions[j as usize];
                        let (w, factor) =
                            kernels.cubic_spline_and_gradient_factor(x_ij.norm_squared());
                        sum += w;
                        let g = x_ij * factor * scale;
                        chunk.push([g.x as f32, g.y as f32, g.z as f32]);
                    }
                    *rho = sum * scaled_mass;
                }
            });
    }

    /// `1 / d_i` of every particle (module doc), with the pressure solves' walls' term and with
    /// the correction's.
    pub(super) fn factors(&mut self, fluid: &Fluid) {
        let (m, s, rho0) = (fluid.mass, fluid.gradient_scale, fluid.rest_density);
        // Below this `d_i` a particle has (nearly) no neighbours: an interior particle's is
        // about 30 (m |∇W|)² with m |∇W| of order ρ0 / h.
        let floor = 1e-6 * (rho0 / fluid.kernels.support_radius).powi(2);
        let inverse = |d: f64| if d > floor { 1.0 / d } else { 0.0 };
        let row = |i: usize| {
            let mut sum = Vec3::zeros();
            let mut squares = 0.0;
            for g in fluid.gradients(i) {
                let g = widen(g) * m;
                sum += g;
                squares += g.norm_squared();
            }
            let d = |wall: Vec3| s * ((sum + wall * rho0).norm_squared() + squares);
            (
                inverse(d(fluid.wall_gradient[i])),
                inverse(d(fluid.density_wall_gradient[i])),
            )
        };
        let n = fluid.positions.len();
        self.factor.resize(n, 0.0);
        self.correction_factor.resize(n, 0.0);
        self.factor
            .par_iter_mut()
            .zip(self.correction_factor.par_iter_mut())
            .enumerate()
            .for_each(|(i, (f, c))| (*f, *c) = row(i));
    }

    /// Runs one solve (module doc) on `velocities`; adds the walls' pressure forces on the
    /// model to `loads` (N per object). Returns the iterations and the error reached, and
    /// whether it reached its tolerance.
    pub(super) fn solve(
        &mut self,
        solve: Solve,
        fluid: &Fluid,
        dt: f64,
        velocities: &mut [Vec3],
        (walls, loads): (&WallSamples, &mut [Vec3]),
    ) -> (u32, f64, bool) {
        let fluid = &fluid.for_solve(solve);
        let (tolerance, min_iterations, max_iterations) = match solve {
            Solve::Density => (
                self.settings.density_tolerance,
                DENSITY_MIN_ITERATIONS,
                self.settings.max_iterations,
            ),
            Solve::Correction => (self.settings.density_tolerance, 0, CORRECTION_ITERATIONS),
            Solve::Divergence => (
                self.settings.divergence_tolerance,
                DIVERGENCE_MIN_ITERATIONS,
                self.settings.max_iterations,
            ),
        };
        let n = fluid.positions.len();
        let mut total = match solve {
            Solve::Density => std::mem::take(&mut self.kappa),
            Solve::Divergence => std::mem::take(&mut self.kappa_divergence),
            Solve::Correction => std::mem::take(&mut self.kappa_correction),
        };
        total.resize(n, 0.0);
        // The unknowns (module doc), and the warm start on them.
        self.active.clear();
        match solve {
            Solve::Density => self.active.extend(total.iter().map(|&k| k > 0.0)),
            Solve::Divergence => self
                .active
                .extend((0..n).map(|i| fill(fluid, i) >= MIN_FILL)),
            Solve::Correction => self.active.resize(n, false),
        }
        // Half the last step's divergence-free pressure (SPlisHSPlasH's): the divergence left
        // at a step's end is mostly new, the full warm start overshoots it. The correction
        // starts from zero: its error is new every step.
        let warm = match solve {
            Solve::Density => 1.0,
            Solve::Divergence => 0.5,
            Solve::Correction => 0.0,
        };
        total
            .par_iter_mut()
            .zip(self.active.par_iter())
            .for_each(|(k, &a)| *k = if a { *k * warm } else { 0.0 });
        if warm != 0.0 {
            apply_pressure(fluid, &total, dt, velocities);
        }
        // The constant-density solve's residual is the rate's alone: the density error itself
        // is the correction's (module doc), whose velocity starts at zero.
        let rate_only = solve == Solve::Density;
        let which = match solve {
            Solve::Density => Residual::Rate,
            Solve::Correction => Residual::Density,
            Solve::Divergence => Residual::Divergence,
        };
        self.residuals(which, fluid, velocities, dt);
        // A particle predicted to be compressed is an unknown whatever its last pressure.
        let rho0 = fluid.rest_density;
        for (i, (a, &r)) in self.active.iter_mut().zip(&self.residual).enumerate() {
            let predicted = if rate_only {
                fluid.density[i] - rho0 + r
            } else {
                r
            };
            *a |= predicted > 0.0;
        }
        mask(&mut self.residual, &self.active);
        let (iterations, error, converged) = self.conjugate_gradient(
            (solve, fluid, dt),
            (&mut total, velocities),
            (tolerance, min_iterations, max_iterations),
        );
        if solve != Solve::Correction {
            // The walls' share of the solve's velocity change, as forces on the model.
            let scale = fluid.mass * fluid.rest_density * fluid.gradient_scale;
            for (&i, &object) in walls.particle.iter().zip(&walls.object) {
                let i = i as usize;
                loads[object as usize] += fluid.wall_gradient[i] * (scale * total[i]);
            }
        }
        match solve {
            Solve::Density => self.kappa = total,
            Solve::Divergence => self.kappa_divergence = total,
            Solve::Correction => self.kappa_correction = total,
        }
        (iterations, error, converged)
    }

    /// The preconditioned conjugate-gradient iteration of a solve on the unknowns in
    /// `self.active`, from the masked residuals in `self.residual`: `A = c s J Jᵀ` (module
    /// doc), the Jacobi preconditioner `1 / (c d_i)`, each iteration one pass of `Jᵀ` (the
    /// direction's velocity change) and one of `J`. Updates `kappa` and `velocities`.
    fn conjugate_gradient(
        &mut self,
        (solve, fluid, dt): (Solve, &Fluid, f64),
        (kappa, velocities): (&mut [f64], &mut [Vec3]),
        (tolerance, min_iterations, max_iterations): (f64, u32, u32),
    ) -> (u32, f64, bool) {
        let n = kappa.len();
        // What one unit of `κ` changes of the residual, over `s J Jᵀ`: `dt²` for the density
        // (through `dt Dρ/Dt`), `dt` for the rate; and the weight of `Dρ/Dt` in the residual.
        let (per_kappa, rate_weight) = match solve {
            Solve::Density | Solve::Correction => (dt * dt, dt),
            Solve::Divergence => (dt, 1.0),
        };
        let factor = solve.factor(&self.factor, &self.correction_factor);
        precondition(&mut self.increment, &self.residual, factor, per_kappa);
        self.direction.clone_from(&self.increment);
        let mut rz = dot(&mut self.chunk_sums, &self.residual, &self.increment);
        let mut error = self.error(solve, fluid.rest_density, dt);
        self.change.resize(n, Vec3::zeros());
        self.product.resize(n, 0.0);
        let mut iterations = 0;
        loop {
            if iterations >= min_iterations && error <= tolerance {
                return (iterations, error, true);
            }
            if iterations >= max_iterations {
                // The correction stops at its budget by design; the others have failed.
                return (iterations, error, solve == Solve::Correction);
            }
            let direction = &self.direction;
            self.change
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, c)| *c = pressure_change(fluid, direction, dt, i));
            let change = &self.change;
            self.product
                .par_iter_mut()
                .zip(self.active.par_iter())
                .enumerate()
                .for_each(|(i, (q, &a))| {
                    *q = if a {
                        -rate_weight * density_rate(fluid, change, i)
                    } else {
                        0.0
                    };
                });
            let curvature = dot(&mut self.chunk_sums, &self.direction, &self.product);
            if curvature <= 0.0 || rz == 0.0 || !curvature.is_finite() {
                // Nothing left to solve for: no unknowns, or round-off at the solution.
                return (iterations, error, error <= tolerance);
            }
            let alpha = rz / curvature;
            kappa
                .par_iter_mut()
                .zip(self.direction.par_iter())
                .for_each(|(k, p)| *k += alpha * p);
            velocities
                .par_iter_mut()
                .zip(self.change.par_iter())
                .for_each(|(v, c)| *v += c * alpha);
            self.residual
                .par_iter_mut()
                .zip(self.product.par_iter())
                .for_each(|(r, q)| *r -= alpha * q);
            let factor = solve.factor(&self.factor, &self.correction_factor);
            precondition(&mut self.increment, &self.residual, factor, per_kappa);
            let rz_next = dot(&mut self.chunk_sums, &self.residual, &self.increment);
            let beta = rz_next / rz;
            rz = rz_next;
            self.direction
                .par_iter_mut()
                .zip(self.increment.par_iter())
                .for_each(|(p, z)| *p = z + beta * *p);
            error = self.error(solve, fluid.rest_density, dt);
            iterations += 1;
        }
    }

    /// The residuals into `self.residual` (module doc), two-sided.
    fn residuals(&mut self, which: Residual, fluid: &Fluid, velocities: &[Vec3], dt: f64) {
        let rho0 = fluid.rest_density;
        let row = |i: usize| match which {
            Residual::Density => fluid.density[i] - rho0,
            Residual::Divergence => density_rate(fluid, velocities, i),
            Residual::Rate => dt * density_rate(fluid, velocities, i),
        };
        self.residual
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| *r = row(i));
    }

    /// The solve's error from the (masked) residuals: the mean `max(r_i, 0) / ρ0` over all
    /// the particles (the compression, as SPlisHSPlasH measures it), times `dt` for the
    /// divergence-free solve.
    fn error(&mut self, solve: Solve, rest_density: f64, dt: f64) -> f64 {
        self.chunk_sums.clear();
        self.residual
            .par_chunks(CHUNK)
            .map(|chunk| chunk.iter().map(|r| r.max(0.0)).sum::<f64>())
            .collect_into_vec(&mut self.chunk_sums);
        let n = self.residual.len().max(1) as f64;
        let mean = self.chunk_sums.iter().sum::<f64>() / n / rest_density;
        match solve {
            Solve::Density | Solve::Correction => mean,
            Solve::Divergence => mean * dt,
        }
    }
}

impl Solve {
    /// The solve's `1 / d_i`: the correction's own (its walls' term `B^ρ`), or the pressure
    /// solves'.
    fn factor<'a>(self, pressure: &'a [f64], correction: &'a [f64]) -> &'a [f64] {
        match self {
            Solve::Correction => correction,
            Solve::Density | Solve::Divergence => pressure,
        }
    }
}

/// Which residual [`Dfsph::residuals`] computes.
#[derive(Copy, Clone)]
enum Residual {
    /// `ρ − ρ0`: the correction's, from a zero velocity (no pass over the pairs).
    Density,
    /// `Dρ/Dt`: the divergence-free solve's.
    Divergence,
    /// `dt Dρ/Dt`: the constant-density solve's, the density error being the correction's.
    Rate,
}

/// `a · b`, summed over fixed chunks in chunk order (the same bytes at any thread count).
fn dot(chunk_sums: &mut Vec<f64>, a: &[f64], b: &[f64]) -> f64 {
    chunk_sums.clear();
    a.par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>())
        .collect_into_vec(chunk_sums);
    chunk_sums.iter().sum()
}

/// How full particle `i`'s neighbourhood is, `(n_i + 1) / 27 + Λ_i` ([`MIN_FILL`]).
fn fill(fluid: &Fluid, i: usize) -> f64 {
    (fluid.lists.neighbours(i).len() + 1) as f64 / LATTICE_SITES + fluid.wall_volume[i]
}

/// Zeroes the entries of the particles that are not unknowns.
fn mask(values: &mut [f64], active: &[bool]) {
    values
        .par_iter_mut()
        .zip(active.par_iter())
        .for_each(|(v, &a)| {
            if !a {
                *v = 0.0
            }
        });
}

/// The Jacobi preconditioner: `z_i = r_i / (c d_i)`.
fn precondition(z: &mut Vec<f64>, residual: &[f64], factor: &[f64], per_kappa: f64) {
    z.resize(residual.len(), 0.0);
    z.par_iter_mut()
        .zip(residual.par_iter().zip(factor.par_iter()))
        .for_each(|(z, (r, f))| *z = r * f / per_kappa);
}

/// The kernel gradient of the solves (module doc: the density's own).
#[inline(always)]
fn widen(g: &[f32; 3]) -> Vec3 {
    Vec3::new(g[0] as f64, g[1] as f64, g[2] as f64)
}

/// `Dρ_i/Dt` (module doc), kg/(m³ s).
#[inline]
fn density_rate(fluid: &Fluid, velocities: &[Vec3], i: usize) -> f64 {
    let v_i = velocities[i];
    let mut rate = 0.0;
    for (&j, g) in fluid.lists.neighbours(i).iter().zip(fluid.gradients(i)) {
        rate += (v_i - velocities[j as usize]).dot(&widen(g));
    }
    rate * fluid.mass + fluid.rest_density * v_i.dot(&fluid.wall_gradient[i])
}

/// `v_i += dt a_i` with the pressure accelerations of `kappa` (module doc).
fn apply_pressure(fluid: &Fluid, kappa: &[f64], dt: f64, velocities: &mut [Vec3]) {
    velocities
        .par_iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v += pressure_change(fluid, kappa, dt, i));
}

/// `dt a_i` of particle `i` under the pressures of `kappa`, m/s (module doc).
#[inline]
fn pressure_change(fluid: &Fluid, kappa: &[f64], dt: f64, i: usize) -> Vec3 {
    let k_i = kappa[i];
    let mut sum = Vec3::zeros();
    // No test for a zero `κ_i + κ_j`: with a partial set of unknowns the branch mispredicts.
    for (&j, g) in fluid.lists.neighbours(i).iter().zip(fluid.gradients(i)) {
        sum += widen(g) * (k_i + kappa[j as usize]);
    }
    let wall = fluid.wall_gradient[i] * (k_i * fluid.rest_density);
    -(sum * fluid.mass + wall) * (fluid.gradient_scale * dt)
}

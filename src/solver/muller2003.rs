//! Density, pressure and accelerations of Müller et al. 2003 (METHOD.md section 1, Eqs 4, 10,
//! 12–17), with Monaghan's artificial viscosity.
//!
//! What it does, for every particle `i` (in parallel, summing over its neighbours in ascending
//! index, so the result is the same whatever the thread count):
//! - density (Eq 4) `ρ_i = m W(0) + Σ_j m W_poly6(r_ij)`, then pressure from the equation of
//!   state (Eq 13 or Tait, negative pressures clamped to 0, see `eos.rs`);
//! - pressure (Eq 14, see "Choice" below) `f_i^p = −Σ_j m (p_i + p_j) / ρ_j ∇W_spiky`;
//! - viscosity (Eq 15) `f_i^v = μ Σ_j m (v_j − v_i) / ρ_j ∇²W_visc`;
//! - surface tension (Eqs 12, 16, 17), only when enabled: colour-field normal
//!   `n = Σ_j m/ρ_j ∇W_poly6`, curvature term `∇²c = Σ_j m/ρ_j ∇²W_poly6` (the self term
//!   included: `c_s` sums over all particles), `f^s = −σ ∇²c n/|n|` where `|n| > threshold`;
//! - artificial viscosity (Monaghan 1992), an acceleration, only for approaching pairs:
//!   `Π_ij = −α c h (v_ij·x_ij) / ((r² + 0.01 h²) ρ̄_ij)`, `a_i −= Σ_j m Π_ij ∇W_spiky`, with `h`
//!   the support radius, `c` the speed of sound and `1/ρ̄_ij = (1/ρ_i + 1/ρ_j) / 2` (the mean of
//!   the inverses: symmetric like Monaghan's `2 / (ρ_i + ρ_j)`, equal to it to second order in
//!   the density difference, and free of a division per pair);
//! - acceleration (Eq 10) `a_i = (f^p + f^v + f^s) / ρ_i + a^Π + g`.
//!
//! Every pair term of pressure, viscosity and artificial viscosity is antisymmetric under
//! `i ↔ j` once multiplied by `m / ρ_i`, so momentum is conserved (tests/sph_physics.rs).
//!
//! Choice: Eq 14 as printed averages the pressures, `(p_i + p_j) / 2`. In the interior
//! `Σ_j m/ρ_j ∇W ≈ 0`, so the printed form is `−½ ∇p`: half the pressure gradient, and a
//! hydrostatic column would settle at twice the true pressure. We drop the ½, which keeps the
//! symmetry (and momentum conservation) and gives `−∇p`: `pressure_force_is_the_gradient` below
//! checks it on a lattice against an independent sum, and the hydrostatic test
//! (tests/sph_physics.rs) settles at dp/dz = 1.086 ρ g (the kernel's gradient moment and a
//! 1 % density excess, explained there), where the printed form would give about twice that.
//!
//! Cost per pair: one square root and one division (shared by `1/r` and the artificial
//! viscosity's `1/(r² + ε)`); `1/ρ_j` is computed once per particle.
//!
//! Precision (a measured choice): the force pass's pair terms are single precision, eight
//! neighbours at a time in SIMD lanes, from differences taken in f64 and summed in f64; the
//! density, the positions, velocities and the sums stay f64. Against the all-f64 pass: 0.76 of
//! the wall time of a 107 200-particle dam break (`simulate` as a process, median of 7 paired
//! runs); the quick validation report's figures are the same to their printed digits where the
//! distance method is not involved and within the run-to-run noise where it is (the
//! hydrostatic column's dp/dz, pooled over four half-second windows and three perturbed
//! scenes, +1.1 % against +3.5 % with f64, the windows themselves spreading by ±10 %).
//! What it does not do: find neighbours (`neighbours`), or integrate in time (`solver`).

use super::parameters::FluidParameters;
use crate::geometry::Vec3;
use crate::kernels::Kernels;
use crate::neighbours::NeighbourLists;
use rayon::prelude::*;
use wide::{f32x8, f64x4};

/// Per-particle quotients the pair loop of the force pass would otherwise divide for again
/// and again (once per particle instead of once per pair).
#[derive(Default, Debug)]
pub(crate) struct Quotients {
    /// `1 / ρ_j`.
    inverse_density: Vec<f64>,
}

impl Quotients {
    /// `1 / ρ_j` of the last update.
    pub fn inverse_density(&self) -> &[f64] {
        &self.inverse_density
    }

    pub fn update(&mut self, density: &[f64]) {
        density
            .par_iter()
            .map(|rho| 1.0 / rho)
            .collect_into_vec(&mut self.inverse_density);
    }
}

/// Eq 4 and the equation of state, into `density` and `pressure`.
pub(crate) fn density_and_pressure(
    params: &FluidParameters,
    kernels: &Kernels,
    lists: &NeighbourLists,
    positions: &[Vec3],
    density: &mut [f64],
    pressure: &mut [f64],
) {
    let m = params.particle_mass;
    let self_term = kernels.poly6(0.0);
    density
        .par_iter_mut()
        .zip(pressure.par_iter_mut())
        .enumerate()
        .for_each(|(i, (rho, p))| {
            let x = positions[i];
            let mut sum = self_term;
            for &j in lists.neighbours(i) {
                sum += kernels.poly6((x - positions[j as usize]).norm_squared());
            }
            *rho = m * sum;
            *p = params.equation_of_state.pressure(*rho, params.rest_density);
        });
}

/// The per-pair constants of the force pass.
struct ForceTerms<'a> {
    kernels: &'a Kernels,
    mass: f64,
    viscosity: f64,
    /// `α c h`, m²/s.
    artificial: f64,
    /// `0.01 h²`, m².
    epsilon: f64,
    tension_coefficient: f64,
    tension_threshold: f64,
    gravity: Vec3,
    /// The solver's pressure-gradient scale times the mass, kg.
    scaled_mass: f64,
}

/// What the force pass reads.
pub(crate) struct State<'a> {
    pub lists: &'a NeighbourLists,
    pub positions: &'a [Vec3],
    pub velocities: &'a [Vec3],
    pub pressure: &'a [f64],
    pub quotients: &'a Quotients,
    /// Per particle, the kernel gradient correction `L_i` that replaces the scalar scale.
    pub correction: Option<&'a [Matrix3]>,
}

/// A 3 × 3 matrix.
pub(crate) type Matrix3 = nalgebra::Matrix3<f64>;

/// The kernel gradient correction (Bonet & Lok 1999) of every particle into `out`:
/// `L_i = (Σ_j (m/ρ_j) |∇W_ij| / r_ij x_ij ⊗ x_ij + M_w,i)⁻¹`, the inverse of the spiky
/// gradient's first moment over the fluid neighbours plus the walls' moment `M_w` (0 away from
/// walls), so that the corrected gradient of a linear field is exact whatever the particles'
/// arrangement. Where the moment is nearly singular (fewer than a third of the lattice's
/// neighbours in some direction: a lone particle, a thin jet), `fallback · I`.
pub(crate) fn gradient_corrections(
    params: &FluidParameters,
    kernels: &Kernels,
    state: &State,
    walls: (&[u32], &[crate::volume_map::WallFields]),
    fallback: f64,
    out: &mut Vec<Matrix3>,
) {
    let m = params.particle_mass;
    let inverse_density = &state.quotients.inverse_density;
    state
        .positions
        .par_iter()
        .enumerate()
        .map(|(i, x_i)| {
            let mut moment = Matrix3::zeros();
            for &j in state.lists.neighbours(i) {
                let j = j as usize;
                let x_ij = x_i - state.positions[j];
                let r_sq = x_ij.norm_squared();
                if r_sq == 0.0 {
                    continue;
                }
                let weight = -kernels.spiky_gradient_factor(r_sq.sqrt()) * m * inverse_density[j];
                moment += x_ij * x_ij.transpose() * weight;
            }
            moment
        })
        .collect_into_vec(out);
    for (&i, fields) in walls.0.iter().zip(walls.1) {
        let w = &fields.moment;
        out[i as usize] += Matrix3::new(w[0], w[3], w[4], w[3], w[1], w[5], w[4], w[5], w[2]);
    }
    // The lattice's moment is 1 / fallback on each axis: a third of it, cubed.
    let floor = (1.0 / (3.0 * fallback)).powi(3);
    out.par_iter_mut().for_each(|moment| {
        *moment = if moment.determinant() > floor {
            moment
                .try_inverse()
                .unwrap_or(Matrix3::identity() * fallback)
        } else {
            Matrix3::identity() * fallback
        }
    });
}

/// Eq 10 into `acceleration`; with `only`, of the particles it marks (zero for the others:
/// a rank's ghosts, whose forces it never uses).
pub(crate) fn accelerations(
    params: &FluidParameters,
    kernels: &Kernels,
    state: &State,
    acceleration: &mut [Vec3],
    only: Option<&[bool]>,
) {
    let h = params.support_radius;
    let terms = ForceTerms {
        kernels,
        mass: params.particle_mass,
        viscosity: params.viscosity,
        artificial: params.artificial_viscosity * params.equation_of_state.speed_of_sound() * h,
        epsilon: 0.01 * h * h,
        tension_coefficient: params.surface_tension.map_or(0.0, |t| t.coefficient),
        tension_threshold: params.surface_tension.map_or(0.0, |t| t.threshold),
        gravity: params.gravity,
        scaled_mass: params.particle_mass * params.pressure_gradient_scale,
    };
    // Monomorphised variants: a feature that is off costs nothing in the pair loop.
    let row: fn(&ForceTerms, &State, usize) -> Vec3 = match (
        params.surface_tension.is_some(),
        params.artificial_viscosity > 0.0,
    ) {
        (false, false) => acceleration_of::<false, false>,
        (false, true) => acceleration_of::<false, true>,
        (true, false) => acceleration_of::<true, false>,
        (true, true) => acceleration_of::<true, true>,
    };
    acceleration.par_iter_mut().enumerate().for_each(|(i, a)| {
        *a = if only.is_none_or(|marked| marked[i]) {
            row(&terms, state, i)
        } else {
            Vec3::zeros()
        }
    });
}

/// The continuity equation with density diffusion (see [`FluidParameters::density_diffusion`])
/// into `rates`, kg/(m³ s): `dρ_i/dt = s Σ_j m (v_i − v_j)·∇W_ij + 2δhc Σ_j (m/ρ_j)
/// (ρ_j − ρ_i − ρ^H_ji) |∇W_ij| / r_ij`, spiky gradient, `s` the pressure-gradient scale,
/// `ρ^H_ji = ρ_i g·(x_j − x_i) / (dp/dρ)_i` the hydrostatic density difference.
pub(crate) fn density_rates(
    params: &FluidParameters,
    kernels: &Kernels,
    lists: &NeighbourLists,
    positions: &[Vec3],
    velocities: &[Vec3],
    (density, inverse_density): (&[f64], &[f64]),
    rates: &mut [f64],
) {
    let h = params.support_radius;
    let c = params.equation_of_state.speed_of_sound();
    let scaled_mass = params.particle_mass * params.pressure_gradient_scale;
    let diffusion = 2.0 * params.density_diffusion * h * c * params.particle_mass;
    let (eos, rho0) = (params.equation_of_state, params.rest_density);
    let row = |i: usize| {
        let (x_i, v_i, rho_i) = (positions[i], velocities[i], density[i]);
        // ρ^H_ji = −(ρ_i g / c_i²)·x_ij: the hydrostatic part of a density difference, with the
        // particle's own density and local dp/dρ (with c at ρ0 instead, the Tait column at rest
        // settled 3 % steep at mid-depth: 6 (ρ − ρ0)/ρ0 of its pressure derivative).
        let hydrostatic = params.gravity * (rho_i / eos.pressure_derivative(rho_i, rho0));
        let mut divergence = 0.0;
        let mut smoothing = 0.0;
        for &j in lists.neighbours(i) {
            let j = j as usize;
            let x_ij = x_i - positions[j];
            let r_sq = x_ij.norm_squared();
            if r_sq == 0.0 {
                continue;
            }
            let factor = kernels.spiky_gradient_factor(r_sq.sqrt());
            divergence += (v_i - velocities[j]).dot(&x_ij) * factor;
            if diffusion > 0.0 {
                let dynamic = density[j] - rho_i + hydrostatic.dot(&x_ij);
                smoothing -= dynamic * factor * inverse_density[j];
            }
        }
        divergence * scaled_mass + diffusion * smoothing
    };
    rates
        .par_iter_mut()
        .enumerate()
        .for_each(|(i, rate)| *rate = row(i));
}

/// Eq 10 for particle `i`. The pair terms are computed in single precision, eight neighbours
/// at a time in SIMD lanes (`wide::f32x8`), from the differences `x_i − x_j`, `v_i − v_j` taken
/// in f64 (so their precision does not depend on how far the particles are from the origin),
/// and summed in f64. Every pair term of pressure, viscosity and artificial viscosity is the
/// same f32 expression of `i` and `j` in either order (`(p_i + p_j) (1/ρ_i · 1/ρ_j)`, and
/// `x_ji = −x_ij` exactly), so the term of `j` on `i` is exactly minus that of `i` on `j`, and
/// f64 sums keep the momentum to f64 round-off (tests/sph_physics.rs). Each lane sums every
/// eighth neighbour in ascending order and the lanes are added in a fixed order: the result
/// does not depend on the thread count. A block that is not full pads its lanes with zero
/// differences and no density, which add nothing (`r = 0` has no gradient term).
#[inline(always)]
fn acceleration_of<const TENSION: bool, const ARTIFICIAL: bool>(
    t: &ForceTerms,
    s: &State,
    i: usize,
) -> Vec3 {
    let k = t.kernels;
    let x_i = s.positions[i];
    let v_i = s.velocities[i];
    let inverse_rho_i = s.quotients.inverse_density[i];
    let splat = f32x8::splat;
    let h = splat(k.support_radius as f32);
    let h2 = splat(k.support_radius_sq as f32);
    let p_i = splat(s.pressure[i] as f32);
    let inv_i = splat(inverse_rho_i as f32);
    let spiky = splat(-k.spiky_gradient_coefficient() as f32);
    let viscous = splat(k.viscosity_laplacian_coefficient() as f32);
    let poly6 = splat(-k.poly6_gradient_coefficient() as f32);
    // Pressure and artificial viscosity both act along x_ij: one scalar per pair, one sum.
    let mut radial_sum = [f64x4::ZERO; 3];
    let mut viscosity_sum = [f64x4::ZERO; 3];
    let mut normal = [f64x4::ZERO; 3];
    let mut curvature = f64x4::ZERO;
    for block in s.lists.neighbours(i).chunks(8) {
        let mut x_ij = [[0f32; 8]; 3];
        let mut v_ij = [[0f32; 8]; 3];
        let mut inv_j = [0f32; 8];
        let mut p_j = [0f32; 8];
        for (l, &j) in block.iter().enumerate() {
            let j = j as usize;
            let (dx, dv) = (x_i - s.positions[j], v_i - s.velocities[j]);
            for a in 0..3 {
                x_ij[a][l] = dx[a] as f32;
                v_ij[a][l] = dv[a] as f32;
            }
            inv_j[l] = s.quotients.inverse_density[j] as f32;
            p_j[l] = s.pressure[j] as f32;
        }
        let x_ij = x_ij.map(f32x8::new);
        let v_ij = v_ij.map(f32x8::new);
        let (inv_j, p_j) = (f32x8::new(inv_j), f32x8::new(p_j));
        let r_sq = x_ij[0] * x_ij[0] + x_ij[1] * x_ij[1] + x_ij[2] * x_ij[2];
        if TENSION {
            let d = h2 - r_sq;
            let g = poly6 * d * d * inv_j;
            for a in 0..3 {
                add_lanes(&mut normal[a], x_ij[a] * g);
            }
            let laplacian = poly6 * d * (splat(3.0) * h2 - splat(7.0) * r_sq) * inv_j;
            add_lanes(&mut curvature, laplacian);
        }
        // Coincident particles (and the padding) have no direction between them: no gradient
        // term, no viscosity.
        let apart = r_sq.simd_gt(f32x8::ZERO);
        let r = r_sq.sqrt();
        let inverse_rho_ij = inv_i * inv_j;
        let mut coefficient = (p_i + p_j) * inverse_rho_ij;
        let inverse_r = if ARTIFICIAL {
            // One division gives both 1/r and 1/(r² + ε h²).
            let softened = r_sq + splat(t.epsilon as f32);
            let q = f32x8::ONE / (r * softened);
            let approach =
                (v_ij[0] * x_ij[0] + v_ij[1] * x_ij[1] + v_ij[2] * x_ij[2]).min(f32x8::ZERO);
            let mean_inverse_rho = splat(0.5) * (inv_i + inv_j);
            coefficient -= splat(t.artificial as f32) * approach * (r * q) * mean_inverse_rho;
            softened * q
        } else {
            f32x8::ONE / r
        };
        let d = h - r;
        let factor = apart.bitselect(spiky * d * d * inverse_r * coefficient, f32x8::ZERO);
        let laplacian = apart.bitselect(viscous * d * inverse_rho_ij, f32x8::ZERO);
        for a in 0..3 {
            add_lanes(&mut radial_sum[a], x_ij[a] * factor);
            // v_j − v_i
            add_lanes(&mut viscosity_sum[a], -(v_ij[a] * laplacian));
        }
    }
    let total = |v: [f64x4; 3]| Vec3::new(sum_lanes(v[0]), sum_lanes(v[1]), sum_lanes(v[2]));
    let (radial_sum, viscosity_sum) = (total(radial_sum), total(viscosity_sum));
    let m = t.mass;
    let gradient = match s.correction {
        Some(correction) => correction[i] * radial_sum * m,
        None => radial_sum * t.scaled_mass,
    };
    let mut acceleration = t.gravity - gradient + viscosity_sum * (t.viscosity * m);
    if TENSION {
        let normal = total(normal) * m;
        let curvature = (k.poly6_laplacian(0.0) * inverse_rho_i + sum_lanes(curvature)) * m;
        let length = normal.norm();
        if length > t.tension_threshold && length > 0.0 {
            acceleration -= normal * (t.tension_coefficient * curvature / length * inverse_rho_i);
        }
    }
    acceleration
}

/// Adds eight f32 lanes into four f64 lanes (lane `l` into `l % 4`), exactly: an f32 converts
/// to f64 without rounding.
#[inline(always)]
fn add_lanes(sum: &mut f64x4, lanes: f32x8) {
    let v = lanes.to_array();
    *sum += f64x4::new([v[0] as f64, v[1] as f64, v[2] as f64, v[3] as f64]);
    *sum += f64x4::new([v[4] as f64, v[5] as f64, v[6] as f64, v[7] as f64]);
}

/// The lanes' sum in a fixed order.
#[inline(always)]
fn sum_lanes(v: f64x4) -> f64 {
    let [a, b, c, d] = v.to_array();
    (a + b) + (c + d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eos::EquationOfState;
    use crate::neighbours::{NeighbourMethod, NeighbourSearch};

    /// On a lattice (spacing s, h = 2.5 s) with a linear pressure field `p = G z` and density
    /// set to ρ0, the acceleration of an interior particle is −G/ρ0 (times the lattice moment)
    /// along z: the force is the pressure gradient, not half of it (Eq 14 as printed).
    #[test]
    fn pressure_force_is_the_gradient() {
        let s = 0.1;
        let n = 14;
        let positions: Vec<Vec3> = (0..n * n * n)
            .map(|q| Vec3::new((q % n) as f64, ((q / n) % n) as f64, (q / (n * n)) as f64) * s)
            .collect();
        let mut params = FluidParameters::water(s, 20.0);
        params.support_radius = 2.5 * s;
        params.viscosity = 0.0;
        params.artificial_viscosity = 0.0;
        params.gravity = Vec3::zeros();
        params.equation_of_state = EquationOfState::Linear { stiffness: 1.0 };
        let kernels = Kernels::new(params.support_radius);
        let mut search = NeighbourSearch::new(
            NeighbourMethod::AllPairs,
            params.support_radius,
            Vec3::repeat(-1.0),
            Vec3::repeat(2.0),
        )
        .unwrap();
        let lists = search.build(&positions).unwrap().clone();
        let gradient = 5000.0; // Pa/m
        let density = vec![params.rest_density; positions.len()];
        let pressure: Vec<f64> = positions.iter().map(|x| gradient * x.z).collect();
        let velocities = vec![Vec3::zeros(); positions.len()];
        let mut acceleration = vec![Vec3::zeros(); positions.len()];
        let mut quotients = Quotients::default();
        quotients.update(&density);
        let state = State {
            lists: &lists,
            positions: &positions,
            velocities: &velocities,
            pressure: &pressure,
            quotients: &quotients,
            correction: None,
        };
        accelerations(&params, &kernels, &state, &mut acceleration, None);
        let centre = 7 + n * (7 + n * 7);
        // On a lattice the force is −G/ρ0 times the lattice moment M = s³ Σ_j z_j² |∇W(r_j)|/r_j
        // of the spiky gradient, which the integral makes 1; summed independently (by hand, in
        // Python, over the integer points closer than 2.5): M = 0.949828 (a 5 % discretisation
        // error of the spiky kernel at h = 2.5 s; 0.9563 at 2 s, 0.9972 at 4 s). The printed
        // Eq 14 would give half of this. Tolerance 1e-5 relative: M is quoted to 6 digits.
        // The moment is per volume s³ of a particle; the force carries m / ρ0 instead.
        let volume_ratio = params.particle_mass / (params.rest_density * s.powi(3));
        let expected = -gradient / params.rest_density * 0.949828 * volume_ratio;
        let a = acceleration[centre];
        assert!(
            (a.z - expected).abs() < 1e-5 * expected.abs(),
            "{a:?} vs {expected}"
        );
        assert!(a.x.abs() < 1e-9 && a.y.abs() < 1e-9, "{a:?}");
    }
}

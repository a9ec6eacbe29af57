//! The fluid's physical parameters and the time-stepping choice (METHOD.md section 1).
//!
//! What it does: holds what a scene states about the fluid (rest density, particle mass,
//! support radius, viscosities, surface tension, equation of state, gravity) and how the time
//! step is chosen, and validates them with messages that name the field. Also the mass rule for
//! particles laid on a cubic lattice: `m = ρ0 / Σ_j W_poly6(|x_i − x_j|, h)`, so that a particle
//! inside the lattice at rest has exactly the rest density under Eq 4, see
//! [`particle_mass_for_spacing`].
//!
//! What it does not do: read scene files (the scene loader builds these structs).

use crate::eos::EquationOfState;
use crate::geometry::Vec3;
use serde::{Deserialize, Serialize};

/// Default artificial viscosity α (Monaghan 1992), dimensionless. Measured need: see the
/// solver's module doc (a dam break at α = 0 blows up to 3.7 × the free-fall speed within
/// 0.3 s; at 0.05 the fastest particle stays at the free-fall speed).
pub const DEFAULT_ARTIFICIAL_VISCOSITY: f64 = 0.05;

/// Default CFL number λ_v of [`TimeStepping::Adaptive`], on the support radius `h`
/// (`dt ≤ λ_v h / (c + v_max)`; 0.2 on `h` is Monaghan's 0.4 on the smoothing length `h/2`).
pub const DEFAULT_CFL: f64 = 0.2;

/// Default force factor λ_f (`dt ≤ λ_f √(h / a_max)`; 0.2 on `h` is ≈ Monaghan's 0.25 on
/// `h/2`, rounded down).
pub const DEFAULT_FORCE_FACTOR: f64 = 0.2;

/// Colour-field surface tension (Eqs 12, 16, 17).
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceTension {
    /// σ, N/m (water–air: 0.0728).
    pub coefficient: f64,
    /// The force acts only where `|n| = |∇c_s|` exceeds this, 1/m (a fraction of `1/h`, e.g.
    /// `0.5 / h`, keeps it to the surface layer, where `|n|` is of order `1/h`).
    pub threshold: f64,
}

/// How the density is found (METHOD.md section 1).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DensityModel {
    /// Eq 4, the paper's: `ρ_i = Σ_j m W_poly6`, every step from the positions.
    #[default]
    Summation,
    /// The continuity equation `dρ_i/dt = Σ_j m (v_i − v_j)·∇W_ij` (plus the walls' term),
    /// integrated with the velocities: the standard of engineering WCSPH (Monaghan 1994;
    /// DualSPHysics). A fluid at rest keeps its density wherever it is, so a wall model's
    /// continuous boundary integrals need not match the fluid's discrete sums, and a free
    /// surface keeps the rest density.
    Continuity,
}

/// The fluid as the solver sees it. Units: SI.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct FluidParameters {
    /// ρ0, kg/m³ (water: 1000).
    pub rest_density: f64,
    /// m, kg: [`particle_mass_for_spacing`] for particles on a lattice.
    pub particle_mass: f64,
    /// h, m: neighbours are closer than `h`. With `h = 2 s` (s the lattice spacing) a particle
    /// has ≈ 30 neighbours.
    pub support_radius: f64,
    /// μ, dynamic viscosity, Pa·s (water at 20 °C: 1.0e-3), Eq 15.
    pub viscosity: f64,
    /// α, Monaghan's artificial viscosity, dimensionless; 0 turns it off.
    pub artificial_viscosity: f64,
    /// `None`: no surface tension, and no cost.
    pub surface_tension: Option<SurfaceTension>,
    pub equation_of_state: EquationOfState,
    /// g, m/s² (the world is Z up: `(0, 0, −9.81)`).
    pub gravity: Vec3,
    /// Factor on the pressure (and artificial-viscosity) gradient sums, dimensionless: 1 is
    /// Eq 14 as the solver writes it; [`lattice_gradient_scale`] makes the sum exact for a
    /// linear pressure field on the initial lattice.
    pub pressure_gradient_scale: f64,
    /// The kernel gradient correction per particle in place of the scalar scale (which stays the
    /// fallback where a particle's neighbourhood is too sparse to invert).
    pub kernel_correction: bool,
    pub density_model: DensityModel,
    /// δ of the density diffusion (Molteni & Colagrossi 2009, in the hydrostatically
    /// consistent form of Fourtakas et al. 2019), dimensionless; 0 turns it off. Only with
    /// [`DensityModel::Continuity`]: `dρ_i/dt += δ h c Σ_j (m/ρ_j) 2 (ρ_j − ρ_i − ρ^H_ji)
    /// |∇W_ij| / r_ij`, with `ρ^H_ji = ρ_i g·(x_j − x_i) / (dp/dρ)_i` the hydrostatic
    /// difference (Fourtakas et al. linearise at ρ0; at the particle's own density the Tait
    /// column at rest keeps its gradient, measured below).
    pub density_diffusion: f64,
}

/// The mass, kg, that gives a particle inside a cubic lattice of pitch `spacing` (m) exactly
/// the rest density `rest_density` (kg/m³) under the poly6 density sum of Eq 4 with support
/// radius `support_radius` (m): `m = ρ0 / Σ_j W_poly6(|x_i − x_j|, h)`, the sum over every site
/// of the infinite lattice around one site, the site itself included (sites at `h` or farther
/// add nothing).
///
/// Why not `m = ρ0 s³` (each particle carrying its cell's volume of water): the lattice sum
/// `s³ Σ_j W` is not 1 but 1.0098 at `h = 2 s` (0.9954 at 2.5 s, 1.0022 at 3 s), so the lattice
/// would start 1 % over density, which the Tait equation of state (`B = ρ0 c² / 7`) turns into
/// a spurious pressure larger than the hydrostatic one of a half-metre column: the column
/// bursts at release. With this mass the lattice starts at rest density and zero pressure.
///
/// Cost: `(2 ⌊h / s⌋ + 1)³` kernel evaluations (125 at `h = 2 s`), in a fixed order (the result
/// is deterministic). Returns NaN unless both lengths are positive and finite.
pub fn particle_mass_for_spacing(rest_density: f64, spacing: f64, support_radius: f64) -> f64 {
    match lattice_sites(spacing, support_radius) {
        Some((kernels, sites)) => {
            rest_density
                / sites
                    .iter()
                    .map(|&(_, r_sq)| kernels.poly6(r_sq))
                    .sum::<f64>()
        }
        None => f64::NAN,
    }
}

/// The inverse of the spiky gradient's lattice moment `M = (m / ρ0) Σ_j (−W'(r_j)) z_j² / r_j`
/// over the cubic lattice of pitch `spacing` around one site (the mass from
/// [`particle_mass_for_spacing`]): the factor that makes `−Σ_j m (p_i + p_j)/(ρ_i ρ_j) ∇W` equal
/// to `−∇p / ρ` for a linear pressure field on the lattice. The integral makes `M` 1; the
/// lattice sum is 0.9563 at `h = 2 s` (0.9498 at 2.5 s, 0.9972 at 4 s): uncorrected, a
/// hydrostatic column settles at `dp/dz = ρ g / M`, 4.6 % steep at `h = 2 s`. NaN unless both
/// lengths are positive and finite.
pub fn lattice_gradient_scale(spacing: f64, support_radius: f64) -> f64 {
    lattice_moment_scale(spacing, support_radius, poly6, |kernels, r_sq| {
        kernels.spiky_gradient_factor(r_sq.sqrt())
    })
}

/// The factor on the walls' volume `Λ` that gives a lattice layer half a spacing from a flat
/// wall exactly the rest density under DFSPH's density with the walls' share,
/// `Σ_j m c W_ij + β ρ0 Λ_i` (the cubic spline of [`lattice_cubic_spline_scale`]):
/// `β = D / Λ(s/2)`, `D = 1 − Σ_{k ≥ 0} W / Σ W` the cubic spline's deficit there (the
/// lattice's sites on the fluid side, over the whole lattice's) and
/// `Λ(d) = (π c / 4) ∫_d^h (h² − z²)⁴ dz` the volume map's integral over the solid beyond a
/// plane at `d` (the poly6 kernel's, `c = 315 / (64 π h⁹)`: the grid's map is built with it).
/// At `h = 2 s`, `β = 0.691`: the discrete sum misses 15.0 % of the kernel there and the map
/// adds 21.7 %, so unscaled that layer would start 6.7 % over ρ0, which an incompressible
/// solver answers with a burst of pressure. NaN unless both lengths are positive and finite.
pub fn lattice_wall_volume_scale(spacing: f64, support_radius: f64) -> f64 {
    let (s, h) = (spacing, support_radius);
    let Some((kernels, sites)) = lattice_sites(s, h) else {
        return f64::NAN;
    };
    let (mut full, mut fluid) = (0.0, 0.0);
    for &(k, r_sq) in &sites {
        let w = kernels.cubic_spline(r_sq.sqrt());
        full += w;
        if k >= 0 {
            fluid += w;
        }
    }
    let deficit = 1.0 - fluid / full;
    // Simpson's rule on [s/2, h]: the integrand is a polynomial of degree 8, so 1 000
    // intervals are exact to round-off.
    let (a, n) = (0.5 * s, 1000);
    let step = (h - a) / n as f64;
    let f = |z: f64| (h * h - z * z).powi(4);
    let mut integral = f(a) + f(h);
    for q in 1..n {
        integral += f(a + q as f64 * step) * if q % 2 == 1 { 4.0 } else { 2.0 };
    }
    integral *= step / 3.0;
    let c = 315.0 / (64.0 * std::f64::consts::PI * h.powi(9));
    let volume = std::f64::consts::PI * c / 4.0 * integral;
    deficit / volume
}

/// The factor `γ` on the volume map's gradient `G` (the spiky kernel's, the grid's) that gives
/// DFSPH's cubic spline the wall's share of a lattice layer's gradient sum half a spacing from
/// a flat wall: `γ |G(s/2)| = (m c / ρ0) Σ_{k < 0} |∇W_cubic|_z`, the sum over the lattice's
/// sites beyond the wall (the fluid sites' sum with the opposite sign, so that a pressure
/// mirrored into the wall balances the layer's own). `|G(d)| = (1.5 / h) b⁴ (4 a + 1)`,
/// `a = d / h`, `b = 1 − a` (the volume map's half-space field). At `h = 2 s`, `γ = 1.0746`:
/// the lattice's wall sites carry 0.510 / s against the map's 0.475 / s. NaN unless both lengths
/// are positive and finite.
pub fn lattice_wall_gradient_scale(spacing: f64, support_radius: f64) -> f64 {
    let (s, h) = (spacing, support_radius);
    let Some((kernels, sites)) = lattice_sites(s, h) else {
        return f64::NAN;
    };
    let (mut cubic_sum, mut wall) = (0.0, 0.0);
    for &(k, r_sq) in &sites {
        cubic_sum += kernels.cubic_spline(r_sq.sqrt());
        if k < 0 {
            // |∂W/∂z| at the site `k s` below: the gradient's factor times the offset's z.
            let z = Vec3::new(0.0, 0.0, k as f64 * s);
            wall += kernels.cubic_spline_gradient(&z, r_sq).norm();
        }
    }
    // m c / ρ0 = (1 / Σ W_poly6) (Σ W_poly6 / Σ W_cubic), the calibrated mass and scale.
    let wall = wall / cubic_sum;
    let a = 0.5 * s / h;
    let b = 1.0 - a;
    wall / (1.5 / h * b.powi(4) * (4.0 * a + 1.0))
}

/// `1 / M`, `M = (m / ρ0) Σ_j (−f(r_j²)) z_j²` over the lattice, `f` the gradient's factor
/// (`∇W = f r⃗`).
fn lattice_moment_scale(
    spacing: f64,
    support_radius: f64,
    kernel: impl Fn(&crate::kernels::Kernels, f64) -> f64,
    factor: impl Fn(&crate::kernels::Kernels, f64) -> f64,
) -> f64 {
    let Some((kernels, sites)) = lattice_sites(spacing, support_radius) else {
        return f64::NAN;
    };
    // m / ρ0 = 1 / Σ W (the calibrated mass per unit rest density).
    let mut density_sum = 0.0;
    let mut moment = 0.0;
    for &(k, r_sq) in &sites {
        density_sum += kernel(&kernels, r_sq);
        if r_sq > 0.0 {
            let z = k as f64 * spacing;
            moment -= factor(&kernels, r_sq) * z * z;
        }
    }
    density_sum / moment
}

/// The poly6 kernel of the lattice sums.
fn poly6(kernels: &crate::kernels::Kernels, r_sq: f64) -> f64 {
    kernels.poly6(r_sq)
}

/// The sites of the cubic lattice of pitch `spacing` within `support_radius` of one site, the
/// site itself included, in a fixed order (so sums over them are deterministic): each site's
/// index along z and squared distance, with the kernels of the support radius. None unless
/// both lengths are positive and finite. `(2 ⌊h / s⌋ + 1)³` candidates (125 at `h = 2 s`).
fn lattice_sites(
    spacing: f64,
    support_radius: f64,
) -> Option<(crate::kernels::Kernels, Vec<(i64, f64)>)> {
    let (s, h) = (spacing, support_radius);
    if !(s > 0.0 && s.is_finite() && h > 0.0 && h.is_finite()) {
        return None;
    }
    let kernels = crate::kernels::Kernels::new(h);
    let reach = (h / s).floor() as i64;
    let mut sites = Vec::new();
    for k in -reach..=reach {
        for j in -reach..=reach {
            for i in -reach..=reach {
                let r_sq = (i * i + j * j + k * k) as f64 * s * s;
                if r_sq < kernels.support_radius_sq {
                    sites.push((k, r_sq));
                }
            }
        }
    }
    Some((kernels, sites))
}

/// The factor `c` that gives the cubic spline the poly6 kernel's lattice sum,
/// `c Σ_j W_cubic = Σ_j W_poly6` over the lattice of [`particle_mass_for_spacing`]: with it,
/// the DFSPH density `Σ_j m c W_cubic` of the calibrated mass is the rest density on the
/// initial lattice (1.0098 at `h = 2 s`, where the cubic spline's own lattice sum is
/// 0.99997 / s³). NaN unless both lengths are positive and finite.
pub fn lattice_cubic_spline_scale(spacing: f64, support_radius: f64) -> f64 {
    match lattice_sites(spacing, support_radius) {
        Some((kernels, sites)) => {
            let poly6: f64 = sites.iter().map(|&(_, r_sq)| kernels.poly6(r_sq)).sum();
            let cubic: f64 = sites
                .iter()
                .map(|&(_, r_sq)| kernels.cubic_spline(r_sq.sqrt()))
                .sum();
            poly6 / cubic
        }
        None => f64::NAN,
    }
}

/// [`lattice_gradient_scale`] for the cubic spline scaled by [`lattice_cubic_spline_scale`]
/// (DFSPH's kernel): `1 / M` with `M = 1.0201` at `h = 2 s` (scale 0.9803).
pub fn lattice_cubic_gradient_scale(spacing: f64, support_radius: f64) -> f64 {
    lattice_moment_scale(
        spacing,
        support_radius,
        |kernels, r_sq| kernels.cubic_spline(r_sq.sqrt()),
        |kernels, r_sq| kernels.cubic_spline_gradient(&Vec3::x(), r_sq).x,
    )
}

impl FluidParameters {
    /// Water at 20 °C laid on a lattice of `spacing` m: ρ0 = 1000 kg/m³, `h = 2 s`, `m` by
    /// [`particle_mass_for_spacing`] (the lattice at rest density), μ = 1.0e-3 Pa·s, the
    /// default α, no surface tension, Tait with the given speed of sound (m/s), gravity
    /// −9.81 m/s² along z. Changing `support_radius` afterwards calls for a new mass.
    pub fn water(spacing: f64, speed_of_sound: f64) -> Self {
        let support_radius = 2.0 * spacing;
        FluidParameters {
            rest_density: 1000.0,
            particle_mass: particle_mass_for_spacing(1000.0, spacing, support_radius),
            support_radius,
            viscosity: 1.0e-3,
            artificial_viscosity: DEFAULT_ARTIFICIAL_VISCOSITY,
            surface_tension: None,
            equation_of_state: EquationOfState::Tait {
                speed_of_sound,
                gamma: crate::eos::DEFAULT_TAIT_GAMMA,
            },
            gravity: Vec3::new(0.0, 0.0, -9.81),
            pressure_gradient_scale: 1.0,
            kernel_correction: false,
            density_model: DensityModel::Summation,
            density_diffusion: 0.0,
        }
    }

    /// `Err((field, expected))` for the first parameter out of range.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let positive = |field: &str, value: f64, unit: &str| {
            if value > 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err((
                    field.to_string(),
                    format!("a positive number of {unit}, got {value}"),
                ))
            }
        };
        let non_negative = |field: &str, value: f64, unit: &str| {
            if value >= 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err((
                    field.to_string(),
                    format!("a number ≥ 0 of {unit}, got {value}"),
                ))
            }
        };
        positive("rest_density", self.rest_density, "kg/m³")?;
        positive("particle_mass", self.particle_mass, "kg")?;
        positive("support_radius", self.support_radius, "m")?;
        positive(
            "pressure_gradient_scale",
            self.pressure_gradient_scale,
            "(dimensionless)",
        )?;
        non_negative("viscosity", self.viscosity, "Pa·s")?;
        non_negative(
            "density_diffusion",
            self.density_diffusion,
            "(dimensionless)",
        )?;
        non_negative(
            "artificial_viscosity",
            self.artificial_viscosity,
            "(dimensionless)",
        )?;
        if let Some(tension) = &self.surface_tension {
            non_negative("surface_tension.coefficient", tension.coefficient, "N/m")?;
            non_negative("surface_tension.threshold", tension.threshold, "1/m")?;
        }
        self.equation_of_state.validate().map_err(|message| {
            let (field, expected) = message.split_once(": expected ").unwrap_or(("", &message));
            (format!("equation_of_state.{field}"), expected.to_string())
        })?;
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err((
                "gravity".into(),
                format!("finite m/s², got {:?}", self.gravity),
            ));
        }
        Ok(())
    }
}

/// How the solver's time step is chosen.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TimeStepping {
    /// The same `dt`, s, every step.
    Fixed { dt: f64 },
    /// The largest `dt` (s) allowed by the CFL condition `dt ≤ cfl · h / (c + v_max)`, the
    /// force criterion `dt ≤ force_factor · √(h / a_max)`, the viscous limit
    /// `dt ≤ 0.125 h² ρ0 / μ` (Morris et al. 1997) and `max_dt`.
    Adaptive {
        #[serde(default = "default_cfl")]
        cfl: f64,
        #[serde(default = "default_force_factor")]
        force_factor: f64,
        max_dt: f64,
    },
}

fn default_cfl() -> f64 {
    DEFAULT_CFL
}

fn default_force_factor() -> f64 {
    DEFAULT_FORCE_FACTOR
}

impl TimeStepping {
    /// Adaptive stepping with the default λs and the given ceiling, s.
    pub fn adaptive(max_dt: f64) -> Self {
        TimeStepping::Adaptive {
            cfl: DEFAULT_CFL,
            force_factor: DEFAULT_FORCE_FACTOR,
            max_dt,
        }
    }

    /// `Err((field, expected))` for the first parameter out of range.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let check = |field: &str, value: f64| {
            if value > 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err((field.to_string(), format!("a positive number, got {value}")))
            }
        };
        match *self {
            TimeStepping::Fixed { dt } => check("dt", dt),
            TimeStepping::Adaptive {
                cfl,
                force_factor,
                max_dt,
            } => {
                check("cfl", cfl)?;
                check("force_factor", force_factor)?;
                check("max_dt", max_dt)
            }
        }
    }
}

/// Default [`DfsphSettings::density_tolerance`]: SPlisHSPlasH's (0.01 % of ρ0).
pub const DEFAULT_DENSITY_TOLERANCE: f64 = 1e-4;
/// Default [`DfsphSettings::divergence_tolerance`]: SPlisHSPlasH's (0.1 % of ρ0 per step).
pub const DEFAULT_DIVERGENCE_TOLERANCE: f64 = 1e-3;
/// Default [`DfsphSettings::max_iterations`]: SPlisHSPlasH's.
pub const DEFAULT_MAX_ITERATIONS: u32 = 100;
/// Default [`DfsphSettings::cfl`]: a particle moves at most 0.4 spacings per step
/// (SPlisHSPlasH's rule `dt = λ 0.4 (2 r) / v_max` with its DamBreakModel's λ = 1, `2 r` the
/// spacing).
pub const DEFAULT_DFSPH_CFL: f64 = 0.4;
/// Default [`DfsphSettings::max_time_step`], s: SPlisHSPlasH's `cflMaxTimeStepSize`. It is
/// also the horizon of the CFL's `max |a_np| · max_time_step` term, so a larger ceiling
/// shortens the steps of every flow: measured, 50 ms took the 32 768 block 524 steps
/// for its first second against 490. Scenes coarser than a lab's, where the CFL step on the
/// flow and the gravity wave exceeds 5 ms, may raise it: the city flood (s = 0.6 m, 77 200
/// particles, 2 cores) with `max_time_step = 0.05` runs 15 s of flow in 92 s and 888 steps
/// (its first 3 s in 164 steps and 19 s, against 600 steps and 60 s at 5 ms, the fronts within
/// 0.3 m), against WCSPH's 151 s and 3 517 steps.
pub const DEFAULT_MAX_TIME_STEP: f64 = 0.005;
/// Default [`DfsphSettings::min_time_step`], s: SPlisHSPlasH's `cflMinTimeStepSize`.
pub const DEFAULT_MIN_TIME_STEP: f64 = 1e-4;
/// The fewest iterations of the constant-density solve (SPlisHSPlasH's `minIterations`): the
/// first only applies the warm start's correction.
pub const DENSITY_MIN_ITERATIONS: u32 = 2;
/// The fewest iterations of the divergence-free solve (SPlisHSPlasH's `minIterationsV`).
pub const DIVERGENCE_MIN_ITERATIONS: u32 = 1;

/// Which solver advances the fluid.
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum SolverKind {
    /// Weakly compressible SPH, the paper's (METHOD.md sections 1-2): an equation of state and
    /// the time stepping of [`TimeStepping`].
    #[default]
    Wcsph,
    /// Divergence-free SPH (Bender & Koschier 2015, 2017; `bender2015/`).
    Dfsph(DfsphSettings),
}

impl SolverKind {
    pub fn is_wcsph(&self) -> bool {
        *self == SolverKind::Wcsph
    }

    /// The scene's name of the kind.
    pub fn name(&self) -> &'static str {
        match self {
            SolverKind::Wcsph => "wcsph",
            SolverKind::Dfsph(_) => "dfsph",
        }
    }
}

/// The DFSPH solver's tolerances, iteration limit and time stepping.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DfsphSettings {
    /// The constant-density solve stops when the mean predicted compression
    /// `⟨max(ρ* − ρ0, 0)⟩ / ρ0` is at most this (dimensionless, 1e-4 = 0.01 %).
    pub density_tolerance: f64,
    /// The divergence-free solve stops when the mean compression rate over a step
    /// `⟨max(Dρ/Dt, 0)⟩ dt / ρ0` is at most this (dimensionless).
    pub divergence_tolerance: f64,
    /// Iterations either solve may take; a solve that has not reached its tolerance by then
    /// stops the run with an error naming this key.
    pub max_iterations: u32,
    /// λ of the step `dt = λ s / v_max` (s the particle spacing, m; v_max the fastest
    /// particle's speed plus what its non-pressure acceleration adds over `max_time_step`, at
    /// least the gravity wave's speed `√(|g| D)` over the deepest fluid block, `D` its depth).
    pub cfl: f64,
    /// The step's floor, s.
    pub min_time_step: f64,
    /// The step's ceiling, s.
    pub max_time_step: f64,
}

impl Default for DfsphSettings {
    fn default() -> Self {
        DfsphSettings {
            density_tolerance: DEFAULT_DENSITY_TOLERANCE,
            divergence_tolerance: DEFAULT_DIVERGENCE_TOLERANCE,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            cfl: DEFAULT_DFSPH_CFL,
            min_time_step: DEFAULT_MIN_TIME_STEP,
            max_time_step: DEFAULT_MAX_TIME_STEP,
        }
    }
}

impl DfsphSettings {
    /// `Err((field, expected))` for the first setting out of range.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let fraction = |field: &str, value: f64| {
            if value > 0.0 && value <= 0.1 {
                Ok(())
            } else {
                Err((
                    field.to_string(),
                    format!("a fraction of the rest density in (0, 0.1], got {value}"),
                ))
            }
        };
        fraction("density_tolerance", self.density_tolerance)?;
        fraction("divergence_tolerance", self.divergence_tolerance)?;
        if self.max_iterations < DENSITY_MIN_ITERATIONS {
            return Err((
                "max_iterations".into(),
                format!(
                    "at least {DENSITY_MIN_ITERATIONS} (the constant-density solve's minimum), got {}",
                    self.max_iterations
                ),
            ));
        }
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return Err((
                "cfl".into(),
                format!("a number in (0, 1], got {}", self.cfl),
            ));
        }
        if !(self.min_time_step > 0.0 && self.min_time_step.is_finite()) {
            return Err((
                "min_time_step".into(),
                format!("a positive number of s, got {}", self.min_time_step),
            ));
        }
        if !(self.max_time_step >= self.min_time_step && self.max_time_step.is_finite()) {
            return Err((
                "max_time_step".into(),
                format!(
                    "a number of s at least min_time_step ({} s), got {}",
                    self.min_time_step, self.max_time_step
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The cubic spline written out here (not `Kernels`'s), for sums over the lattice.
    fn cubic(r: f64, h: f64) -> f64 {
        let q = r / h;
        let sigma = 8.0 / (PI * h * h * h);
        if q <= 0.5 {
            sigma * (6.0 * q * q * q - 6.0 * q * q + 1.0)
        } else if q < 1.0 {
            2.0 * sigma * (1.0 - q).powi(3)
        } else {
            0.0
        }
    }

    /// `dW/dr` of [`cubic`].
    fn cubic_derivative(r: f64, h: f64) -> f64 {
        let q = r / h;
        let sigma = 8.0 / (PI * h * h * h);
        if q <= 0.5 {
            sigma * (18.0 * q * q - 12.0 * q) / h
        } else if q < 1.0 {
            -6.0 * sigma * (1.0 - q).powi(2) / h
        } else {
            0.0
        }
    }

    /// The lattice of pitch `s` around the origin within `h`: offsets in units of `s`.
    fn sites(s: f64, h: f64) -> Vec<[f64; 3]> {
        let reach = (h / s).ceil() as i32;
        let mut out = Vec::new();
        for i in -reach..=reach {
            for j in -reach..=reach {
                for k in -reach..=reach {
                    let x = [i as f64 * s, j as f64 * s, k as f64 * s];
                    if (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() < h {
                        out.push(x);
                    }
                }
            }
        }
        out
    }

    // Sums of ~100 terms of order 1: round-off is ~1e-14 relative.
    const ROUND_OFF: f64 = 1e-12;

    /// With the calibrated mass and `c`, DFSPH's density of a lattice site is the rest density.
    #[test]
    fn the_scaled_cubic_spline_gives_the_rest_density_on_the_lattice() {
        for (s, h) in [(0.02, 0.04), (0.01, 0.025), (1.0, 3.0)] {
            let mass = particle_mass_for_spacing(1000.0, s, h);
            let c = lattice_cubic_spline_scale(s, h);
            let density: f64 = sites(s, h)
                .iter()
                .map(|x| mass * c * cubic((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt(), h))
                .sum();
            assert!(
                (density / 1000.0 - 1.0).abs() < ROUND_OFF,
                "s {s}, h {h}: {density}"
            );
        }
    }

    /// A linear pressure `p = ρ0 g z` on the lattice: DFSPH's pressure acceleration with the
    /// scale, `−s Σ_j m c (κ_i + κ_j) ∇W_ij` with `κ = p / ρ0²`, is `−g ẑ` at a site.
    #[test]
    fn the_cubic_gradient_scale_makes_a_linear_pressure_exact() {
        let (rho0, g) = (1000.0, 9.81);
        for (s, h) in [(0.02, 0.04), (0.01, 0.025)] {
            let mass = particle_mass_for_spacing(rho0, s, h);
            let (c, scale) = (
                lattice_cubic_spline_scale(s, h),
                lattice_cubic_gradient_scale(s, h),
            );
            let z0 = 0.3;
            let kappa = |z: f64| rho0 * g * z / (rho0 * rho0);
            let mut a = [0.0; 3];
            for x in sites(s, h) {
                let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                if r == 0.0 {
                    continue;
                }
                // x_i − x_j = −x for the neighbour at x.
                let factor = cubic_derivative(r, h) / r;
                let k = kappa(z0) + kappa(z0 + x[2]);
                for (axis, value) in a.iter_mut().enumerate() {
                    *value -= scale * mass * c * k * factor * (-x[axis]);
                }
            }
            assert!(
                a[0].abs() < ROUND_OFF * g && a[1].abs() < ROUND_OFF * g,
                "{a:?}"
            );
            assert!(
                (a[2] + g).abs() < ROUND_OFF * g,
                "s {s}: a_z {} (−g {})",
                a[2],
                -g
            );
        }
    }

    /// A lattice layer half a spacing from a flat wall: its fluid sites' gradient sum
    /// `(m c / ρ0) Σ_{k ≥ 0} ∇W_z` and `γ G_z(s/2)`, the volume map's spiky gradient integrated
    /// here by the midpoint rule over planes (`∫_d^h 30 z (h − z)³ / h⁶ dz`, the plane integral
    /// of `∂W_spiky/∂z` in closed form), cancel.
    #[test]
    fn the_wall_gradient_scale_balances_a_layer_half_a_spacing_from_a_wall() {
        for (s, h) in [(0.02, 0.04), (0.01, 0.025)] {
            let rho0 = 1000.0;
            let mass = particle_mass_for_spacing(rho0, s, h);
            let c = lattice_cubic_spline_scale(s, h);
            let fluid: f64 = sites(s, h)
                .iter()
                .filter(|x| x[2] >= 0.0)
                .map(|x| {
                    let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                    // ∇W_ij with x_i − x_j = −x.
                    if r > 0.0 {
                        mass / rho0 * c * cubic_derivative(r, h) / r * (-x[2])
                    } else {
                        0.0
                    }
                })
                .sum();
            let n = 200_000;
            let (a, dz) = (0.5 * s, (h - 0.5 * s) / n as f64);
            let wall: f64 = (0..n)
                .map(|q| {
                    let z = a + (q as f64 + 0.5) * dz;
                    30.0 * z * (h - z).powi(3) / h.powi(6) * dz
                })
                .sum();
            // The fluid's sum points away from the wall (+z), the wall's into it.
            let total = fluid - lattice_wall_gradient_scale(s, h) * wall;
            // The midpoint rule errs by O(dz²) ~ 1e-11 relative here.
            assert!(
                total.abs() < 1e-9 * fluid.abs(),
                "s {s}, h {h}: fluid {fluid}, total {total}"
            );
        }
    }

    /// A lattice layer half a spacing from a flat wall: the fluid sites on its side plus
    /// `β ρ0 Λ(s/2)` (the poly6 volume map, integrated here by the midpoint rule) give ρ0.
    #[test]
    fn the_wall_volume_scale_fills_a_layer_half_a_spacing_from_a_wall() {
        let rho0 = 1000.0;
        for (s, h) in [(0.02, 0.04), (0.01, 0.025)] {
            let mass = particle_mass_for_spacing(rho0, s, h);
            let c = lattice_cubic_spline_scale(s, h);
            let fluid: f64 = sites(s, h)
                .iter()
                .filter(|x| x[2] >= 0.0)
                .map(|x| mass * c * cubic((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt(), h))
                .sum();
            // Λ(d) = ∫_d^h (∫ over the plane at z of W_poly6) dz, the plane integral
            // (π c6 / 4)(h² − z²)⁴ in closed form.
            let c6 = 315.0 / (64.0 * PI * h.powi(9));
            let n = 200_000;
            let (a, dz) = (0.5 * s, (h - 0.5 * s) / n as f64);
            let volume: f64 = (0..n)
                .map(|q| {
                    let z = a + (q as f64 + 0.5) * dz;
                    PI * c6 / 4.0 * (h * h - z * z).powi(4) * dz
                })
                .sum();
            let total = fluid + lattice_wall_volume_scale(s, h) * rho0 * volume;
            // The midpoint rule errs by O(dz²) ~ 1e-11 relative here.
            assert!((total / rho0 - 1.0).abs() < 1e-9, "s {s}, h {h}: {total}");
        }
    }
}

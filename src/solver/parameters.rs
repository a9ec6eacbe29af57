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
    let (s, h) = (spacing, support_radius);
    if !(s > 0.0 && s.is_finite() && h > 0.0 && h.is_finite()) {
        return f64::NAN;
    }
    let kernels = crate::kernels::Kernels::new(h);
    let reach = (h / s).floor() as i64;
    let mut sum = 0.0;
    for k in -reach..=reach {
        for j in -reach..=reach {
            for i in -reach..=reach {
                let r_sq = (i * i + j * j + k * k) as f64 * s * s;
                if r_sq < kernels.support_radius_sq {
                    sum += kernels.poly6(r_sq);
                }
            }
        }
    }
    rest_density / sum
}

/// The inverse of the spiky gradient's lattice moment `M = (m / ρ0) Σ_j (−W'(r_j)) z_j² / r_j`
/// over the cubic lattice of pitch `spacing` around one site (the mass from
/// [`particle_mass_for_spacing`]): the factor that makes `−Σ_j m (p_i + p_j)/(ρ_i ρ_j) ∇W` equal
/// to `−∇p / ρ` for a linear pressure field on the lattice. The integral makes `M` 1; the
/// lattice sum is 0.9563 at `h = 2 s` (0.9498 at 2.5 s, 0.9972 at 4 s): uncorrected, a
/// hydrostatic column settles at `dp/dz = ρ g / M`, 4.6 % steep at `h = 2 s`. NaN unless both
/// lengths are positive and finite.
pub fn lattice_gradient_scale(spacing: f64, support_radius: f64) -> f64 {
    let (s, h) = (spacing, support_radius);
    if !(s > 0.0 && s.is_finite() && h > 0.0 && h.is_finite()) {
        return f64::NAN;
    }
    let kernels = crate::kernels::Kernels::new(h);
    let reach = (h / s).floor() as i64;
    // m / ρ0 = 1 / Σ W (the calibrated mass per unit rest density).
    let mut density_sum = 0.0;
    let mut moment = 0.0;
    for k in -reach..=reach {
        for j in -reach..=reach {
            for i in -reach..=reach {
                let r_sq = (i * i + j * j + k * k) as f64 * s * s;
                if r_sq < kernels.support_radius_sq {
                    density_sum += kernels.poly6(r_sq);
                    if r_sq > 0.0 {
                        let r = r_sq.sqrt();
                        let z = k as f64 * s;
                        moment -= kernels.spiky_gradient_factor(r) * z * z;
                    }
                }
            }
        }
    }
    density_sum / moment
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

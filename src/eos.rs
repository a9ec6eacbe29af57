//! Equations of state: pressure from density (METHOD.md section 1).
//!
//! What it does: [`EquationOfState::Linear`] is Eq 13, `p = k (ρ − ρ0)` with `k` in m²/s² (so
//! the speed of sound is `c = √k`); [`EquationOfState::Tait`] is the weakly compressible
//! equation of Becker & Teschner 2007, `p = B ((ρ/ρ0)^γ − 1)` with `B = ρ0 c² / γ`, `γ = 7`
//! for water ([`DEFAULT_TAIT_GAMMA`]).
//!
//! Choice: negative pressures are clamped to zero. Particles at a free surface miss neighbours,
//! so their density falls below `ρ0`; a negative pressure there would pull them together (the
//! tensile instability) and clump the surface. Water under tension is not a case a flood needs;
//! clamping costs nothing and keeps surfaces smooth. The clamp is applied by both equations.
//!
//! What it does not do: background pressure, or a speed of sound chosen from the scene (the
//! scene picks `c`, usually ≥ 10 × the fastest expected flow so that density errors stay ≈ 1 %).

use serde::{Deserialize, Serialize};

/// γ of the Tait equation for water (Becker & Teschner 2007).
pub const DEFAULT_TAIT_GAMMA: f64 = 7.0;

/// How pressure follows from density.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum EquationOfState {
    /// Eq 13: `p = k (ρ − ρ0)`; `stiffness` `k` in m²/s² (Pa per kg/m³).
    Linear { stiffness: f64 },
    /// Tait: `p = ρ0 c²/γ ((ρ/ρ0)^γ − 1)`; `speed_of_sound` `c` in m/s, `gamma` dimensionless.
    Tait {
        speed_of_sound: f64,
        #[serde(default = "default_gamma")]
        gamma: f64,
    },
}

fn default_gamma() -> f64 {
    DEFAULT_TAIT_GAMMA
}

impl EquationOfState {
    /// Pressure in Pa for density `density` (kg/m³), clamped at zero (see the module doc).
    #[inline]
    pub fn pressure(&self, density: f64, rest_density: f64) -> f64 {
        let p = match *self {
            EquationOfState::Linear { stiffness } => stiffness * (density - rest_density),
            EquationOfState::Tait {
                speed_of_sound,
                gamma,
            } => {
                let b = rest_density * speed_of_sound * speed_of_sound / gamma;
                let ratio = density / rest_density;
                let power = if gamma == 7.0 {
                    ratio.powi(7)
                } else {
                    ratio.powf(gamma)
                };
                b * (power - 1.0)
            }
        };
        p.max(0.0)
    }

    /// The density, kg/m³, at which the pressure is `pressure` (Pa, ≥ 0): the inverse of
    /// [`pressure`](Self::pressure) above the clamp (a hydrostatic initial state).
    pub fn density(&self, pressure: f64, rest_density: f64) -> f64 {
        let p = pressure.max(0.0);
        match *self {
            EquationOfState::Linear { stiffness } => rest_density + p / stiffness,
            EquationOfState::Tait {
                speed_of_sound,
                gamma,
            } => {
                let b = rest_density * speed_of_sound * speed_of_sound / gamma;
                rest_density * (1.0 + p / b).powf(1.0 / gamma)
            }
        }
    }

    /// `dp/dρ` at `density` (kg/m³), m²/s², above the clamp: the square of the local speed of
    /// sound (`k`, or `c² (ρ/ρ0)^(γ−1)` for Tait).
    #[inline]
    pub fn pressure_derivative(&self, density: f64, rest_density: f64) -> f64 {
        match *self {
            EquationOfState::Linear { stiffness } => stiffness,
            EquationOfState::Tait {
                speed_of_sound,
                gamma,
            } => {
                let ratio = density / rest_density;
                let power = if gamma == 7.0 {
                    ratio.powi(6)
                } else {
                    ratio.powf(gamma - 1.0)
                };
                speed_of_sound * speed_of_sound * power
            }
        }
    }

    /// The speed of sound at rest density, m/s: `√k` for the linear equation, `c` for Tait.
    pub fn speed_of_sound(&self) -> f64 {
        match *self {
            EquationOfState::Linear { stiffness } => stiffness.sqrt(),
            EquationOfState::Tait { speed_of_sound, .. } => speed_of_sound,
        }
    }

    /// Checks the parameters; `Err` says which one is wrong and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            EquationOfState::Linear { stiffness }
                if !(stiffness > 0.0 && stiffness.is_finite()) =>
            {
                Err(format!(
                    "stiffness: expected a positive number of m²/s², got {stiffness}"
                ))
            }
            EquationOfState::Tait { speed_of_sound, .. }
                if !(speed_of_sound > 0.0 && speed_of_sound.is_finite()) =>
            {
                Err(format!(
                    "speed_of_sound: expected a positive number of m/s, got {speed_of_sound}"
                ))
            }
            EquationOfState::Tait { gamma, .. } if !(gamma >= 1.0 && gamma.is_finite()) => {
                Err(format!("gamma: expected a number ≥ 1, got {gamma}"))
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_is_eq_13_and_clamped() {
        let eos = EquationOfState::Linear { stiffness: 3.0 };
        assert_eq!(eos.pressure(1010.0, 1000.0), 30.0);
        assert_eq!(eos.pressure(990.0, 1000.0), 0.0);
        assert_eq!(eos.speed_of_sound(), 3f64.sqrt());
    }

    #[test]
    fn tait_matches_its_formula_and_linearises_to_c_squared() {
        let eos = EquationOfState::Tait {
            speed_of_sound: 20.0,
            gamma: 7.0,
        };
        let b = 1000.0 * 400.0 / 7.0;
        let p = eos.pressure(1020.0, 1000.0);
        assert!((p - b * (1.02f64.powf(7.0) - 1.0)).abs() < 1e-9 * p);
        // dp/dρ at ρ0 is c² (sound speed definition); a forward difference of δ = 1e-3 kg/m³
        // errs by (γ − 1) δ / (2 ρ0) ≈ 3e-6 relative, well inside 1e-3.
        let d = 1e-3;
        let slope = (eos.pressure(1000.0 + d, 1000.0) - eos.pressure(1000.0, 1000.0)) / d;
        assert!((slope - 400.0).abs() < 1e-3 * 400.0, "{slope}");
        assert_eq!(eos.pressure(999.0, 1000.0), 0.0);
    }

    #[test]
    fn scene_names() {
        let eos: EquationOfState =
            toml::from_str("kind = \"tait\"\nspeed_of_sound = 30.0").unwrap();
        assert_eq!(
            eos,
            EquationOfState::Tait {
                speed_of_sound: 30.0,
                gamma: 7.0
            }
        );
        assert!(EquationOfState::Linear { stiffness: -1.0 }
            .validate()
            .unwrap_err()
            .contains("stiffness"));
    }
}

//! The time step from the current state (METHOD.md section 1, "time integration").
//!
//! What it does: for [`TimeStepping::Adaptive`], the minimum of the CFL limit
//! `λ_v h / (c + v_max)` (sound must not cross more than a fraction of a support radius per
//! step), the force limit `λ_f √(h / a_max)` (a particle must not accelerate across a fraction
//! of `h`), the viscous limit `0.125 h² ρ0 / μ` (explicit diffusion stability, Morris et al.
//! 1997; only when μ > 0) and the ceiling `max_dt`. `c` is the equation of state's speed of
//! sound (`√k` for the linear equation).
//!
//! What it does not do: change the step inside a step; leap-frog in kick-drift-kick form stays
//! second-order accurate with a step that changes between steps.

use super::parameters::{FluidParameters, TimeStepping};

/// The time step, s, for the given state maxima (m/s, m/s²).
pub(crate) fn time_step(
    stepping: &TimeStepping,
    params: &FluidParameters,
    max_speed: f64,
    max_acceleration: f64,
) -> f64 {
    match *stepping {
        TimeStepping::Fixed { dt } => dt,
        TimeStepping::Adaptive {
            cfl,
            force_factor,
            max_dt,
        } => {
            let h = params.support_radius;
            let c = params.equation_of_state.speed_of_sound();
            let mut dt = max_dt.min(cfl * h / (c + max_speed));
            if max_acceleration > 0.0 {
                dt = dt.min(force_factor * (h / max_acceleration).sqrt());
            }
            if params.viscosity > 0.0 {
                dt = dt.min(0.125 * h * h * params.rest_density / params.viscosity);
            }
            dt
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takes_the_tightest_limit() {
        let params = FluidParameters::water(0.01, 20.0);
        let stepping = TimeStepping::adaptive(1.0);
        // CFL: 0.2 · 0.02 / (20 + 5) = 1.6e-4; force: 0.2 · √(0.02 / 10) ≈ 8.9e-3.
        let dt = time_step(&stepping, &params, 5.0, 10.0);
        assert!((dt - 1.6e-4).abs() < 1e-15, "{dt}");
        // A huge acceleration makes the force limit bind: 0.2 · √(0.02 / 1e6) ≈ 2.83e-5.
        let dt = time_step(&stepping, &params, 5.0, 1e6);
        assert!((dt - 0.2 * (0.02f64 / 1e6).sqrt()).abs() < 1e-15, "{dt}");
        assert_eq!(
            time_step(&TimeStepping::adaptive(1e-5), &params, 0.0, 0.0),
            1e-5
        );
        assert_eq!(
            time_step(&TimeStepping::Fixed { dt: 0.3 }, &params, 9.0, 9.0),
            0.3
        );
    }
}

//! `[solver]` and `[time_stepping]`: which solver steps the scene, and how its step is chosen
//! (WCSPH's fixed or adaptive CFL step; DFSPH's own settings, which refuse `[time_stepping]`).

use super::{Checker, Result};
use crate::scene::schema::{SolverFile, SolverKindName, TimeSteppingFile, TimeSteppingKind};
use crate::solver::{DfsphSettings, SolverKind, TimeStepping};

/// `[solver]`: the kind and, for DFSPH, its settings (every key refused by WCSPH, and
/// `[time_stepping]` refused by DFSPH, which steps by its own).
pub(super) fn resolve_solver(
    raw: &SolverFile,
    stepping: &TimeSteppingFile,
    check: &Checker<'_>,
    frame_interval: f64,
) -> Result<SolverKind> {
    let kind = raw.kind.unwrap_or(SolverKindName::Wcsph);
    if kind == SolverKindName::Wcsph {
        let why = "by kind = \"wcsph\" (it steps by [time_stepping])";
        check.unused("solver.density_tolerance", raw.density_tolerance, why)?;
        check.unused("solver.divergence_tolerance", raw.divergence_tolerance, why)?;
        check.unused(
            "solver.max_iterations",
            raw.max_iterations.map(|n| n as f64),
            why,
        )?;
        check.unused("solver.cfl", raw.cfl, why)?;
        check.unused("solver.min_time_step", raw.min_time_step, why)?;
        check.unused("solver.max_time_step", raw.max_time_step, why)?;
        return Ok(SolverKind::Wcsph);
    }
    let given = stepping.method.is_some()
        || [
            stepping.dt,
            stepping.cfl,
            stepping.force_factor,
            stepping.max_dt,
        ]
        .iter()
        .any(Option::is_some);
    if given {
        return Err(check.fail(
            "time_stepping",
            "not used by solver.kind = \"dfsph\", which steps by solver.cfl, \
             solver.min_time_step and solver.max_time_step: remove [time_stepping]",
        ));
    }
    let defaults = DfsphSettings::default();
    let fraction = |key: &str, value: Option<f64>, default: f64| match value {
        Some(value) => check.within(key, value, 0.0, 0.1, true),
        None => Ok(default),
    };
    let max_iterations = match raw.max_iterations {
        Some(n) if (2..=100_000).contains(&n) => n as u32,
        Some(n) => {
            return Err(check.fail(
                "solver.max_iterations",
                format!("expected a whole number in [2, 100000] (the constant-density solve takes at least 2), got {n}"),
            ))
        }
        None => defaults.max_iterations,
    };
    let min_time_step = match raw.min_time_step {
        Some(value) => check.positive("solver.min_time_step", value, "s")?,
        None => defaults.min_time_step.min(frame_interval),
    };
    let max_time_step = match raw.max_time_step {
        Some(value) => check.positive("solver.max_time_step", value, "s")?,
        None => defaults
            .max_time_step
            .min(frame_interval)
            .max(min_time_step),
    };
    if max_time_step < min_time_step {
        return Err(check.fail(
            "solver.max_time_step",
            format!(
                "expected at least solver.min_time_step ({min_time_step} s), got {max_time_step} s"
            ),
        ));
    }
    Ok(SolverKind::Dfsph(DfsphSettings {
        density_tolerance: fraction(
            "solver.density_tolerance",
            raw.density_tolerance,
            defaults.density_tolerance,
        )?,
        divergence_tolerance: fraction(
            "solver.divergence_tolerance",
            raw.divergence_tolerance,
            defaults.divergence_tolerance,
        )?,
        max_iterations,
        cfl: match raw.cfl {
            Some(value) => check.within("solver.cfl", value, 0.0, 1.0, true)?,
            None => defaults.cfl,
        },
        min_time_step,
        max_time_step,
    }))
}

pub(super) fn resolve_time_stepping(
    raw: &TimeSteppingFile,
    check: &Checker<'_>,
    frame_interval: f64,
) -> Result<TimeStepping> {
    match raw.method.unwrap_or_default() {
        TimeSteppingKind::Fixed => {
            let why = "by method = \"fixed\"";
            check.unused("time_stepping.cfl", raw.cfl, why)?;
            check.unused("time_stepping.force_factor", raw.force_factor, why)?;
            check.unused("time_stepping.max_dt", raw.max_dt, why)?;
            let Some(dt) = raw.dt else {
                return Err(check.fail("time_stepping.dt", "method = \"fixed\" needs dt (s)"));
            };
            let dt = check.positive("time_stepping.dt", dt, "s")?;
            if dt > frame_interval * (1.0 + 1e-12) {
                return Err(check.fail(
                    "time_stepping.dt",
                    format!("expected at most the frame interval 1/fps = {frame_interval} s, got {dt} s"),
                ));
            }
            Ok(TimeStepping::Fixed { dt })
        }
        TimeSteppingKind::Adaptive => {
            check.unused(
                "time_stepping.dt",
                raw.dt,
                "by method = \"adaptive\" (use max_dt)",
            )?;
            let cfl = match raw.cfl {
                Some(value) => check.within("time_stepping.cfl", value, 0.0, 1.0, true)?,
                None => 0.4,
            };
            let force_factor = match raw.force_factor {
                Some(value) => check.within("time_stepping.force_factor", value, 0.0, 1.0, true)?,
                None => 0.25,
            };
            let max_dt = match raw.max_dt {
                Some(value) => check.positive("time_stepping.max_dt", value, "s")?,
                None => frame_interval,
            };
            Ok(TimeStepping::Adaptive {
                cfl,
                force_factor,
                max_dt,
            })
        }
    }
}

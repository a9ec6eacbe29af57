//! The hydrostatic column with the walls that carry pressure (issue 10): the same scene with
//! `collision.method = "volume-map"` (Bender et al. 2019; with it the scene defaults to the
//! continuity density with δ-SPH and the lattice gradient correction), its grid built in
//! process as `preprocess --support-radius h --fluid-side inside` builds it, stepped by
//! [`box_tank::run_with_grid`] as `simulate` sets the walls up, and measured exactly as the
//! parent case measures the distance method (same interior, window and reference).
//!
//! Not here: the intersection method (its walls are the distance method's without the band:
//! no pressure at the walls either).

use super::Resolution;
use crate::box_tank::{self, RunInfo};
use crate::page::Context;
use crate::scene_runs;
use floodsph::collision::FluidSide;
use floodsph::distance_grid::GridParams;
use floodsph::particles::Particles;
use floodsph::scene::Scene;
use floodsph::solver::StepStats;

/// The `set` of these runs in the parent's tables and CSV.
pub const SET: f64 = 3.0;

/// The wall model of a run, as `collision.method` spells it, and the solver when it is not
/// the default.
pub fn walls(r: &Resolution) -> &'static str {
    if r.set == SET {
        "volume-map"
    } else if r.set == super::dfsph::SET {
        "volume-map, DFSPH"
    } else {
        "distance"
    }
}

/// Runs `scene` (method volume-map) to `end` s with its grid built in a scratch directory.
pub fn run(
    ctx: &Context,
    scene: &Scene,
    end: f64,
    observe: impl FnMut(f64, &Particles, &StepStats),
) -> Result<RunInfo, String> {
    let scratch = ctx.scratch()?;
    let grid = scratch.path().join("tank.grid");
    let params = GridParams::for_support_radius(scene.physics.support_radius);
    scene_runs::build_grid_with_map(scene, params, Some(FluidSide::Inside), &grid)?;
    box_tank::run_with_grid(scene, &grid, end, observe)
}

/// The comparison of each volume-map run with the distance run at the same spacing.
pub fn paragraph(distance: &[&Resolution], volume: &[&Resolution]) -> String {
    let describe = |r: &Resolution| {
        format!(
            "dp/dz {:+.1} %, layer RMS {:.0} Pa = {:.2} % of ρgH, layer max {:.0} Pa, H = {:.3} m",
            100.0 * r.gradient_error(),
            r.rms,
            100.0 * r.rms / r.rho_g_h(),
            r.max,
            r.surface
        )
    };
    let pairs: Vec<String> = volume
        .iter()
        .map(|v| {
            let d = distance.iter().find(|d| d.across == v.across);
            format!(
                "{} across: {} (distance: {}; {:.1} × its wall time)",
                v.across,
                describe(v),
                d.map_or("no run".into(), |d| describe(d)),
                d.map_or(f64::NAN, |d| v.info.wall / d.info.wall),
            )
        })
        .collect();
    let smaller = volume
        .iter()
        .filter(|v| {
            distance
                .iter()
                .find(|d| d.across == v.across)
                .is_some_and(|d| v.rms < d.rms)
        })
        .count();
    format!(
        "**With the walls that carry pressure.** The same column with `collision.method = \
         \"volume-map\"` (Bender et al. 2019: the walls' share of every SPH sum from the grid's \
         boundary volume map; the scene defaults that come with it: continuity density, δ-SPH, \
         the lattice gradient correction), the same interior and window: {}. The \
         layer RMS is smaller than the distance method's at {smaller} of {} spacings.",
        pairs.join("; "),
        volume.len(),
    )
}

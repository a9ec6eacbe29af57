//! The Martin & Moyce front with the walls that carry pressure (issue 10, "thin flow on a dry
//! bed"): the parent case's flume (column a × 2a, tank 6a × 3a, one slab 8 particles thick), its
//! walls the volume-map model of Bender et al. 2019 (`collision.method = "volume-map"`; with it
//! the scene defaults to the continuity density with δ-SPH, the lattice gradient correction and
//! no-slip walls). The grid is built as `preprocess --support-radius h --fluid-side inside`
//! builds it ([`Tank::prepare`]) and the scene is stepped by [`box_tank::run_with_grid`], set up
//! as `simulate` sets it up, so that the front can be read after every step as the parent case
//! reads it (the 99th percentile of x plus s/2).
//!
//! The same runs with DFSPH ([`SolverChoice::Dfsph`], issue 11) stand beside them in the
//! parent's speed-against-error comparison of the two solvers.
//!
//! Not here: the intersection method (no pressure at the walls either, and the `collision_methods`
//! case compares it with the distance method).

use super::{A, DT_SAMPLE, T_END};
use crate::box_tank;
use crate::flume::{G, SLAB_PARTICLES};
use crate::gauged_tank::Tank;
use crate::page::Context;
use crate::scene_runs::surge_front;
use floodsph::geometry::Vec3;

/// One resolution's run with the volume-map walls.
#[derive(Clone)]
pub struct FrontRun {
    pub a_over_s: f64,
    /// `(T, Z)` at the first step on or past each sample time ΔT = [`DT_SAMPLE`] (the loop lands
    /// on the end only, so a sample's T is its step's own).
    pub front: Vec<(f64, f64)>,
    /// Wall seconds of the steps (the grid's build and the front's reading excluded).
    pub wall: f64,
    pub steps: u64,
    /// The largest `(ρ − ρ0) / ρ0` over every step.
    pub max_compression: f64,
}

/// A resolution's DFSPH run, or why it broke down (a result of the solvers' comparison).
pub type DfsphRun = (f64, Result<FrontRun, String>);

/// The solver of a run: the scene's default (WCSPH) or DFSPH.
#[derive(Copy, Clone, PartialEq, Eq)]
pub enum SolverChoice {
    Wcsph,
    Dfsph,
}

/// Runs the flume at `a / s = a_over_s` with the volume-map walls and `solver`.
pub fn run_resolution(
    ctx: &Context,
    a_over_s: f64,
    solver: SolverChoice,
) -> Result<FrontRun, String> {
    let s = A / a_over_s;
    let scale = (2.0 * G / A).sqrt();
    let width = SLAB_PARTICLES * s;
    let tank = Tank {
        size: Vec3::new(6.0 * A, width, 3.0 * A),
        column: Vec3::new(A, width, 2.0 * A),
        spacing: s,
        duration: T_END / scale,
        gauges: Vec::new(),
        levels: Vec::new(),
    };
    let scratch = ctx.scratch()?;
    let dir = scratch.path();
    let grid_seconds = tank.prepare(dir, "closed box tank of the report's quasi-2-D dam break")?;
    let scene = match solver {
        SolverChoice::Wcsph => tank.scene(dir, "volume-map")?,
        SolverChoice::Dfsph => tank.dfsph_scene(dir)?,
    };
    let name = match solver {
        SolverChoice::Wcsph => "volume-map",
        SolverChoice::Dfsph => "volume-map DFSPH",
    };
    let mut front = Vec::new();
    let mut x = Vec::new();
    let mut next = 0.0;
    let info = box_tank::run_with_grid(
        &scene,
        &Tank::grid(dir),
        T_END / scale,
        |time, particles, _| {
            let t = time * scale;
            // The sample times in T, to a rounding of the steps' sum.
            if t + 1e-9 < next {
                return;
            }
            while next <= t + 1e-9 {
                next += DT_SAMPLE;
            }
            x.clear();
            x.extend(particles.position.iter().map(|p| p.x));
            front.push((t, surge_front(&mut x, s) / A));
        },
    )
    .map_err(|e| format!("{name} a/s = {a_over_s}: {e}"))?;
    eprintln!(
        "dam_break: {name} a/s = {a_over_s}: {} particles, {} steps, {:.1} s (grid {:.1} s)",
        info.particles, info.steps, info.wall, grid_seconds
    );
    Ok(FrontRun {
        a_over_s,
        front,
        wall: info.wall,
        steps: info.steps,
        max_compression: info.max_compression,
    })
}

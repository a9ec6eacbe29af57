//! Time per solver step against the particle count (the whole step of METHOD.md sections 1-3:
//! neighbour search by cell indexing, density, pressure, forces, leap-frog, the distance-method
//! collision with the box tank), on the dam-break set of `benches/simulate.rs`
//! (`benches/common/table1.rs`: the cuboid scene's column at the spacing that gives the count,
//! grid at cell h / 2 and band h). The scene is built from `scenes/box/dam_break.toml` in
//! process; the solver is driven through `simulation::setup` (the parameters, obstacle and
//! collider `simulate` uses) so that only steps are timed, not setup or frame writing.
//!
//! Measured: the median wall time of a step after one warm-up step, particle-steps per second,
//! and the least-squares slope of log(time per step) against log(particles): a linear-time step
//! has slope 1 (the neighbour search is linear: radix sort, METHOD.md section 2).
//!
//! What it does not do: a thread sweep (the pool's thread count is on every figure), or long
//! runs (the flow's state changes the neighbour counts little over these few steps from rest).

use crate::page::{power_law_exponent, sig, Context, Figure, Section, Series, Style};
use crate::scene_runs;
use crate::table1::{DamBreakRun, TABLE1};
use floodsph::cli::chain;
use floodsph::particles::Particles;
use floodsph::simulation::setup;
use floodsph::solver::Solver;
use std::time::Instant;

/// One point of the curve.
pub struct Point {
    pub particles: usize,
    spacing: f64,
    steps: usize,
    pub seconds_per_step: f64,
    mean_neighbours: f64,
    simulated: f64,
}

/// The dam break at about `target` particles, `steps` steps timed after a warm-up: the point
/// and the particles after the steps.
pub fn measure(ctx: &Context, target: f64, steps: usize) -> Result<(Point, Particles), String> {
    let run = DamBreakRun::new(target, steps as u32);
    let cuboid = &TABLE1[0];
    let scene = scene_runs::scene(&ctx.repo, cuboid.scene, &run.edits())?;
    let dir = ctx.scratch()?;
    let grid = dir.path().join("model.grid");
    let h = run.support_radius;
    scene_runs::build_grid(&scene, h / 2.0, h, &grid)?;
    let obstacle = setup::load_obstacle(&scene, Some(&grid)).map_err(|e| chain(&e))?;
    let collider = setup::collider(&scene, obstacle.as_ref()).map_err(|e| chain(&e))?;
    let mut solver = Solver::new(
        setup::fluid_parameters(&scene),
        scene.neighbour_search,
        scene.domain.min(),
        scene.domain.max(),
    )
    .map_err(|e| chain(&e))?;
    let mut particles = Particles::at_rest(scene.fluid_positions(), scene.physics.rest_density);
    solver.initialise(&mut particles).map_err(|e| chain(&e))?;
    let mut seconds = Vec::with_capacity(steps);
    let (mut neighbours, mut simulated) = (0.0, 0.0);
    // One warm-up step: the first allocates the scratch buffers.
    for step in 0..=steps {
        let dt = solver.next_dt(&scene.time_stepping);
        let started = Instant::now();
        let stats = solver.step(&mut particles, dt, collider.as_ref());
        let elapsed = started.elapsed().as_secs_f64();
        simulated += dt;
        if stats.non_finite > 0 || stats.removed > 0 {
            return Err(format!(
                "dam break of {} particles: {} removed ({} not finite) at step {step}",
                particles.len(),
                stats.removed,
                stats.non_finite
            ));
        }
        if step > 0 {
            seconds.push(elapsed);
            neighbours += stats.mean_neighbours() / steps as f64;
        }
    }
    seconds.sort_by(f64::total_cmp);
    let point = Point {
        particles: particles.len(),
        spacing: run.spacing,
        steps,
        seconds_per_step: seconds[seconds.len() / 2],
        mean_neighbours: neighbours,
        simulated,
    };
    Ok((point, particles))
}

pub fn run(ctx: &Context) -> Result<Section, String> {
    // Steps per point: about 1 to 6 M particle-steps each in the full form.
    let set: Vec<(f64, usize)> = ctx.pick(
        vec![(5e3, 30), (1e4, 20), (2e4, 12), (4e4, 8)],
        vec![(1e4, 150), (3e4, 60), (1e5, 25), (3e5, 10), (1e6, 5)],
    );
    let mut points = Vec::new();
    for (target, steps) in set {
        points.push(measure(ctx, target, steps)?.0);
    }
    let fit: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.particles as f64, p.seconds_per_step))
        .collect();
    let exponent = power_law_exponent(&fit).ok_or("fewer than two scaling points")?;
    let rows: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            vec![
                p.particles as f64,
                p.spacing,
                p.steps as f64,
                p.seconds_per_step * 1e3,
                p.particles as f64 / p.seconds_per_step / 1e6,
                p.mean_neighbours,
                p.simulated,
            ]
        })
        .collect();
    let csv = ctx.csv(
        "scaling.csv",
        &format!(
            "Time per solver step against particle count: the dam-break set of benches/simulate.rs \
             (scenes/box/dam_break.toml's column [0, 0.3] x [0, 0.3] x [0, 0.5] m at spacing s, \
             h = 2 s, distance-method collision with the box tank, grid cell h/2, band h, \
             cell-index neighbour search), from rest.\nms_per_step: median wall time of `steps` \
             steps after one warm-up step (setup and frame writing excluded), ms; \
             mparticle_steps_per_s: particles / time per step / 1e6; mean_neighbours: per particle, \
             mean over the timed steps; simulated_s: simulated time of all steps.\nFitted slope of \
             log(time per step) against log(particles): {exponent:.4}.\nSource: floodsph in process \
             (examples/report/scaling.rs)."
        ),
        &[
            "particles",
            "spacing_m",
            "steps",
            "ms_per_step",
            "mparticle_steps_per_s",
            "mean_neighbours",
            "simulated_s",
        ],
        &rows,
    )?;
    let mut section = Section::new("Scaling: time per step against particle count");
    section.text(format!(
        "The dam break of `benches/simulate.rs` at {} to {} particles: the bundled cuboid \
         scene's column at the spacing that gives the count, its grid at cell h/2 and band h, \
         stepped in process through the same setup `simulate` uses (distance-method collision, \
         cell-index neighbour search, adaptive time step), timing only the steps (median after \
         one warm-up step). A step whose cost is linear in the particles gives slope 1 on the \
         log-log plot; the fitted slope is {}.",
        points[0].particles,
        points[points.len() - 1].particles,
        sig(exponent, 3)
    ));
    section.table(
        &[
            "particles",
            "spacing (mm)",
            "steps timed",
            "ms / step",
            "M particle-steps / s",
            "mean neighbours",
        ],
        points
            .iter()
            .map(|p| {
                vec![
                    p.particles.to_string(),
                    sig(p.spacing * 1e3, 3),
                    p.steps.to_string(),
                    sig(p.seconds_per_step * 1e3, 3),
                    sig(p.particles as f64 / p.seconds_per_step / 1e6, 3),
                    sig(p.mean_neighbours, 3),
                ]
            })
            .collect(),
    );
    section.figure(
        Figure::new(
            "scaling.png",
            "Time per solver step against particle count (dam break)",
            "particles",
            "time per step (ms)",
        )
        .log_log()
        .series(Series::new(
            &csv,
            "particles",
            "ms_per_step",
            "floodsph step",
            Style::LinePoints,
        ))
        .caption(&format!(
            "Median wall time of a whole step; fitted log-log slope {} (1 = linear).",
            sig(exponent, 3)
        )),
    );
    section.text(
        "Against peers (README, Speed): SPlisHSPlasH 1.13 M, DualSPHysics (CPU) 0.35 M, PySPH \
         0.23 M particle-steps per second, as the README quotes them; the README's \
         aim of 5 M particle-steps per second at 100 k particles is not reached (the neighbour \
         lists are rebuilt every step, and the force pass gathers each neighbour's f64 state).",
    );
    let near = points
        .iter()
        .min_by(|a, b| {
            let d = |p: &Point| ((p.particles as f64) / 1e5).ln().abs();
            d(a).total_cmp(&d(b))
        })
        .ok_or("no point measured")?;
    section.headline(
        format!(
            "Solver throughput at {} particles (dam break), and the log-log slope of time per step",
            near.particles
        ),
        format!(
            "{} M particle-steps/s; slope {}",
            sig(near.particles as f64 / near.seconds_per_step / 1e6, 3),
            sig(exponent, 3)
        ),
    );
    Ok(section)
}

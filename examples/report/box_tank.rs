//! A bundled validation scene stepped in process, in its box tank: the scene file gives the
//! fluid, the physics and every default (speed of sound `10 √(2 g H)`, push-out `2 g / d`,
//! `d = h`, restitution 0.45, adaptive time step), its model mesh gives the tank's box, and the
//! distance collider (METHOD.md 4.2, Eq 20) keeps the fluid inside it through the exact
//! analytic field of that box ([`AabbField`], the reference the nearest-face grid is tested
//! against) instead of a grid file. Shared by the `hydrostatic` and `equation_of_state` cases.
//!
//! Why not `simulation::run`: these cases sample the state at every step (pressure profiles
//! averaged over time, compression per step), which the frames at `1 / fps` cannot give, and
//! the wall time they report is the solver's alone, without Parquet writing.
//!
//! `flume.rs` (the `dam_break` and `wall_pressure` cases) does the same for a generated
//! quasi-2-D flume with a wall probe; this one runs the bundled scene files as they are.
//!
//! [`run_with_grid`] runs the same loop with the walls a scene's `[collision] method` names,
//! read from a grid file as `simulate` reads them (the volume-map walls of the `hydrostatic`
//! case).
//!
//! Not here: meshes other than a box for [`run`] (the tank is the mesh's bounding box), frames,
//! resuming.

use floodsph::cli::chain;
use floodsph::collision::shapes::AabbField;
use floodsph::collision::{Collider, DistanceCollider, DistanceConfig};
use floodsph::geometry::Vec3;
use floodsph::mesh::{load_obj, ObjOptions};
use floodsph::particles::Particles;
use floodsph::scene::Scene;
use floodsph::simulation::{blow_up, land_on, setup};
use floodsph::solver::StepStats;
use std::path::Path;
use std::time::Instant;

/// What a run did.
#[derive(Clone, Copy, Debug)]
pub struct RunInfo {
    pub particles: usize,
    pub steps: u64,
    /// Wall time of the solver and collider steps alone, s (the observer's sampling excluded).
    pub wall: f64,
    /// Simulated time, s.
    pub time: f64,
    /// Largest `(ρ − ρ0) / ρ0` over every step.
    pub max_compression: f64,
}

impl RunInfo {
    /// Wall seconds per simulated second.
    pub fn cost(&self) -> f64 {
        self.wall / self.time
    }
}

/// Runs `scene` for `end` simulated seconds in its box tank; `observe(time, particles, stats)`
/// is called after the start and after every step. Errs on a blow-up (a non-finite state, a
/// particle lost, or a speed beyond the speed of sound, as `simulate` does).
pub fn run(
    scene: &Scene,
    end: f64,
    observe: impl FnMut(f64, &Particles, &StepStats),
) -> Result<RunInfo, String> {
    let (model, collision) = match (&scene.model, &scene.collision) {
        (Some(m), Some(c)) => (m, c),
        _ => return Err("the scene has no tank (model and collision)".into()),
    };
    let mesh_path = scene.mesh_path().unwrap_or_default();
    let options = ObjOptions {
        scale: model.scale,
        up_axis: model.up_axis,
    };
    let mesh = load_obj(&mesh_path, &options)
        .map_err(|e| format!("{}: {}", mesh_path.display(), chain(&e)))?
        .mesh;
    let (mut lo, mut hi) = (Vec3::repeat(f64::MAX), Vec3::repeat(f64::MIN));
    for v in &mesh.vertices {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    // The band only has to cover d; every point of these tanks is within it.
    let field = AabbField::new(vec![(lo, hi)], (hi - lo).norm());
    let config = DistanceConfig {
        collision_distance: collision.distance,
        restitution: collision.restitution,
        push_out_gain: collision.push_out,
        ..DistanceConfig::for_support_radius(scene.physics.support_radius)
    };
    let collider = DistanceCollider::new(&field, model.fluid_side, config)
        .map_err(|e| format!("collider: {}", chain(&e)))?;
    let particles = Particles::at_rest(scene.fluid_positions(), scene.physics.rest_density);
    step(scene, &collider, particles, end, observe)
}

/// [`run`] with the walls the scene's `[collision] method` names, over the grid file `grid`
/// (`scene_runs::build_grid_with_map` builds it with the volume map the volume-map walls
/// read), set up as `simulate` sets them up (`simulation::setup`): its obstacle and collider,
/// the initial densities (hydrostatic with the continuity density), the walls in the sums.
pub fn run_with_grid(
    scene: &Scene,
    grid: &Path,
    end: f64,
    observe: impl FnMut(f64, &Particles, &StepStats),
) -> Result<RunInfo, String> {
    let obstacle = setup::load_obstacle(scene, Some(grid)).map_err(|e| chain(&e))?;
    let collider = setup::collider(scene, obstacle.as_ref()).map_err(|e| chain(&e))?;
    let positions = scene.fluid_positions();
    let densities = setup::initial_densities(scene, &positions);
    let mut particles = Particles::at_rest(positions, scene.physics.rest_density);
    particles.density = densities;
    step(scene, collider.as_ref(), particles, end, observe)
}

/// Steps `particles` to `end` with `collider` (its walls in the sums, if it has any).
fn step(
    scene: &Scene,
    collider: &dyn Collider,
    mut particles: Particles,
    end: f64,
    mut observe: impl FnMut(f64, &Particles, &StepStats),
) -> Result<RunInfo, String> {
    let speed_of_sound = setup::fluid_parameters(scene)
        .equation_of_state
        .speed_of_sound();
    // The scene's solver (WCSPH or DFSPH), as `simulate` builds it.
    let mut solver = setup::solver(scene).map_err(|e| format!("solver: {}", chain(&e)))?;
    let n = particles.len();
    let started = Instant::now();
    let first = solver
        .initialise_with(&mut particles, collider.walls())
        .map_err(|e| format!("solver: {}", chain(&e)))?;
    let mut wall = started.elapsed().as_secs_f64();
    observe(0.0, &particles, &first);
    let (mut time, mut steps, mut max_compression) = (0.0, 0u64, first.max_compression);
    while time < end {
        let t0 = Instant::now();
        // Land exactly on `end`, as `simulate` lands on its frames.
        let (dt, lands) = land_on(solver.next_dt(&scene.time_stepping), end - time);
        let stats = solver.step(&mut particles, dt, collider);
        wall += t0.elapsed().as_secs_f64();
        time = if lands { end } else { time + dt };
        steps += 1;
        if let Some(reason) = blow_up(&stats, speed_of_sound) {
            return Err(format!(
                "blow-up at t = {time:.4} s (step {steps}): {reason}"
            ));
        }
        if stats.removed > 0 {
            return Err(format!(
                "t = {time:.4} s (step {steps}): {} particles left the closed tank",
                stats.removed
            ));
        }
        max_compression = max_compression.max(stats.max_compression);
        observe(time, &particles, &stats);
    }
    Ok(RunInfo {
        particles: n,
        steps,
        wall,
        time,
        max_compression,
    })
}

//! From a validated [`Scene`] to the pieces a run is made of: the solver's parameters, the
//! obstacle (mesh + nearest-face grid, checked against each other) and its collider.
//!
//! Why it exists: the scene file speaks the user's language (blocks, defaults, paths); the
//! solver and colliders take plain parameters. Every check that can refuse a run (a stale grid, a
//! grid band narrower than the collision distance, fluid created inside the model) happens here,
//! before any output is written.

use super::SimulationError;
use crate::bvh::Bvh;
use crate::collision::{
    Collider, DistanceCollider, DistanceConfig, FluidSide, IntersectionCollider,
    IntersectionConfig, NoCollider,
};
use crate::distance_grid::{DistanceGrid, GridError, GridParams};
use crate::geometry::Vec3;
use crate::mesh::{load_model, ObjOptions};
use crate::scene::{self, CollisionMethod, GradientCorrection, Scene};
use crate::solver::{
    lattice_cubic_gradient_scale, lattice_gradient_scale, DensityModel, FluidParameters, Solver,
    SolverKind,
};
use crate::walls::bender2019::VolumeMapWalls;
use rayon::prelude::*;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

/// The solver's view of the scene's physics (the same values; the scene stores gravity as the
/// array its file and JSON spell).
pub fn fluid_parameters(scene: &Scene) -> FluidParameters {
    let physics = &scene.physics;
    FluidParameters {
        rest_density: physics.rest_density,
        particle_mass: physics.particle_mass,
        support_radius: physics.support_radius,
        viscosity: physics.viscosity,
        artificial_viscosity: physics.artificial_viscosity,
        surface_tension: physics.surface_tension,
        equation_of_state: physics.equation_of_state,
        gravity: scene.gravity(),
        pressure_gradient_scale: match physics.gradient_correction {
            GradientCorrection::None => 1.0,
            // DFSPH's pressure sums use the cubic spline's gradient (solver/bender2015/).
            GradientCorrection::Lattice if !scene.solver.is_wcsph() => {
                lattice_cubic_gradient_scale(scene.particle_spacing, physics.support_radius)
            }
            GradientCorrection::Lattice | GradientCorrection::Kernel => {
                lattice_gradient_scale(scene.particle_spacing, physics.support_radius)
            }
        },
        kernel_correction: physics.gradient_correction == GradientCorrection::Kernel,
        density_model: physics.density,
        density_diffusion: physics.density_diffusion,
    }
}

/// The scene's solver: WCSPH, or DFSPH with the scene's settings.
pub fn solver(scene: &Scene) -> Result<Solver, SimulationError> {
    let solver = Solver::new(
        fluid_parameters(scene),
        scene.neighbour_search,
        scene.domain.min(),
        scene.domain.max(),
    )
    .map_err(SimulationError::Solver)?;
    match scene.solver {
        SolverKind::Wcsph => Ok(solver),
        SolverKind::Dfsph(settings) => solver
            .with_dfsph(settings, scene.particle_spacing, gravity_wave_speed(scene))
            .map_err(SimulationError::Solver),
    }
}

/// The fluid block's lowest and highest corner along `up` (a unit vector), m.
fn extent_along(block: &scene::Aabb, up: Vec3) -> (f64, f64) {
    (0..8)
        .map(|c| {
            let corner = Vec3::from(std::array::from_fn(|k| {
                if c >> k & 1 == 1 {
                    block.max[k]
                } else {
                    block.min[k]
                }
            }));
            up.dot(&corner)
        })
        .fold((f64::MAX, f64::MIN), |(lo, hi), h| (lo.min(h), hi.max(h)))
}

/// `√(|g| D)`, m/s: the speed of a gravity wave over the deepest fluid block (depth `D` along
/// `−g`), DFSPH's floor on the CFL step's speed (`bender2015`'s module doc); 0 without gravity.
pub fn gravity_wave_speed(scene: &Scene) -> f64 {
    let g = scene.gravity();
    let magnitude = g.norm();
    if magnitude == 0.0 {
        return 0.0;
    }
    let up = -g / magnitude;
    let depth = scene
        .fluid
        .iter()
        .map(|b| {
            let (lo, hi) = extent_along(b, up);
            hi - lo
        })
        .fold(0.0, f64::max);
    (magnitude * depth).sqrt()
}

/// The initial densities: the rest density (summation recomputes it anyway), or with the
/// continuity equation the hydrostatic density `ρ(p)`, `p = ρ0 |g| (top − height)`, of each
/// particle's fluid block (the first block holding it), heights along `−g`: a column released
/// at rest starts in balance instead of falling until its compression carries it.
pub fn initial_densities(scene: &Scene, positions: &[Vec3]) -> Vec<f64> {
    let physics = &scene.physics;
    let rho0 = physics.rest_density;
    let g = scene.gravity();
    let magnitude = g.norm();
    if physics.density != DensityModel::Continuity || magnitude == 0.0 {
        return vec![rho0; positions.len()];
    }
    let up = -g / magnitude;
    let tops: Vec<f64> = scene
        .fluid
        .iter()
        // The highest corner of each block along `up`.
        .map(|b| extent_along(b, up).1)
        .collect();
    positions
        .par_iter()
        .map(|x| {
            let top = scene
                .fluid
                .iter()
                .position(|b| b.contains(x))
                .map_or(up.dot(x), |k| tops[k]);
            let pressure = rho0 * magnitude * (top - up.dot(x)).max(0.0);
            physics.equation_of_state.density(pressure, rho0)
        })
        .collect()
}

/// The scene's obstacle, loaded and checked: the grid answers distance queries (initial-state
/// check, the distance method, surface fitting later), the mesh feeds the intersection method.
pub struct Obstacle {
    pub grid: DistanceGrid,
    /// The names of the model's objects (OBJ `o`/`g`, glTF meshes, STL solids) and each face's.
    pub objects: Vec<String>,
    pub face_object: Vec<u32>,
    pub side: FluidSide,
    pub method: CollisionMethod,
    pub collision: scene::Collision,
    pub grid_path: PathBuf,
}

/// Loads the model's mesh and grid (`grid_override` replaces the scene's grid path) and refuses
/// a grid built from another mesh, or whose band is narrower than the collision distance.
pub fn load_obstacle(
    scene: &Scene,
    grid_override: Option<&Path>,
) -> Result<Option<Obstacle>, SimulationError> {
    let (Some(model), Some(collision)) = (&scene.model, &scene.collision) else {
        return Ok(None);
    };
    let mesh_path = scene.mesh_path().unwrap_or_default();
    let grid_path = grid_override
        .map(Path::to_path_buf)
        .or_else(|| scene.grid_path())
        .unwrap_or_default();
    let up_axis = model.up_axis;
    let options = ObjOptions {
        scale: model.scale,
        up_axis,
    };
    let (loaded, _) = load_model(&mesh_path, &options).map_err(SimulationError::Mesh)?;
    let stale = |message: String| SimulationError::StaleGrid {
        path: grid_path.clone(),
        message,
    };
    let grid = match DistanceGrid::load(&grid_path) {
        Ok(grid) => grid,
        // The grid's own hint cannot name the mesh; the scene can.
        Err(GridError::Format { what, .. }) => {
            return Err(stale(format!(
                "{what}; rebuild it with `{}`",
                rebuild_command(scene, &grid_path, None)
            )))
        }
        Err(GridError::Read { source, .. }) if source.kind() == ErrorKind::NotFound => {
            return Err(stale(format!(
                "does not exist; build it with `{}`",
                rebuild_command(scene, &grid_path, None)
            )))
        }
        Err(source) => return Err(SimulationError::Grid { source }),
    };
    let rebuild = format!(
        "rebuild it with `{}`",
        rebuild_command(scene, &grid_path, Some(grid.params()))
    );
    if grid.mesh_hash() != loaded.mesh.hash() {
        return Err(stale(format!(
            "it was built from another mesh than {} (scale {}, up axis {}): {rebuild}",
            mesh_path.display(),
            model.scale,
            up_axis
        )));
    }
    if collision.method == CollisionMethod::VolumeMap {
        check_volume_map(&grid, scene, &rebuild, &grid_path)?;
    }
    if collision.method == CollisionMethod::Distance && grid.params().band < collision.distance {
        return Err(stale(format!(
            "its band {} m is narrower than collision.distance {} m: {rebuild}",
            grid.params().band,
            collision.distance
        )));
    }
    Ok(Some(Obstacle {
        grid,
        objects: loaded.objects.clone(),
        face_object: loaded.face_object.clone(),
        side: model.fluid_side,
        method: collision.method,
        collision: *collision,
        grid_path,
    }))
}

/// Refuses a grid without a volume map for the scene's support radius and fluid side.
fn check_volume_map(
    grid: &DistanceGrid,
    scene: &Scene,
    rebuild: &str,
    grid_path: &Path,
) -> Result<(), SimulationError> {
    let h = scene.physics.support_radius;
    let side = scene.model.as_ref().map(|m| m.fluid_side);
    let fix = format!("{rebuild} (collision.method = \"volume-map\" reads its volume map)");
    let stale = |message: String| SimulationError::StaleGrid {
        path: grid_path.to_path_buf(),
        message,
    };
    let Some(map) = grid.volume_map() else {
        return Err(stale(format!("it has no volume map: {fix}")));
    };
    // The fields depend on h continuously: a map for h written with fewer digits is the same map.
    if (map.support_radius() - h).abs() > 1e-9 * h {
        return Err(stale(format!(
            "its volume map is for support radius {} m, the scene's is {h} m: {fix}",
            map.support_radius()
        )));
    }
    if map.fluid_side().is_some() && map.fluid_side() != side {
        return Err(stale(format!(
            "its volume map is for the fluid on the other side of the model: {fix}"
        )));
    }
    Ok(())
}

/// The `preprocess` command that builds a grid `grid_path` which `simulate` accepts for
/// `scene`: its mesh, up axis and scale; the cell size of `existing` (the grid being replaced)
/// or half the band; a band covering the existing one, `collision.distance` (distance method)
/// and h (the volume map's reach); and with the volume-map walls, the map for h and the fluid's
/// side. One command, pasteable as it is (paths quoted for the shell where needed).
pub fn rebuild_command(scene: &Scene, grid_path: &Path, existing: Option<&GridParams>) -> String {
    let (Some(model), Some(collision)) = (&scene.model, &scene.collision) else {
        return format!("preprocess MESH -o {}", shell_word(grid_path));
    };
    let h = scene.physics.support_radius;
    let needed = match collision.method {
        CollisionMethod::Distance => collision.distance,
        CollisionMethod::VolumeMap => h,
        CollisionMethod::Intersection => 0.0,
    };
    let band = existing.map_or(needed, |p| p.band.max(needed));
    let band = if band > 0.0 { band } else { h };
    let cell_size = existing.map_or(band / 2.0, |p| p.cell_size);
    let mut command = format!(
        "preprocess {} -o {} --up-axis {} --scale {} --cell-size {cell_size} --band {band}",
        shell_word(&scene.mesh_path().unwrap_or_default()),
        shell_word(grid_path),
        model.up_axis,
        model.scale,
    );
    if collision.method == CollisionMethod::VolumeMap {
        let side = match model.fluid_side {
            FluidSide::Inside => "inside",
            FluidSide::Outside => "outside",
        };
        command.push_str(&format!(" --support-radius {h} --fluid-side {side}"));
    }
    command
}

/// A path as one shell word: as it is when it holds only characters no shell treats specially,
/// else in single quotes.
fn shell_word(path: &Path) -> String {
    let text = path.display().to_string();
    let plain = |c: char| c.is_ascii_alphanumeric() || "/._-+,:@%=".contains(c);
    if !text.is_empty() && text.chars().all(plain) {
        text
    } else {
        format!("'{}'", text.replace('\'', "'\\''"))
    }
}

/// The collider the scene asks for (no model: none).
pub fn collider<'a>(
    scene: &Scene,
    obstacle: Option<&'a Obstacle>,
) -> Result<Box<dyn Collider + 'a>, SimulationError> {
    let Some(obstacle) = obstacle else {
        return Ok(Box::new(NoCollider));
    };
    let collision = &obstacle.collision;
    Ok(match obstacle.method {
        CollisionMethod::Distance => {
            let config = DistanceConfig {
                collision_distance: collision.distance,
                restitution: collision.restitution,
                push_out_gain: collision.push_out,
                ..DistanceConfig::for_support_radius(scene.physics.support_radius)
            };
            Box::new(
                DistanceCollider::new(&obstacle.grid, obstacle.side, config)
                    .map_err(SimulationError::Collision)?,
            )
        }
        CollisionMethod::VolumeMap => {
            let map = obstacle
                .grid
                .volume_map()
                .expect("load_obstacle checked the volume map");
            Box::new(
                VolumeMapWalls::new(
                    &obstacle.grid,
                    map,
                    obstacle.side,
                    collision.friction,
                    &obstacle.face_object,
                    obstacle.objects.len(),
                )
                .map_err(SimulationError::Collision)?,
            )
        }
        CollisionMethod::Intersection => {
            let config = IntersectionConfig {
                restitution: collision.restitution,
                // Lift a particle 1 % of h off the face it hit. The collider's own default
                // (10⁻⁶ of the model's size) stacks the particles that hit a wall onto its plane
                // at round-off distance; the compressed wall layer then blew the bundled cuboid
                // dam break up at t = 0.46 s (speed beyond the speed of sound), while 1 % of h
                // runs it to the end with at most 9 % compression.
                surface_offset: Some(0.01 * scene.physics.support_radius),
                ..IntersectionConfig::default()
            };
            Box::new(
                IntersectionCollider::new(
                    obstacle.grid.vertices(),
                    obstacle.grid.triangles(),
                    obstacle.side,
                    config,
                )
                .map_err(SimulationError::Collision)?,
            )
        }
    })
}

/// The model as a BVH, for the beds under the scene's level gauges (`None` without a model or a
/// level gauge).
pub fn gauge_bed(
    scene: &Scene,
    obstacle: Option<&Obstacle>,
) -> Result<Option<Bvh>, SimulationError> {
    let levels = scene
        .gauges
        .iter()
        .any(|g| g.kind == crate::gauges::GaugeKind::Level);
    match obstacle {
        Some(o) if levels => Bvh::build(o.grid.vertices(), o.grid.triangles())
            .map(Some)
            .map_err(|e| SimulationError::Collision(e.into())),
        _ => Ok(None),
    }
}

/// How many of `positions` lie on the model's side of its surface (inside a building, under
/// the ground, outside the tank). Within the grid's band the exact signed distance decides.
/// Farther away (deep inside a large building) rays decide: a ray's first face is seen from
/// behind (its outward normal points along the ray) exactly when the point is behind the
/// surface, and a ray that hits nothing leaves an open mesh, so its point is in front. This works
/// for open meshes too (a city's ground has no bottom, but everything under it sees the ground
/// from behind going up). Three rays (+z, +x, +y) vote, so that a ray slipping through a crack
/// between two triangles at an edge cannot decide alone.
pub fn count_inside(obstacle: &Obstacle, positions: &[Vec3]) -> Result<usize, SimulationError> {
    let bvh = Bvh::build(obstacle.grid.vertices(), obstacle.grid.triangles())
        .map_err(|e| SimulationError::Collision(e.into()))?;
    let directions = [Vec3::z(), Vec3::x(), Vec3::y()];
    let fluid_inside = obstacle.side == FluidSide::Inside;
    Ok(positions
        .par_iter()
        .filter(|p| {
            let behind_surface = match obstacle.grid.query(p) {
                Some(q) => q.signed_distance < 0.0,
                None => {
                    let votes = directions
                        .iter()
                        .filter(|dir| {
                            bvh.first_hit(p, dir, 0.0, f64::INFINITY, |_| true)
                                .is_some_and(|hit| hit.normal.dot(dir) > 0.0)
                        })
                        .count();
                    votes >= 2
                }
            };
            behind_surface != fluid_inside
        })
        .count())
}

//! The quasi-2-D dam break both `dam_break` and `wall_pressure` run: a water column in a closed
//! box tank one slab of particles thick, stepped in process with the project's defaults.
//!
//! The scene is written as TOML and validated by `floodsph::scene::Scene::parse`, so every value
//! the run uses (support radius 2 s, Tait c = 10 √(2 g H), adaptive CFL/force time step, the
//! lattice-calibrated particle mass, artificial viscosity, collision distance d = h,
//! restitution 0.45, push-out spring 2 g / d) is the default a user's scene gets (METHOD.md
//! sections 1-3). The tank is the scene's model (a box OBJ written to scratch, so the scene
//! resolves its `[collision]` block); the collider is the distance method
//! (`DistanceCollider`, METHOD.md 4.2, Eq 20) over the exact analytic field of that box
//! (`collision::shapes::AabbField`) instead of the nearest-face grid: for an axis-aligned box
//! both answer the same distances, and stepping `floodsph::solver::Solver` here, rather than
//! through `simulation::run`, lets a case observe the particles after every step (the wall
//! sensor) without writing Parquet frames. The loop lands exactly on each sample time and
//! stops on a blow-up, as `simulation::run` does.
//!
//! Not here: boundary particles (floodsph has none), a real flume's side-wall friction, the
//! gate of the experiments.

use floodsph::collision::shapes::AabbField;
use floodsph::collision::{Collider, CollisionStats, DistanceCollider, DistanceConfig, FluidSide};
use floodsph::geometry::Vec3;
use floodsph::particles::Particles;
use floodsph::scene::Scene;
use floodsph::solver::Solver;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

/// Standard gravity, m/s² (the scenes' default).
pub const G: f64 = 9.81;

/// Particles across the slab (y): the quasi-2-D thickness, as
/// tests/data/scenes/validation/dam_break_2d.toml.
pub const SLAB_PARTICLES: f64 = 8.0;

/// A column `column_length × slab × column_height` at the back wall (x = 0) of a closed tank
/// `tank_length × slab × tank_height`, m, particle spacing `spacing`, run for `duration` s.
pub struct Flume {
    pub tank_length: f64,
    pub tank_height: f64,
    pub column_length: f64,
    pub column_height: f64,
    pub spacing: f64,
    pub duration: f64,
}

/// What one run cost.
pub struct RunStats {
    pub particles: usize,
    pub steps: u64,
    /// Σ particles over the steps.
    pub particle_steps: u64,
    /// Wall time of the stepping loop (and the case's observer), s.
    pub wall_seconds: f64,
    /// Largest `(ρ − ρ0)/ρ0` seen.
    pub max_compression: f64,
    /// Particles that left the domain box (none should: the tank is closed).
    pub removed: u64,
    /// The resolved scene (its defaults are what the run used).
    pub scene: Scene,
}

/// After each solver step: the time reached, the step, and whether it landed on a sample time.
pub struct Step {
    pub time: f64,
    pub dt: f64,
    pub sample: bool,
    /// The momentum the collider gave the particles that end the step in the probe's box,
    /// N·s (zero without a probe): `Σ m (v_after − v_before)` over the collision pass.
    pub wall_impulse: Vec3,
}

/// A collider that also measures the impulse it gives the particles ending in `patch`: the
/// force of the wall on the fluid there is that impulse over the step (Newton's third law: the
/// force of the fluid on the wall, what a pressure transducer reads).
struct Probed<'a, C: Collider> {
    inner: &'a C,
    patch: (Vec3, Vec3),
    mass: f64,
    before: Mutex<Vec<Vec3>>,
    impulse: Mutex<Vec3>,
}

impl<C: Collider> Collider for Probed<'_, C> {
    fn resolve(
        &self,
        old_positions: &[Vec3],
        positions: &mut [Vec3],
        velocities: &mut [Vec3],
        dt: f64,
    ) -> CollisionStats {
        let mut before = self.before.lock().unwrap_or_else(|e| e.into_inner());
        before.clear();
        before.extend_from_slice(velocities);
        let stats = self.inner.resolve(old_positions, positions, velocities, dt);
        let (lo, hi) = self.patch;
        // Sequential, in index order: deterministic.
        let mut impulse = Vec3::zeros();
        for ((x, v), v0) in positions.iter().zip(velocities.iter()).zip(before.iter()) {
            if (0..3).all(|a| x[a] >= lo[a] && x[a] <= hi[a]) {
                impulse += self.mass * (v - v0);
            }
        }
        *self.impulse.lock().unwrap_or_else(|e| e.into_inner()) = impulse;
        stats
    }
}

impl Flume {
    /// The slab thickness, m.
    pub fn width(&self) -> f64 {
        SLAB_PARTICLES * self.spacing
    }

    fn scene_text(&self) -> String {
        let (s, w) = (self.spacing, self.width());
        let margin = 4.0 * s;
        format!(
            "[simulation]\nduration = {}\nfps = 100\nparticle_spacing = {s}\n\n\
             [domain]\nmin = [{m}, {m}, {m}]\nmax = [{}, {}, {}]\n\n\
             [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [{}, {w}, {}]\n\n\
             [model]\nmesh = \"tank.obj\"\nup_axis = \"z\"\nfluid_side = \"inside\"\n\n\
             [collision]\nmethod = \"distance\"\n",
            self.duration,
            self.tank_length + margin,
            w + margin,
            self.tank_height + margin,
            self.column_length,
            self.column_height,
            m = -margin,
        )
    }

    /// Runs the scene, calling `observe` after every step and once at t = 0 (`sample` true);
    /// samples land every `sample_interval` s. `probe`: a box (m) whose collider impulse each
    /// step reports.
    pub fn run(
        &self,
        scratch: &Path,
        sample_interval: f64,
        probe: Option<(Vec3, Vec3)>,
        mut observe: impl FnMut(&Step, &Particles),
    ) -> Result<RunStats, String> {
        let mesh = scratch.join("tank.obj");
        let size = Vec3::new(self.tank_length, self.width(), self.tank_height);
        let obj = box_obj("closed box tank of the report's quasi-2-D dam break", size);
        std::fs::write(&mesh, obj).map_err(|e| format!("{}: {e}", mesh.display()))?;
        let file = scratch.join("flume.toml");
        let scene = Scene::parse(&self.scene_text(), &file).map_err(|e| e.to_string())?;
        let collision = scene
            .collision
            .ok_or("the flume scene resolved no [collision] block")?;
        let physics = floodsph::simulation::setup::fluid_parameters(&scene);
        let h = physics.support_radius;
        // The collider of `simulation::setup::collider` for the distance method, over the exact
        // box instead of the grid (band 2d: the field answers everywhere the method looks).
        let field = AabbField::new(
            vec![(
                Vec3::zeros(),
                Vec3::new(self.tank_length, self.width(), self.tank_height),
            )],
            2.0 * collision.distance,
        );
        let config = DistanceConfig {
            collision_distance: collision.distance,
            restitution: collision.restitution,
            push_out_gain: collision.push_out,
            ..DistanceConfig::for_support_radius(h)
        };
        let walls =
            DistanceCollider::new(&field, FluidSide::Inside, config).map_err(|e| e.to_string())?;
        let probed = probe.map(|patch| Probed {
            inner: &walls,
            patch,
            mass: physics.particle_mass,
            before: Mutex::new(Vec::new()),
            impulse: Mutex::new(Vec3::zeros()),
        });
        // Without a probe, the plain collider: no copy of the velocities per step.
        let collider: &dyn Collider = match &probed {
            Some(p) => p,
            None => &walls,
        };
        let mut solver = Solver::new(
            physics,
            scene.neighbour_search,
            scene.domain.min(),
            scene.domain.max(),
        )
        .map_err(|e| floodsph::cli::chain(&e))?;
        let mut particles = Particles::at_rest(scene.fluid_positions(), physics.rest_density);
        let started = Instant::now();
        let first = solver
            .initialise(&mut particles)
            .map_err(|e| floodsph::cli::chain(&e))?;
        let speed_limit = physics.equation_of_state.speed_of_sound();
        let mut stats = RunStats {
            particles: particles.len(),
            steps: 0,
            particle_steps: 0,
            wall_seconds: 0.0,
            max_compression: first.max_compression,
            removed: first.removed as u64,
            scene: scene.clone(),
        };
        let mut time = 0.0;
        observe(
            &Step {
                time,
                dt: 0.0,
                sample: true,
                wall_impulse: Vec3::zeros(),
            },
            &particles,
        );
        let samples = (self.duration / sample_interval).round() as u64;
        for k in 1..=samples {
            let target = k as f64 * sample_interval;
            loop {
                // As simulation::run: land exactly on the sample time.
                let (dt, lands) = floodsph::simulation::land_on(
                    solver.next_dt(&scene.time_stepping),
                    target - time,
                );
                let last = solver.step(&mut particles, dt, collider);
                time = if lands { target } else { time + dt };
                stats.steps += 1;
                stats.particle_steps += particles.len() as u64;
                stats.removed += last.removed as u64;
                stats.max_compression = stats.max_compression.max(last.max_compression);
                if let Some(reason) = floodsph::simulation::blow_up(&last, speed_limit) {
                    return Err(format!(
                        "blow-up at t = {time:.4} s (spacing {} m): {reason}",
                        self.spacing
                    ));
                }
                observe(
                    &Step {
                        time,
                        dt,
                        sample: lands,
                        wall_impulse: probed.as_ref().map_or(Vec3::zeros(), |p| {
                            *p.impulse.lock().unwrap_or_else(|e| e.into_inner())
                        }),
                    },
                    &particles,
                );
                if lands {
                    break;
                }
            }
        }
        stats.wall_seconds = started.elapsed().as_secs_f64();
        Ok(stats)
    }
}

/// A closed box `[0, size]` as an OBJ (8 vertices, 12 outward triangles, Z up), headed by
/// `# comment`: the tank model of a generated scene (`fluid_side = "inside"`).
pub fn box_obj(comment: &str, size: Vec3) -> String {
    let (l, w, h) = (size.x, size.y, size.z);
    let mut text = format!("# {comment}\n");
    for (x, y, z) in [
        (0.0, 0.0, 0.0),
        (l, 0.0, 0.0),
        (l, w, 0.0),
        (0.0, w, 0.0),
        (0.0, 0.0, h),
        (l, 0.0, h),
        (l, w, h),
        (0.0, w, h),
    ] {
        text.push_str(&format!("v {x} {y} {z}\n"));
    }
    text.push_str(
        "f 1 4 3\nf 1 3 2\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\n\
         f 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\nf 2 3 7\nf 2 7 6\n",
    );
    text
}

/// `(x, y)` rows of a reference CSV in `tests/data/reference/` (`#` lines and the header
/// skipped; the first two columns).
pub fn reference_curve(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    Ok(reference_rows(path, 2)?
        .into_iter()
        .map(|r| (r[0], r[1]))
        .collect())
}

/// The first `columns` numbers of every row of a reference CSV (`#` lines and the header
/// skipped); an error for a row with fewer, or for no rows.
pub fn reference_rows(path: &Path, columns: usize) -> Result<Vec<Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (n, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
    {
        let row: Vec<f64> = line
            .split(',')
            .take(columns)
            .map_while(|c| c.trim().parse::<f64>().ok())
            .collect();
        if row.len() < columns {
            return Err(format!(
                "{}:{}: expected {columns} numbers, got `{line}`",
                path.display(),
                n + 1
            ));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(format!("{}: no data rows", path.display()));
    }
    Ok(rows)
}

/// `values` as `a, b, c` (the resolutions in a text).
pub fn list(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Linear interpolation in a curve sorted by x; `None` outside it.
pub fn interpolate(curve: &[(f64, f64)], x: f64) -> Option<f64> {
    curve
        .windows(2)
        .find(|w| x >= w[0].0 && x <= w[1].0)
        .map(|w| {
            let span = w[1].0 - w[0].0;
            if span > 0.0 {
                w[0].1 + (x - w[0].0) / span * (w[1].1 - w[0].1)
            } else {
                w[0].1
            }
        })
}

/// Least-squares slope and intercept of `y` on `x` (`benches/common/fit.rs`, shared with the
/// tests); `None` for fewer than two distinct x.
pub fn least_squares(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let distinct = points.iter().any(|p| p.0 != points[0].0);
    distinct.then(|| crate::fit::least_squares(points))
}

/// The convergence rate: the slope of `ln error` against `ln spacing` (None below two points or
/// with a zero error).
pub fn convergence_rate(spacing_error: &[(f64, f64)]) -> Option<f64> {
    if spacing_error.iter().any(|p| !(p.0 > 0.0 && p.1 > 0.0)) {
        return None;
    }
    crate::page::power_law_exponent(spacing_error)
}

//! A dam break in a closed box tank, run as `simulate` runs it (`floodsph::simulation::run`, a
//! scene written as TOML, frames and `OUT/_gauges.parquet`) and read back through its pressure
//! and level gauges: shared by the `lobovsky` case, the volume-map walls of the `wall_pressure`
//! case and the Ritter and Martin & Moyce runs of the `dam_break` case.
//!
//! The scene sets only what the geometry requires: the tank (a box model, fluid inside), the
//! water column at its upstream wall (x = 0), the spacing, the wall model, the pressure and
//! level gauges (docs/scene.md, `[[gauge]]`) and the duration; every other value is the scene
//! default. The
//! grid is built in process as `preprocess --support-radius h --fluid-side inside` builds it
//! (cell h/2, band h, the volume map for the scene's h), so that one grid serves the three wall
//! models (the distance and intersection methods ignore the volume map).
//!
//! Not here: the signal's processing (binning, peaks: the cases do it), frames (written at
//! [`FPS`] because a run must write them, then deleted unread).

use crate::flume::box_obj;
use crate::scene_runs;
use floodsph::cli::chain;
use floodsph::collision::FluidSide;
use floodsph::distance_grid::GridParams;
use floodsph::geometry::Vec3;
use floodsph::scene::Scene;
use floodsph::simulation::{self, RunOptions, SimulationError};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Frames per second of the runs (the frames are not read: the gauges are).
pub const FPS: f64 = 10.0;

/// A closed tank `[0, size]` with the water column `[0, column]` against its upstream wall, at
/// particle spacing `spacing`, run for `duration` s (rounded up to whole frames), with pressure
/// gauges `(name, point)` and level gauges `(name, [x, y])`.
pub struct Tank {
    pub size: Vec3,
    pub column: Vec3,
    pub spacing: f64,
    pub duration: f64,
    pub gauges: Vec<(String, Vec3)>,
    pub levels: Vec<(String, [f64; 2])>,
}

/// What one run gave.
pub struct GaugeRun {
    pub particles: usize,
    pub steps: u64,
    /// Wall seconds of the run (steps, gauges, frames).
    pub wall: f64,
    /// Time (s) and reason of a blow-up; the gauges up to it are kept.
    pub blow_up: Option<(f64, String)>,
    /// The gauges' sample times, s, per pressure gauge its pressure at them, Pa, and per level
    /// gauge the water depth, m.
    pub time: Vec<f64>,
    pub pressure: Vec<Vec<f64>>,
    pub level: Vec<Vec<f64>>,
    /// The resolved scene (its defaults are what the run used).
    pub scene: Scene,
}

impl Tank {
    fn scene_text(&self, method: &str) -> String {
        let (size, column, s) = (self.size, self.column, self.spacing);
        let m = 4.0 * s;
        let duration = (self.duration * FPS).ceil() / FPS;
        let mut text = format!(
            "[simulation]\nduration = {duration}\nfps = {FPS}\nparticle_spacing = {s}\n\n\
             [domain]\nmin = [{n}, {n}, {n}]\nmax = [{}, {}, {}]\n\n\
             [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [{}, {}, {}]\n\n\
             [model]\nmesh = \"tank.obj\"\nup_axis = \"z\"\nfluid_side = \"inside\"\n\n\
             [collision]\nmethod = \"{method}\"\n\n\
             [output]\ncolumns = [\"frame\", \"time\", \"id\", \"x\", \"y\", \"z\"]\n",
            size.x + m,
            size.y + m,
            size.z + m,
            column.x,
            column.y,
            column.z,
            n = -m,
        );
        for (name, p) in &self.gauges {
            text.push_str(&format!(
                "\n[[gauge]]\nname = \"{name}\"\nkind = \"pressure\"\nposition = [{}, {}, {}]\n",
                p.x, p.y, p.z
            ));
        }
        for (name, [x, y]) in &self.levels {
            text.push_str(&format!(
                "\n[[gauge]]\nname = \"{name}\"\nkind = \"level\"\nposition = [{x}, {y}]\n"
            ));
        }
        text
    }

    /// The scene with `collision.method = method`, as if it were the file `dir/tank.toml`.
    pub fn scene(&self, dir: &Path, method: &str) -> Result<Scene, String> {
        Scene::parse(&self.scene_text(method), &dir.join("tank.toml")).map_err(|e| chain(&e))
    }

    /// The scene with the volume-map walls and `[solver] kind = "dfsph"` (its other keys at
    /// their defaults), as if it were the file `dir/tank.toml`.
    pub fn dfsph_scene(&self, dir: &Path) -> Result<Scene, String> {
        let text = self.scene_text("volume-map") + "\n[solver]\nkind = \"dfsph\"\n";
        Scene::parse(&text, &dir.join("tank.toml")).map_err(|e| chain(&e))
    }

    /// The grid file [`Tank::prepare`] writes into `dir`.
    pub fn grid(dir: &Path) -> PathBuf {
        dir.join("tank.grid")
    }

    /// Writes the tank's mesh (headed by `comment`) and its grid with the volume map into
    /// `dir`; returns the seconds the grid took.
    pub fn prepare(&self, dir: &Path, comment: &str) -> Result<f64, String> {
        let mesh = dir.join("tank.obj");
        std::fs::write(&mesh, box_obj(comment, self.size))
            .map_err(|e| format!("{}: {e}", mesh.display()))?;
        let scene = self.scene(dir, "volume-map")?;
        let params = GridParams::for_support_radius(scene.physics.support_radius);
        scene_runs::build_grid_with_map(&scene, params, Some(FluidSide::Inside), &Tank::grid(dir))
    }

    /// Runs the scene with `method` in `dir` (after [`Tank::prepare`]) and reads its gauges.
    pub fn run(&self, dir: &Path, method: &str) -> Result<GaugeRun, String> {
        let scene = self.scene(dir, method)?;
        let output = dir.join(method);
        let options = RunOptions {
            output: output.clone(),
            grid: Some(Tank::grid(dir)),
            resume: false,
            quiet: true,
            max_memory: floodsph::memory::default_max_memory(),
        };
        let started = Instant::now();
        let (particles, steps, wall, blow_up) = match simulation::run(&scene, &options) {
            Ok(summary) => (
                summary.particles_initial,
                summary.steps,
                summary.wall_time.as_secs_f64(),
                None,
            ),
            Err(SimulationError::BlowUp {
                time, step, reason, ..
            }) => (
                scene.fluid_positions().len(),
                step,
                started.elapsed().as_secs_f64(),
                Some((time, reason)),
            ),
            Err(e) => return Err(format!("{method}: {}", chain(&e))),
        };
        let mut columns = scene_runs::gauges(&output)?;
        let time = columns
            .remove("time")
            .ok_or("_gauges.parquet: no time column")?;
        let mut column = |name: &String| {
            columns
                .remove(name)
                .ok_or_else(|| format!("_gauges.parquet: no column {name}"))
        };
        let pressure = self
            .gauges
            .iter()
            .map(|(name, _)| column(name))
            .collect::<Result<_, _>>()?;
        let level = self
            .levels
            .iter()
            .map(|(name, _)| column(name))
            .collect::<Result<_, _>>()?;
        // The frames are not needed; the scratch directory goes with the case anyway.
        let _ = std::fs::remove_dir_all(&output);
        Ok(GaugeRun {
            particles,
            steps,
            wall,
            blow_up,
            time,
            pressure,
            level,
            scene,
        })
    }
}

/// Box-filter means over bins `[kΔ, (k+1)Δ)` of `x` (`bin` = Δ), a sample weighted by the
/// interval since the one before (a gauge sample closes the step that ends at it); `(bin
/// centre, mean)`.
pub fn bin_means(x: &[f64], values: &[f64], bin: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let (mut sum, mut span, mut index) = (0.0, 0.0, 0u64);
    for k in 1..x.len().min(values.len()) {
        let dx = x[k] - x[k - 1];
        // A step landing exactly on a bin's end belongs to that bin.
        let b = ((x[k] - 1e-9 * bin) / bin).floor().max(0.0) as u64;
        while b > index {
            if span > 0.0 {
                out.push(((index as f64 + 0.5) * bin, sum / span));
            }
            (sum, span) = (0.0, 0.0);
            index += 1;
        }
        sum += values[k] * dx;
        span += dx;
    }
    if span > 0.0 {
        out.push(((index as f64 + 0.5) * bin, sum / span));
    }
    out
}

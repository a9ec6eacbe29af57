//! The scene: what to simulate, read from a TOML file (`docs/scene.md` documents every key).
//!
//! Why it exists: `simulate` needs one validated description of a run (fluid blocks, physical
//! constants, equation of state, time stepping, obstacle model, collision and neighbour-search
//! methods, output) that is also recorded in every artifact built from it. [`Scene::load`] reads
//! and validates the file; every problem is a one-line [`SceneError`] naming the file, the line,
//! the full dotted key and what was expected. Values left out of the file are derived here
//! (support radius from the spacing, speed of sound from the fluid height, ...), so a [`Scene`]
//! holds every value the run uses, and [`Scene::to_json`] records exactly that in the Parquet
//! metadata; [`Scene::hash`] (blake3 of that JSON) ties checkpoints to their scene.
//!
//! Physics (METHOD.md section 1): the particle mass is calibrated on the initial lattice,
//! `particle_mass = rest_density / Σ_j W_poly6(|x_i − x_j|, h)` summed over the infinite cubic
//! lattice of pitch `particle_spacing` around one site, itself included
//! ([`crate::solver::particle_mass_for_spacing`]), so that a particle inside the lattice at rest
//! has exactly the rest density under Eq 4 (`ρ0 s³` would start it 1 % over density at
//! `h = 2 s`, a spurious Tait pressure larger than the hydrostatic one). Also the equations of
//! state of Eq 13 (`linear`) and Tait, the surface tension of Eqs 16-17, the collision
//! constants of Eqs 19-20 (section 3).
//!
//! The named choices are the library's own types ([`EquationOfState`], [`TimeStepping`],
//! [`NeighbourMethod`], [`SurfaceTension`], [`UpAxis`], [`FluidSide`]), serialised with the
//! scene file's names, so the run uses exactly what the scene records.
//!
//! What it does not do: it does not read the mesh or the grid (it only checks that the mesh
//! exists), and it does not hold the grid's cell size and band: the grid file records those, the
//! pipelines keep them beside the mesh (`scenes/*/grid.mk`), and `simulate` checks at load that
//! the band covers `collision.distance`.

mod error;
mod lattice;
mod locate;
mod schema;
mod validate;

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

use crate::collision::FluidSide;
use crate::eos::EquationOfState;
use crate::gauges::Gauge;
use crate::geometry::Vec3;
use crate::mesh::UpAxis;
use crate::solver::{DensityModel, NeighbourMethod, SolverKind, SurfaceTension, TimeStepping};

pub use error::SceneError;

/// Frames are numbered with six digits in file names (`frame_000042.parquet`), so that names
/// sort in frame order; a scene may not ask for more.
pub const MAX_FRAMES: u64 = 1_000_000;

/// A validated scene with every default resolved. Units: SI (m, s, kg, Pa); world Z-up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Simulated time, s.
    pub duration: f64,
    /// Frames written per simulated second; frame `i` is the state at `t = i / fps`.
    pub fps: f64,
    /// Distance between neighbouring particles of the initial lattice, m.
    pub particle_spacing: f64,
    /// Particles leaving this box are removed (and counted by the driver).
    pub domain: Aabb,
    /// Boxes filled with fluid at rest at t = 0.
    pub fluid: Vec<Aabb>,
    pub physics: Physics,
    /// WCSPH's time stepping (DFSPH steps by its own settings in `solver`).
    pub time_stepping: TimeStepping,
    /// WCSPH (the default, left out of the JSON so that the scenes written before the choice
    /// keep their hash) or DFSPH with its settings.
    #[serde(default, skip_serializing_if = "SolverKind::is_wcsph")]
    pub solver: SolverKind,
    /// The static obstacle (a city, a tank); `None`: the domain box only.
    pub model: Option<Model>,
    /// Collision with the model; present exactly when `model` is.
    pub collision: Option<Collision>,
    pub neighbour_search: NeighbourMethod,
    pub output: Output,
    /// Sampled during the run into `OUT/_gauges.parquet` (`crate::gauges`).
    pub gauges: Vec<Gauge>,
    /// The directory relative paths of the file are resolved against (not part of the JSON or
    /// the hash: moving a scene with its mesh does not change what is simulated).
    #[serde(skip)]
    pub directory: PathBuf,
}

/// An axis-aligned box, m.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    pub fn min(&self) -> Vec3 {
        Vec3::from(self.min)
    }
    pub fn max(&self) -> Vec3 {
        Vec3::from(self.max)
    }
    /// True when `point` lies in the closed box.
    pub fn contains(&self, point: &Vec3) -> bool {
        (0..3).all(|a| point[a] >= self.min[a] && point[a] <= self.max[a])
    }
}

/// Physical constants of the fluid (METHOD.md section 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Physics {
    /// ρ0, kg/m³.
    pub rest_density: f64,
    /// m, kg: `ρ0 / Σ_j W_poly6` over the initial lattice (derived, never read from the scene
    /// file; see the module doc).
    pub particle_mass: f64,
    /// h, m: neighbours are closer than h.
    pub support_radius: f64,
    /// μ of Eq 15, Pa·s.
    pub viscosity: f64,
    /// Monaghan's α (dimensionless).
    pub artificial_viscosity: f64,
    /// g, m/s² (world Z-up: `[0, 0, -9.81]`).
    pub gravity: [f64; 3],
    pub equation_of_state: EquationOfState,
    /// Eqs 16-17; `None` (the default) costs nothing.
    pub surface_tension: Option<SurfaceTension>,
    /// Summation (Eq 4, the paper's) or the continuity equation.
    pub density: DensityModel,
    /// δ of the density diffusion (continuity only; 0 off).
    pub density_diffusion: f64,
    pub gradient_correction: GradientCorrection,
}

/// Whether the pressure gradient sums are corrected for the kernel's lattice moment.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GradientCorrection {
    /// Eq 14 as the solver writes it.
    None,
    /// Divided by the spiky gradient's moment on the initial lattice
    /// ([`crate::solver::lattice_gradient_scale`]): exact for a linear pressure on the lattice.
    Lattice,
    /// Per particle, by the inverse of its neighbours' (and the walls') gradient moment (Bonet &
    /// Lok 1999): exact for a linear pressure whatever the arrangement.
    Kernel,
}

/// The static obstacle mesh and its nearest-face grid (METHOD.md section 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// The OBJ file, as written in the scene (relative to the scene's directory).
    pub mesh: PathBuf,
    pub up_axis: UpAxis,
    /// Factor from mesh units to metres.
    pub scale: f64,
    pub fluid_side: FluidSide,
    /// The nearest-face grid file made by `preprocess`, as written (or derived from `mesh`);
    /// it records its own cell size and band.
    pub grid: PathBuf,
}

/// How particles are kept out of the model.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CollisionMethod {
    /// Section 4.2: distance from the nearest-face grid, reflection and push-out (Eq 20).
    Distance,
    /// Section 4.1: segment-mesh intersection and reflection (Eq 19).
    Intersection,
    /// Walls that are part of the SPH sums, from the grid's boundary volume map
    /// (`walls::bender2019`), with the distance method's projections as the leak guard.
    VolumeMap,
}

/// Collision constants (Eqs 19-20).
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Collision {
    pub method: CollisionMethod,
    /// c_R in [0, 1].
    pub restitution: f64,
    /// c of Eq 20 as a spring stiffness, 1/s² (distance method; applied × Δt).
    pub push_out: f64,
    /// d, m: the distance method acts closer than this.
    pub distance: f64,
    /// β in [0, 1] of the volume-map walls: 1 no-slip, 0 free slip.
    pub friction: f64,
}

/// A column of the Parquet frames (`docs/frames.md`).
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Column {
    Frame,
    Time,
    Id,
    X,
    Y,
    Z,
    Vx,
    Vy,
    Vz,
    Density,
    Pressure,
}

impl Column {
    /// Every column, in the order they are written.
    pub const ALL: [Column; 11] = [
        Column::Frame,
        Column::Time,
        Column::Id,
        Column::X,
        Column::Y,
        Column::Z,
        Column::Vx,
        Column::Vy,
        Column::Vz,
        Column::Density,
        Column::Pressure,
    ];
    /// The columns every frame has (`output.columns` cannot drop them).
    pub const REQUIRED: [Column; 6] = [
        Column::Frame,
        Column::Time,
        Column::Id,
        Column::X,
        Column::Y,
        Column::Z,
    ];

    /// The column's name in the Parquet file.
    pub fn name(self) -> &'static str {
        match self {
            Column::Frame => "frame",
            Column::Time => "time",
            Column::Id => "id",
            Column::X => "x",
            Column::Y => "y",
            Column::Z => "z",
            Column::Vx => "vx",
            Column::Vy => "vy",
            Column::Vz => "vz",
            Column::Density => "density",
            Column::Pressure => "pressure",
        }
    }

    /// The column's unit (recorded in the Parquet metadata).
    pub fn unit(self) -> &'static str {
        match self {
            Column::Frame | Column::Id => "1",
            Column::Time => "s",
            Column::X | Column::Y | Column::Z => "m",
            Column::Vx | Column::Vy | Column::Vz => "m/s",
            Column::Density => "kg/m^3",
            Column::Pressure => "Pa",
        }
    }
}

/// What the frame files hold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// In [`Column::ALL`] order; always holds [`Column::REQUIRED`].
    pub columns: Vec<Column>,
    /// Gauge samples per second (Hz); `None`: every solver step.
    pub gauge_rate: Option<f64>,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            columns: Column::ALL.to_vec(),
            gauge_rate: None,
        }
    }
}

impl Output {
    pub fn has(&self, column: Column) -> bool {
        self.columns.contains(&column)
    }
}

/// blake3 of the scene's canonical JSON.
#[derive(Copy, Clone, PartialEq, Eq, Hash)]
pub struct SceneHash(pub [u8; 32]);

impl SceneHash {
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

impl fmt::Display for SceneHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

impl fmt::Debug for SceneHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SceneHash({})", self.to_hex())
    }
}

impl Scene {
    /// Reads and validates a scene file; relative paths in it are resolved against its
    /// directory.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::parse(&text, path)
    }

    /// Validates scene text as if read from `file` (which names it in errors and whose
    /// directory relative paths are resolved against; the file itself is not read).
    pub fn parse(text: &str, file: &Path) -> Result<Scene, SceneError> {
        validate::parse(text, file)
    }

    /// The canonical JSON of the resolved scene (struct order, every default filled in): what
    /// the frames' metadata records and what [`Scene::hash`] hashes.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a scene always serialises to JSON")
    }

    /// Reads back [`Scene::to_json`] (e.g. from a frame's metadata). Paths stay as written;
    /// `directory` is empty.
    pub fn from_json(json: &str) -> Result<Scene, SceneError> {
        serde_json::from_str(json).map_err(SceneError::Json)
    }

    /// blake3 of [`Scene::to_json`]: two scene files that resolve to the same values (one
    /// spelling out a default, one leaving it out) have the same hash.
    pub fn hash(&self) -> SceneHash {
        SceneHash(*blake3::hash(self.to_json().as_bytes()).as_bytes())
    }

    /// m, kg (calibrated on the lattice: see the module doc).
    pub fn particle_mass(&self) -> f64 {
        self.physics.particle_mass
    }

    /// The initial particle positions: a cubic lattice of pitch `particle_spacing` anchored at
    /// the first fluid block's `min` corner (cell-centred: a block `[0, L]` holds
    /// `L / spacing` layers), each block filled with the lattice sites whose centres lie inside
    /// it. A site shared by overlapping
    /// blocks is kept once, by the first block listing it. Order: block by block, x fastest,
    /// then y, then z; the index is the particle's id.
    pub fn fluid_positions(&self) -> Vec<Vec3> {
        lattice::fluid_positions(self)
    }

    /// Number of particles [`Scene::fluid_positions`] makes, without making them.
    pub fn particle_count(&self) -> u64 {
        lattice::particle_count(self)
    }

    /// Time between written frames, s.
    pub fn frame_interval(&self) -> f64 {
        1.0 / self.fps
    }

    /// Frames written: 0 (the initial state) up to the last `i` with `i / fps <= duration`.
    pub fn frame_count(&self) -> u32 {
        frame_count(self.duration, self.fps) as u32
    }

    /// The time of frame `frame`, s (`frame / fps`).
    pub fn frame_time(&self, frame: u32) -> f64 {
        frame as f64 / self.fps
    }

    /// g as a vector, m/s².
    pub fn gravity(&self) -> Vec3 {
        Vec3::from(self.physics.gravity)
    }

    /// The model's mesh file, resolved against the scene's directory.
    pub fn mesh_path(&self) -> Option<PathBuf> {
        self.model.as_ref().map(|m| self.directory.join(&m.mesh))
    }

    /// The model's grid file, resolved against the scene's directory.
    pub fn grid_path(&self) -> Option<PathBuf> {
        self.model.as_ref().map(|m| self.directory.join(&m.grid))
    }
}

/// Frames in `[0, duration]` at `fps`; a tolerance of 1e-9 frame keeps `duration = 1, fps = 30`
/// from losing its last frame to rounding.
fn frame_count(duration: f64, fps: f64) -> u64 {
    ((duration * fps) + 1e-9).floor() as u64 + 1
}

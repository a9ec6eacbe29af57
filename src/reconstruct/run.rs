//! The `reconstruct` stage around [`reconstruct_surface`]: which frames, where their parameters
//! come from, the model to fit onto, and where each mesh goes.
//!
//! Why it exists: a frame file carries its scene (spacing, support radius, mass, rest density)
//! and the hash of the model mesh it collided with, so the binary needs only the frames and,
//! for fitting, the model's nearest-face grid: refused when it was built from another mesh.
//! Each surface is written atomically (PLY, `surface_NNNNNN.ply` in a directory, or one file,
//! or stdout for pipes).

use super::{reconstruct_surface, ReconstructError, ReconstructionParameters};
use crate::atomic_file::is_stdio;
use crate::cli::{Classify, ExitKind};
use crate::collision::FluidSide;
use crate::distance_grid::{DistanceGrid, GridError};
use crate::frames::{self, FrameData, FramesError};
use crate::geometry::{SurfaceField, SurfaceQuery, Vec3};
use crate::ply::{self, PlyError};
use crate::progress::Progress;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Which frames of a frames directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FrameSelection {
    /// Every frame of the directory.
    All,
    /// Frames `first ..= last` (those that exist; at least one must).
    Range { first: u32, last: u32 },
}

/// A validated `reconstruct` invocation.
#[derive(Clone, Debug)]
pub struct ReconstructConfig {
    /// A frames directory, one frame file, or `-` (one frame on stdin).
    pub input: PathBuf,
    pub selection: FrameSelection,
    /// A PLY file (or `-`) for one frame; a directory for several.
    pub output: PathBuf,
    /// The model's grid, for fitting (Eq 21); required when the frames collided with a model,
    /// unless `fit` is false.
    pub grid: Option<PathBuf>,
    pub fit: bool,
    /// Cell edge, m; `None`: [`super::DEFAULT_CELL_FRACTION`] × the particle spacing.
    pub cell_size: Option<f64>,
    pub iso_level: Option<f64>,
    pub fit_distance: Option<f64>,
    pub smoothing_iterations: usize,
    pub quiet: bool,
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReconstructSummary {
    pub frames: usize,
    pub particles: usize,
    pub triangles: usize,
    pub wall_time: Duration,
}

impl ReconstructSummary {
    pub fn line(&self) -> String {
        let seconds = self.wall_time.as_secs_f64();
        format!(
            "reconstruct: {} frames, {} particles, {} triangles, {:.2} s wall, {:.3} M particles/s",
            self.frames,
            self.particles,
            self.triangles,
            seconds,
            if seconds > 0.0 {
                self.particles as f64 / seconds / 1e6
            } else {
                0.0
            }
        )
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ReconstructRunError {
    #[error(transparent)]
    Frames(#[from] FramesError),
    #[error("{name}: the frame has no floodsph scene metadata (needed for spacing, support radius and mass): was it written by `simulate`?")]
    NoScene { name: String },
    #[error("{name}: scene metadata")]
    Scene {
        name: String,
        #[source]
        source: crate::scene::SceneError,
    },
    /// The grid's own errors name its file.
    #[error("grid")]
    Grid {
        #[source]
        source: GridError,
    },
    #[error("grid {}: built from another mesh than the one the frames collided with; rebuild it with `preprocess` from the scene's model mesh", path.display())]
    ForeignGrid { path: PathBuf },
    #[error("{name}: the frames collided with a model: give its grid with --grid (or --no-fit)")]
    GridNeeded { name: String },
    #[error("{}: several frames need a directory as output (surface_NNNNNN.ply files in it), not a file", path.display())]
    OutputNotDirectory { path: PathBuf },
    #[error("{}: the directory holds no frame_NNNNNN.parquet files (what `simulate -o` writes)", path.display())]
    NoFrameFiles { path: PathBuf },
    #[error("{}: no frames in {first}..={last}", path.display())]
    EmptySelection {
        path: PathBuf,
        first: u32,
        last: u32,
    },
    #[error("reading standard input")]
    Stdin(#[source] std::io::Error),
    #[error("creating {}", path.display())]
    CreateDir {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("frame {frame}")]
    Reconstruct {
        frame: u32,
        #[source]
        source: ReconstructError,
    },
    #[error(transparent)]
    Ply(#[from] PlyError),
}

impl Classify for ReconstructRunError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            ReconstructRunError::Frames(e) => e.exit_kind(),
            ReconstructRunError::Grid { source, .. } => source.exit_kind(),
            ReconstructRunError::Reconstruct { source, .. } => source.exit_kind(),
            ReconstructRunError::Ply(e) => e.exit_kind(),
            ReconstructRunError::CreateDir { .. } => ExitKind::Runtime,
            _ => ExitKind::BadInput,
        }
    }
}

/// The model seen from the fluid. Fitting (Eq 21) reads a negative signed distance as "behind
/// the model" and projects such vertices however far they are, while the grid's sign is
/// negative behind the outward normals: for a container (`fluid_side = "inside"`, the box tank)
/// that is where the water is, and every vertex within the grid's band would be glued to a
/// wall. Turning the field inside out for such a model makes "behind" mean "not the fluid's
/// side" for either kind.
struct FluidFacing<'a> {
    grid: &'a DistanceGrid,
    side: FluidSide,
}

impl SurfaceField for FluidFacing<'_> {
    fn query(&self, point: &Vec3) -> Option<SurfaceQuery> {
        let mut q = self.grid.query(point)?;
        if self.side == FluidSide::Inside {
            q.signed_distance = -q.signed_distance;
            q.normal = -q.normal;
        }
        Some(q)
    }
}

/// The file name of frame `frame`'s surface in an output directory.
pub fn surface_file_name(frame: u32) -> String {
    format!("surface_{frame:06}.ply")
}

/// A frame to reconstruct, read lazily from `source` (`None`: already read, from stdin).
enum Source {
    Dir(PathBuf),
    File(PathBuf),
    Stdin(Box<FrameData>),
}

/// Runs the reconstruction of the selected frames.
pub fn run(config: &ReconstructConfig) -> Result<ReconstructSummary, ReconstructRunError> {
    let started = std::time::Instant::now();
    let (source, frames) = select(config)?;
    let several = frames.len() > 1 || config.output.is_dir();
    // `-o out.ply` with several frames would otherwise become a directory named `out.ply`.
    let names_a_file = !config.output.is_dir()
        && config
            .output
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("ply"));
    if several && (is_stdio(&config.output) || config.output.is_file() || names_a_file) {
        return Err(ReconstructRunError::OutputNotDirectory {
            path: config.output.clone(),
        });
    }
    // Read and check the first frame (parameters, model) before writing anything.
    let first = read(&source, frames[0])?;
    let name = config.input.display().to_string();
    let scene = first
        .metadata
        .scene()
        .map_err(|source| ReconstructRunError::Scene {
            name: name.clone(),
            source,
        })?
        .ok_or_else(|| ReconstructRunError::NoScene { name: name.clone() })?;
    let grid = load_grid(config, &first, &name)?;
    let params = ReconstructionParameters {
        particle_spacing: scene.particle_spacing,
        support_radius: scene.physics.support_radius,
        particle_mass: scene.physics.particle_mass,
        rest_density: scene.physics.rest_density,
        cell_size: config
            .cell_size
            .unwrap_or(super::DEFAULT_CELL_FRACTION * scene.particle_spacing),
        iso_level: config.iso_level,
        fit_distance: config.fit_distance,
        smoothing_iterations: config.smoothing_iterations,
    };
    params
        .validate()
        .map_err(|source| ReconstructRunError::Reconstruct {
            frame: frames[0],
            source,
        })?;
    if several {
        std::fs::create_dir_all(&config.output).map_err(|source| {
            ReconstructRunError::CreateDir {
                path: config.output.clone(),
                source,
            }
        })?;
    }

    let progress = Progress::new(frames.len() as u64, "frames", config.quiet);
    let mut summary = ReconstructSummary::default();
    let mut pending = Some(first);
    for &frame in &frames {
        let data = match pending.take() {
            Some(data) => data,
            None => read(&source, frame)?,
        };
        let positions: Vec<Vec3> = data
            .position
            .iter()
            .map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            .collect();
        let facing = grid.as_ref().map(|grid| FluidFacing {
            grid,
            side: scene
                .model
                .as_ref()
                .map_or(FluidSide::Outside, |m| m.fluid_side),
        });
        let field = facing.as_ref().map(|f| f as &dyn SurfaceField);
        let (mesh, stats) = reconstruct_surface(&positions, &params, field)
            .map_err(|source| ReconstructRunError::Reconstruct { frame, source })?;
        let target = if several {
            config.output.join(surface_file_name(data.frame))
        } else {
            config.output.clone()
        };
        ply::write_ply(&target, &mesh)?;
        summary.frames += 1;
        summary.particles += stats.particles;
        summary.triangles += stats.triangles;
        progress.inc(1);
    }
    summary.wall_time = started.elapsed();
    progress.finish(summary.line());
    Ok(summary)
}

fn select(config: &ReconstructConfig) -> Result<(Source, Vec<u32>), ReconstructRunError> {
    let input = &config.input;
    if is_stdio(input) {
        let mut bytes = Vec::new();
        std::io::stdin()
            .read_to_end(&mut bytes)
            .map_err(ReconstructRunError::Stdin)?;
        let data = frames::read_frame_bytes(bytes, "standard input", None)?;
        let frame = data.frame;
        return Ok((Source::Stdin(Box::new(data)), vec![frame]));
    }
    if !input.is_dir() {
        let data = frames::read_frame(input, None)?;
        return Ok((Source::File(input.clone()), vec![data.frame]));
    }
    let available = frames::list_frames(input)?;
    if available.is_empty() {
        return Err(ReconstructRunError::NoFrameFiles {
            path: input.clone(),
        });
    }
    let chosen: Vec<u32> = match config.selection {
        FrameSelection::All => available,
        FrameSelection::Range { first, last } => {
            if first == last && !available.contains(&first) {
                // Let the reader name the frames that do exist.
                frames::read_frame(input, Some(first))?;
            }
            available
                .into_iter()
                .filter(|f| (first..=last).contains(f))
                .collect()
        }
    };
    // A directory with frames: only a range can select none of them.
    if let (true, FrameSelection::Range { first, last }) = (chosen.is_empty(), &config.selection) {
        return Err(ReconstructRunError::EmptySelection {
            path: input.clone(),
            first: *first,
            last: *last,
        });
    }
    Ok((Source::Dir(input.clone()), chosen))
}

fn read(source: &Source, frame: u32) -> Result<FrameData, ReconstructRunError> {
    Ok(match source {
        Source::Dir(dir) => frames::read_frame(dir, Some(frame))?,
        Source::File(file) => frames::read_frame(file, None)?,
        Source::Stdin(data) => (**data).clone(),
    })
}

fn load_grid(
    config: &ReconstructConfig,
    first: &FrameData,
    name: &str,
) -> Result<Option<DistanceGrid>, ReconstructRunError> {
    if !config.fit {
        return Ok(None);
    }
    let Some(recorded) = &first.metadata.model_mesh_hash else {
        // No model in the run: nothing to fit onto (a given --grid is still checked to load).
        return match &config.grid {
            Some(path) => load(path).map(Some),
            None => Ok(None),
        };
    };
    let path = config
        .grid
        .as_ref()
        .ok_or_else(|| ReconstructRunError::GridNeeded {
            name: name.to_string(),
        })?;
    let grid = load(path)?;
    if blake3::Hash::from_bytes(grid.mesh_hash()).to_hex().as_str() != recorded {
        return Err(ReconstructRunError::ForeignGrid { path: path.clone() });
    }
    Ok(Some(grid))
}

/// The grid's nearest faces: fitting asks nothing else of it (its volume map is left unread).
fn load(path: &Path) -> Result<DistanceGrid, ReconstructRunError> {
    DistanceGrid::load_without_volume_map(path)
        .map_err(|source| ReconstructRunError::Grid { source })
}

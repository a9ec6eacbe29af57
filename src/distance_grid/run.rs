//! The two commands of `preprocess`, as library calls: build a grid file from a mesh, and probe a
//! grid file at points read from CSV.
//!
//! Why here: binaries stay thin (clap struct → validated config → one call); this module holds
//! the pipeline, the summary line and the CSV handling so that they are testable.

use super::{format_bytes, BuildOptions, DistanceGrid, GridError, GridParams};
use crate::atomic_file::is_stdio;
use crate::cli::{CliError, Context};
use crate::geometry::Vec3;
use crate::mesh::{load_model, ObjOptions};
use crate::progress::Progress;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// A validated `preprocess MESH -o GRID` invocation.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildConfig {
    pub mesh: PathBuf,
    pub output: PathBuf,
    pub obj: ObjOptions,
    pub params: GridParams,
    /// The scene's support radius: a volume map is built for it (and it gave the defaults).
    pub support_radius: Option<f64>,
    /// The side the volume map is for (`None`: both).
    pub fluid_side: Option<crate::collision::FluidSide>,
    pub cell_size_given: bool,
    pub band_given: bool,
    pub max_memory: u64,
    pub quiet: bool,
    /// Refuse a mesh with any defect of the mesh report (docs/meshes.md).
    pub strict: bool,
}

/// Builds and writes the grid; prints the parameters, progress and the one-line summary on
/// stderr (unless quiet).
pub fn build_grid_file(config: &BuildConfig) -> Result<(), CliError> {
    let started = std::time::Instant::now();
    let say = |line: String| {
        if !config.quiet {
            eprintln!("{line}");
        }
    };
    // Each value the build uses, with where it came from; h only when given (without it no
    // volume map is built, and the defaults are fixed lengths, not a support radius).
    let origin = |given: bool, flag: &'static str, default: &'static str| match (
        given,
        config.support_radius,
    ) {
        (true, _) => flag,
        (false, Some(_)) => default,
        (false, None) => "default",
    };
    let map = match config.support_radius {
        Some(h) => format!(", volume map for support radius h = {h} m (--support-radius)"),
        None => String::new(),
    };
    say(format!(
        "preprocess: band {} m ({}), cell size {} m ({}){map}",
        config.params.band,
        origin(config.band_given, "--band", "default: h"),
        config.params.cell_size,
        origin(config.cell_size_given, "--cell-size", "default: h/2"),
    ));
    // Fail before the expensive part if the output cannot be written there.
    if !is_stdio(&config.output) {
        let parent = match config.output.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !parent.is_dir() {
            return Err(CliError::bad_input(format!(
                "-o {}: directory {} does not exist",
                config.output.display(),
                parent.display()
            )));
        }
    }
    // Loaded with its windings repaired; the report (topology, repair, closure, defects) costs
    // milliseconds per 10 k faces.
    let (loaded, analysis) = load_model(&config.mesh, &config.obj)?;
    let faces = loaded.mesh.face_count();
    let report = analysis.report.clone();
    say(format!("preprocess: mesh: {report}"));
    if config.strict && report.defect_count() > 0 {
        return Err(CliError::bad_input(format!(
            "{}: --strict: {} defects ({}); see docs/meshes.md",
            config.mesh.display(),
            report.defect_count(),
            report.defects().join("; ")
        )));
    }
    let progress = Progress::new(100, "%", config.quiet);
    progress.set_message("building grid");
    let report_json = report.to_json();
    let report = |done: u64, total: u64| progress.set_position(done * 100 / total.max(1));
    let options = BuildOptions {
        max_memory: config.max_memory,
        progress: Some(&report),
    };
    let (mut grid, _stats) = DistanceGrid::build(loaded.mesh, &config.params, &options)
        .with_context(|| format!("building the grid of {}", config.mesh.display()))?;
    grid.set_mesh_report(report_json);
    let winding_cells = grid.set_winding_sign(&analysis);
    let mut map_summary = String::new();
    if let Some(h) = config.support_radius {
        progress.set_message("building volume map");
        progress.set_position(0);
        let map_started = std::time::Instant::now();
        let stats = grid
            .build_volume_map(
                h,
                config.fluid_side,
                &crate::volume_map::build::pseudonormal_winding,
                Some(&report),
            )
            .with_context(|| format!("building the volume map of {}", config.mesh.display()))?;
        map_summary = format!(
            ", volume map {} cells ({} exact, {} linear, {} quadratic residuals) in {:.2} s",
            stats.cells,
            stats.cells - stats.linear_cells - stats.quadratic_cells,
            stats.linear_cells,
            stats.quadratic_cells,
            map_started.elapsed().as_secs_f64()
        );
    }
    progress.set_message("writing");
    grid.save(&config.output)?;
    let cells = grid.cell_stats();
    let file_size = std::fs::metadata(&config.output)
        .map(|m| m.len())
        .unwrap_or(0);
    progress.finish(format!(
        "preprocess: {} -> {}: {faces} faces ({} degenerate skipped), {} cells stored in {} bricks, candidates per cell mean {:.2} max {}, sign by winding number in {winding_cells} cells{map_summary}, file {}, memory {}, {:.2} s",
        config.mesh.display(),
        config.output.display(),
        loaded.degenerate_skipped,
        cells.cells,
        cells.bricks,
        cells.mean_candidates(),
        cells.max_candidates,
        format_bytes(file_size),
        format_bytes(grid.memory_bytes()),
        started.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// The CSV header `probe` prints.
pub const PROBE_HEADER: &str = "x,y,z,distance,signed_distance,nx,ny,nz,face";

/// Answers every point of `points` (CSV `x,y,z`, header optional, `-` for stdin) from the grid
/// file, one CSV row each on `out`. Returns the number of points.
pub fn probe(grid: &Path, points: &Path, out: &mut impl Write) -> Result<usize, CliError> {
    let grid = DistanceGrid::load(grid)?;
    let source_name = if is_stdio(points) {
        "standard input".to_string()
    } else {
        points.display().to_string()
    };
    let read_error = |source| GridError::ReadPoints {
        source_name: source_name.clone(),
        source,
    };
    let reader: Box<dyn BufRead> = if is_stdio(points) {
        Box::new(std::io::stdin().lock())
    } else {
        Box::new(std::io::BufReader::new(
            std::fs::File::open(points).map_err(read_error)?,
        ))
    };
    let write = |e| CliError::from(GridError::WriteResults(e));
    writeln!(out, "{PROBE_HEADER}").map_err(write)?;
    let mut count = 0;
    for (n, line) in reader.lines().enumerate() {
        let line = line.map_err(read_error)?;
        let text = line.trim();
        if text.is_empty() {
            continue;
        }
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        let values: Option<Vec<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
        let p = match values {
            Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
                Vec3::new(v[0], v[1], v[2])
            }
            // A header (no field a number) is allowed as the first line.
            None if n == 0 && fields.iter().all(|f| f.parse::<f64>().is_err()) => continue,
            _ => {
                return Err(GridError::Points {
                    source_name,
                    line: n + 1,
                    what: format!("expected `x,y,z` with 3 finite numbers, found `{text}`"),
                }
                .into())
            }
        };
        match grid.query(&p) {
            Some(q) => writeln!(
                out,
                "{},{},{},{},{},{},{},{},{}",
                p.x,
                p.y,
                p.z,
                q.distance,
                q.signed_distance,
                q.normal.x,
                q.normal.y,
                q.normal.z,
                q.face.0
            ),
            None => writeln!(out, "{},{},{},,,,,,", p.x, p.y, p.z),
        }
        .map_err(write)?;
        count += 1;
    }
    out.flush().map_err(write)?;
    Ok(count)
}

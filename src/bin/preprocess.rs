//! `preprocess`: triangle mesh (OBJ, STL, glTF) -> nearest-face grid file, and `preprocess probe`
//! to query one.
//!
//! ```text
//! preprocess MESH -o GRID [--support-radius H] [--cell-size S] [--band B] [--scale F]
//!            [--up-axis y|z] [--max-memory BYTES] [--strict] [--quiet]
//! preprocess probe GRID POINTS        (POINTS: CSV x,y,z, or - for stdin)
//! ```
//! The bare form builds (a mesh file literally named `probe` must be given as `./probe`).

use clap::{Args, Parser, Subcommand};
use floodsph::cli::{run, CliError};
use floodsph::collision::FluidSide;
use floodsph::distance_grid::run::{build_grid_file, probe, BuildConfig};
use floodsph::distance_grid::GridParams;
use floodsph::memory::max_memory_option;
use floodsph::mesh::{ObjOptions, UpAxis};
use std::path::PathBuf;
use std::process::ExitCode;

/// Builds the nearest-face grid of a mesh (the collision and surface-fitting accelerator), or
/// probes one.
#[derive(Parser, Debug)]
#[command(
    name = "preprocess",
    version,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    build: BuildArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Answers queries from a grid file: one CSV row per point on stdout
    /// (x,y,z,distance,signed_distance,nx,ny,nz,face; empty fields beyond the band).
    Probe {
        /// The grid file.
        grid: PathBuf,
        /// CSV of points `x,y,z` (header optional), or `-` for standard input.
        points: PathBuf,
    },
}

#[derive(Args, Debug)]
struct BuildArgs {
    /// The mesh: Wavefront OBJ, STL (binary or ASCII) or glTF 2.0 (.gltf, .glb), by extension;
    /// all objects merged, polygons triangulated.
    #[arg(required = true)]
    mesh: Option<PathBuf>,
    /// The grid file to write.
    #[arg(short, long, required = true, value_name = "GRID")]
    output: Option<PathBuf>,
    /// SPH support radius h of the scene, m: builds the boundary volume map for h (the
    /// volume-map wall model needs it) and makes band = h, cell size = h/2 the defaults.
    /// Without it no map is built, and band and cell size default to 1 m and 0.5 m.
    #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
    support_radius: Option<f64>,
    /// Where the scene's fluid is (its `model.fluid_side`): outside (obstacles, a city),
    /// inside (a tank) or both. With one side the volume map leaves out the cells wholly inside
    /// the solid (smaller and faster to build); `simulate` refuses it for the other side.
    #[arg(long, value_name = "SIDE", default_value = "both")]
    fluid_side: String,
    /// Edge of a grid cell, m [default: h/2].
    #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
    cell_size: Option<f64>,
    /// Queries answer within this distance of the surface, m [default: h].
    #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
    band: Option<f64>,
    /// Metres per mesh unit.
    #[arg(
        long,
        value_name = "FACTOR",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    scale: f64,
    /// The mesh's up axis: y (the OBJ and glTF convention, rotated to the Z-up world) or z (most
    /// STL exports).
    #[arg(long, value_name = "AXIS", default_value = "y")]
    up_axis: String,
    /// Refuse a grid needing more memory than this (e.g. 4GiB, 512MiB, 1000000)
    /// [default: the machine's physical memory, as for `simulate`].
    #[arg(long, value_name = "BYTES")]
    max_memory: Option<String>,
    /// Refuse (exit code 2) a mesh with any defect of the mesh report: flipped faces, open
    /// boundary edges (other than the ground's rim on the bounding box, which the closure
    /// closes, and T-junctions), non-manifold edges, duplicated or degenerate faces,
    /// non-orientable shells, overlapping closed shells; the message names the first faces and
    /// their lines (docs/meshes.md). The bundled city is not strict-clean (open building bottoms,
    /// the basin's touching walls).
    #[arg(long)]
    strict: bool,
    /// No parameters line, mesh report, progress bar or summary.
    #[arg(short, long)]
    quiet: bool,
}

fn positive(flag: &str, value: f64) -> Result<f64, CliError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(CliError::bad_input(format!(
            "{flag} {value}: expected a positive number of metres"
        )))
    }
}

impl TryFrom<BuildArgs> for BuildConfig {
    type Error = CliError;
    fn try_from(a: BuildArgs) -> Result<Self, CliError> {
        let h = a
            .support_radius
            .map(|h| positive("--support-radius", h))
            .transpose()?;
        let defaults = GridParams::for_support_radius(h.unwrap_or(1.0));
        let params = GridParams {
            cell_size: positive("--cell-size", a.cell_size.unwrap_or(defaults.cell_size))?,
            band: positive("--band", a.band.unwrap_or(defaults.band))?,
        };
        if !(a.scale.is_finite() && a.scale > 0.0) {
            return Err(CliError::bad_input(format!(
                "--scale {}: expected a positive factor",
                a.scale
            )));
        }
        let up_axis: UpAxis = a
            .up_axis
            .parse()
            .map_err(|e| CliError::bad_input(format!("--up-axis: {e}")))?;
        let fluid_side = match a.fluid_side.to_ascii_lowercase().as_str() {
            "both" => None,
            "outside" => Some(FluidSide::Outside),
            "inside" => Some(FluidSide::Inside),
            other => {
                return Err(CliError::bad_input(format!(
                    "--fluid-side `{other}`: expected outside, inside or both"
                )))
            }
        };
        let max_memory = max_memory_option(a.max_memory.as_deref()).map_err(CliError::bad_input)?;
        let (Some(mesh), Some(output)) = (a.mesh, a.output) else {
            return Err(CliError::bad_input("expected `preprocess MESH -o GRID`"));
        };
        Ok(BuildConfig {
            mesh,
            output,
            obj: ObjOptions {
                scale: a.scale,
                up_axis,
            },
            params,
            support_radius: h,
            fluid_side,
            cell_size_given: a.cell_size.is_some(),
            band_given: a.band.is_some(),
            max_memory,
            quiet: a.quiet,
            strict: a.strict,
        })
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    run(|| match cli.command {
        Some(Command::Probe { grid, points }) => {
            let stdout = std::io::stdout();
            let mut out = std::io::BufWriter::new(stdout.lock());
            probe(&grid, &points, &mut out).map(|_| ())
        }
        None => build_grid_file(&BuildConfig::try_from(cli.build)?),
    })
}

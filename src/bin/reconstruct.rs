//! `reconstruct`: particle frames -> water surface meshes (binary PLY), by marching cubes over
//! the SPH colour field, fitted onto the model (Eq 21).
//!
//! ```text
//! reconstruct FRAMES -o OUT [--frame N | --frames A..B | --all] [--grid GRID | --no-fit]
//!             [--cell-size S] [--iso-level L] [--fit-distance D] [--smoothing N] [--quiet]
//! ```
//! FRAMES: a frames directory, a frame file, or `-` (one frame on stdin). OUT: a PLY file or `-`
//! for one frame, a directory (`surface_NNNNNN.ply`) for several.

use clap::Parser;
use floodsph::cli::{run, CliError, Context};
use floodsph::reconstruct::run::{self as stage, FrameSelection, ReconstructConfig};
use std::path::PathBuf;
use std::process::ExitCode;

/// Reconstructs the water surface of particle frames written by `simulate`.
#[derive(Parser, Debug)]
#[command(name = "reconstruct", version)]
struct Cli {
    /// A frames directory, one frame file, or `-` for a frame on stdin.
    frames: PathBuf,
    /// Output: a PLY file (or `-` for stdout) for one frame, a directory for several.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// One frame of a directory.
    #[arg(long, value_name = "N", conflicts_with_all = ["range", "all"])]
    frame: Option<u32>,
    /// A range of frames of a directory, `A..B` inclusive.
    #[arg(long = "frames", value_name = "A..B", conflicts_with = "all")]
    range: Option<String>,
    /// Every frame of a directory (the default for a directory).
    #[arg(long)]
    all: bool,
    /// The model's nearest-face grid, for fitting the surface onto the model.
    #[arg(long, value_name = "GRID", conflicts_with = "no_fit")]
    grid: Option<PathBuf>,
    /// Do not fit the surface onto the model.
    #[arg(long)]
    no_fit: bool,
    /// Marching-cubes cell edge, m [default: half the particle spacing].
    #[arg(long, value_name = "METRES")]
    cell_size: Option<f64>,
    /// Iso-level of the colour field [default: the level that puts a block at rest at its true
    /// boundary].
    #[arg(long, value_name = "LEVEL")]
    iso_level: Option<f64>,
    /// Fitting distance d_s, m [default: the support radius h].
    #[arg(long, value_name = "METRES")]
    fit_distance: Option<f64>,
    /// Taubin smoothing iterations (0: off).
    #[arg(long, value_name = "N", default_value_t = 0)]
    smoothing: usize,
    /// No progress bar, no summary line.
    #[arg(short, long)]
    quiet: bool,
}

impl TryFrom<Cli> for ReconstructConfig {
    type Error = CliError;
    fn try_from(cli: Cli) -> Result<Self, CliError> {
        let selection = match (cli.frame, &cli.range) {
            (Some(n), _) => FrameSelection::Range { first: n, last: n },
            (None, Some(range)) => {
                let parsed = range
                    .split_once("..")
                    .and_then(|(a, b)| Some((a.trim().parse().ok()?, b.trim().parse().ok()?)));
                match parsed {
                    Some((first, last)) if first <= last => FrameSelection::Range { first, last },
                    _ => {
                        return Err(CliError::bad_input(format!(
                            "--frames: expected A..B with A <= B (frame numbers), got `{range}`"
                        )))
                    }
                }
            }
            (None, None) => FrameSelection::All,
        };
        Ok(ReconstructConfig {
            input: cli.frames,
            selection,
            output: cli.output,
            grid: cli.grid,
            fit: !cli.no_fit,
            cell_size: cli.cell_size,
            iso_level: cli.iso_level,
            fit_distance: cli.fit_distance,
            smoothing_iterations: cli.smoothing,
            quiet: cli.quiet,
        })
    }
}

fn main() -> ExitCode {
    run(|| {
        let config = ReconstructConfig::try_from(Cli::parse())?;
        stage::run(&config).file_context("reconstructing", &config.input)?;
        Ok(())
    })
}

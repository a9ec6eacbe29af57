//! `simulate`: scene file (+ the model's mesh and nearest-face grid) -> Parquet particle frames.
//!
//! ```text
//! simulate SCENE -o FRAMES_DIR [--grid GRID] [--resume] [--max-memory BYTES] [--quiet]
//! mpirun -np N simulate ...          (built with --features mpi: N ranks, one run)
//! ```

use clap::Parser;
use floodsph::cli::{run, CliError, Context};
use floodsph::memory::max_memory_option;
use floodsph::scene::Scene;
use floodsph::simulation::{self, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs the SPH simulation of a scene and writes one Parquet file per frame into a directory
/// (`pandas.read_parquet(DIR)` reads them all).
#[derive(Parser, Debug)]
#[command(name = "simulate", version)]
struct Cli {
    /// The scene file (TOML, see docs/scene.md).
    scene: PathBuf,
    /// The frames directory (created; an earlier run's frames in it are replaced).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// The model's nearest-face grid (from `preprocess`) [default: the scene's model.grid].
    #[arg(long, value_name = "GRID")]
    grid: Option<PathBuf>,
    /// Continue a killed run from its last complete frame.
    #[arg(long)]
    resume: bool,
    /// Refuse a scene whose particles would need more memory than this (e.g. 4GiB, 512MiB,
    /// 1000000), estimated from the particle count before any is made (docs/scene.md)
    /// [default: the machine's physical memory].
    #[arg(long, value_name = "BYTES")]
    max_memory: Option<String>,
    /// No progress bar, no summary line.
    #[arg(short, long)]
    quiet: bool,
}

impl TryFrom<&Cli> for RunOptions {
    type Error = CliError;
    fn try_from(cli: &Cli) -> Result<Self, CliError> {
        Ok(RunOptions {
            output: cli.output.clone(),
            grid: cli.grid.clone(),
            resume: cli.resume,
            quiet: cli.quiet,
            max_memory: max_memory_option(cli.max_memory.as_deref())
                .map_err(CliError::bad_input)?,
        })
    }
}

fn main() -> ExitCode {
    run(|| {
        let cli = Cli::parse();
        let options = RunOptions::try_from(&cli)?;
        let scene = Scene::load(&cli.scene).file_context("reading", &cli.scene)?;
        // Built with the `mpi` feature, every process started by mpirun or srun is a rank of
        // one run (one process alone is a run of one rank).
        #[cfg(feature = "mpi")]
        let comm = floodsph::distributed::mpi::Mpi::initialize()
            .ok_or_else(|| CliError::bad_input("MPI was already initialised".to_string()))?;
        #[cfg(not(feature = "mpi"))]
        let comm = floodsph::distributed::Single;
        simulation::run_on(&scene, &options, &comm).file_context("simulating", &cli.scene)?;
        Ok::<(), CliError>(())
    })
}

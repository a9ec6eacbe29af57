//! `simulate`: scene file (+ the model's mesh and nearest-face grid) -> Parquet particle frames.
//!
//! ```text
//! simulate SCENE -o FRAMES_DIR [--grid GRID] [--resume] [--quiet]
//! ```

use clap::Parser;
use floodsph::cli::{run, CliError, Context};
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
    /// No progress bar, no summary line.
    #[arg(short, long)]
    quiet: bool,
}

fn main() -> ExitCode {
    run(|| {
        let cli = Cli::parse();
        let scene = Scene::load(&cli.scene).file_context("reading", &cli.scene)?;
        let options = RunOptions {
            output: cli.output,
            grid: cli.grid,
            resume: cli.resume,
            quiet: cli.quiet,
        };
        simulation::run(&scene, &options).file_context("simulating", &cli.scene)?;
        Ok::<(), CliError>(())
    })
}

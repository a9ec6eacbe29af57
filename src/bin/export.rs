//! `export`: water surfaces (PLY) + the model (OBJ) -> COLLADA 1.4.1 (`.dae`) or glTF 2.0
//! (`.glb`).
//!
//! ```text
//! export SURFACE.ply --model MESH.obj -o FRAME.dae     (SURFACE `-`: stdin; OUT `-`: stdout)
//! export --frames SURFACE_DIR --model MESH.obj -o OUT_DIR [--format collada|gltf]
//!        [--up-axis z|y] [--model-up-axis y|z] [--model-scale F] [--date ISO-8601] [--quiet]
//! ```

use clap::Parser;
use floodsph::cli::{run, CliError, Context};
use floodsph::collada::{is_xs_date_time, ColladaOptions, UpAxis as ColladaUpAxis};
use floodsph::export::{self, ExportConfig, ExportFormat, ExportInput};
use floodsph::gltf::GltfOptions;
use floodsph::mesh::{ObjOptions, UpAxis};
use std::path::PathBuf;
use std::process::ExitCode;

/// Writes COLLADA documents (Blender, 3ds Max) or glTF binaries (engines, web viewers) holding
/// the water surface and the model.
#[derive(Parser, Debug)]
#[command(name = "export", version)]
struct Cli {
    /// One surface PLY (from `reconstruct`), or `-` for stdin.
    #[arg(conflicts_with = "frames", required_unless_present_any = ["frames", "model"])]
    surface: Option<PathBuf>,
    /// A directory of `surface_NNNNNN.ply`: one `frame_NNNNNN.dae` (or `.glb`) each, in OUT.
    #[arg(long, value_name = "DIR")]
    frames: Option<PathBuf>,
    /// The model mesh (OBJ), e.g. the city or the box tank.
    #[arg(long, value_name = "MESH")]
    model: Option<PathBuf>,
    /// The model file's up axis (as for `preprocess`).
    #[arg(long, value_name = "AXIS", default_value = "y")]
    model_up_axis: UpAxis,
    /// Metres per model file unit.
    #[arg(long, value_name = "FACTOR", default_value_t = 1.0)]
    model_scale: f64,
    /// Output: a `.dae` or `.glb` file (or `-`), or a directory with --frames.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// File format: collada (`.dae`) or gltf (binary glTF 2.0, `.glb`).
    #[arg(long, value_name = "FORMAT", default_value = "collada")]
    format: Format,
    /// COLLADA only: the up axis the document declares, z (the world's, Blender and 3ds Max)
    /// or y [default: z]. glTF is Y-up by its specification.
    #[arg(long, value_name = "AXIS")]
    up_axis: Option<ColladaUpAxis>,
    /// COLLADA only: created/modified date to record (xs:dateTime, e.g.
    /// 2026-01-01T00:00:00Z) for reproducible files [default: SOURCE_DATE_EPOCH, else now].
    /// glTF files carry no date.
    #[arg(long, value_name = "DATE")]
    date: Option<String>,
    /// No progress bar, no summary line.
    #[arg(short, long)]
    quiet: bool,
}

#[derive(clap::ValueEnum, Copy, Clone, Debug, PartialEq, Eq)]
enum Format {
    Collada,
    Gltf,
}

impl TryFrom<Cli> for ExportConfig {
    type Error = CliError;
    fn try_from(cli: Cli) -> Result<Self, CliError> {
        let format = match cli.format {
            Format::Collada => {
                let mut collada = match cli.date {
                    Some(date) if is_xs_date_time(&date) => ColladaOptions::with_timestamp(date),
                    Some(date) => {
                        return Err(CliError::bad_input(format!(
                            "--date: expected an xs:dateTime such as 2026-01-01T00:00:00Z, got `{date}`"
                        )))
                    }
                    None => ColladaOptions::from_env().context("SOURCE_DATE_EPOCH")?,
                };
                collada.up_axis = cli.up_axis.unwrap_or_default();
                ExportFormat::Collada(collada)
            }
            Format::Gltf => {
                for (flag, given) in [
                    ("--up-axis", cli.up_axis.is_some()),
                    ("--date", cli.date.is_some()),
                ] {
                    if given {
                        return Err(CliError::bad_input(format!(
                            "{flag}: only for --format collada (glTF is Y-up by its specification and carries no date)"
                        )));
                    }
                }
                ExportFormat::Gltf(GltfOptions::default())
            }
        };
        if !(cli.model_scale.is_finite() && cli.model_scale > 0.0) {
            return Err(CliError::bad_input(format!(
                "--model-scale: expected a positive factor, got {}",
                cli.model_scale
            )));
        }
        let options = ObjOptions {
            scale: cli.model_scale,
            up_axis: cli.model_up_axis,
        };
        Ok(ExportConfig {
            input: match cli.frames {
                Some(dir) => ExportInput::Sequence(dir),
                None => ExportInput::Surface(cli.surface),
            },
            model: cli.model.map(|path| (path, options)),
            output: cli.output,
            format,
            quiet: cli.quiet,
        })
    }
}

fn main() -> ExitCode {
    run(|| {
        let config = ExportConfig::try_from(Cli::parse())?;
        export::run(&config).context("exporting")?;
        Ok(())
    })
}

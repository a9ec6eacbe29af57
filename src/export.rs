//! The `export` stage: water surfaces (PLY) and the model (OBJ) into COLLADA documents for
//! Blender and 3ds Max (METHOD.md section 4, last point), or glTF 2.0 binaries (`.glb`) for
//! engines and web viewers.
//!
//! Why it exists: the writers in [`crate::collada`] and [`crate::gltf`] know the formats; this
//! module knows the stage: the model is loaded once (OBJ, rotated into the Z-up world like
//! everywhere else) and given area-weighted vertex normals, each surface is read, and each
//! document is written atomically, `frame_NNNNNN.dae` (or `.glb`) per `surface_NNNNNN.ply` for
//! a mesh-sequence import, or one file. An empty water mesh is allowed (the document then holds
//! the model alone).

use crate::atomic_file::{is_stdio, write_atomically};
use crate::cli::{Classify, ExitKind};
use crate::collada::{surface_from_model, write_collada, ColladaError, ColladaOptions};
use crate::gltf::{write_glb, GltfError, GltfOptions};
use crate::mesh::{load_model, MeshError, ObjOptions};
use crate::ply::{self, PlyError};
use crate::progress::Progress;
use crate::surface_mesh::SurfaceMesh;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A validated `export` invocation.
#[derive(Clone, Debug)]
pub struct ExportConfig {
    pub input: ExportInput,
    /// The model mesh (OBJ) and how to bring it into the world.
    pub model: Option<(PathBuf, ObjOptions)>,
    /// A `.dae` file (or `-`) for one surface; a directory for a sequence.
    pub output: PathBuf,
    pub format: ExportFormat,
    pub quiet: bool,
}

/// The file format written, with its options.
#[derive(Clone, Debug, PartialEq)]
pub enum ExportFormat {
    /// COLLADA 1.4.1 (`.dae`), the default.
    Collada(ColladaOptions),
    /// glTF 2.0 binary (`.glb`).
    Gltf(GltfOptions),
}

impl ExportFormat {
    /// The file name extension of its documents.
    pub fn extension(&self) -> &'static str {
        match self {
            ExportFormat::Collada(_) => "dae",
            ExportFormat::Gltf(_) => "glb",
        }
    }
}

/// What to export.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ExportInput {
    /// One surface PLY (`-`: standard input); `None`: the model alone.
    Surface(Option<PathBuf>),
    /// Every `surface_NNNNNN.ply` of a directory (from `reconstruct`).
    Sequence(PathBuf),
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportSummary {
    pub documents: usize,
    pub triangles: usize,
    pub bytes: u64,
    pub wall_time: Duration,
}

impl ExportSummary {
    pub fn line(&self) -> String {
        let seconds = self.wall_time.as_secs_f64();
        format!(
            "export: {} documents, {} triangles, {:.1} MB, {:.2} s wall",
            self.documents,
            self.triangles,
            self.bytes as f64 / 1e6,
            seconds
        )
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The mesh's own errors name its file.
    #[error("model")]
    Model(#[source] MeshError),
    #[error("model {}", path.display())]
    ModelNormals {
        path: PathBuf,
        #[source]
        source: ColladaError,
    },
    #[error(transparent)]
    Ply(#[from] PlyError),
    #[error("{}", path.display())]
    Collada {
        path: PathBuf,
        #[source]
        source: ColladaError,
    },
    #[error("{}", path.display())]
    Gltf {
        path: PathBuf,
        #[source]
        source: GltfError,
    },
    #[error("{}: no surface_NNNNNN.ply files (made by `reconstruct ... -o DIR`)", path.display())]
    EmptySequence { path: PathBuf },
    #[error("{}: a sequence needs a directory as output", path.display())]
    OutputNotDirectory { path: PathBuf },
    #[error("{}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl Classify for ExportError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            ExportError::Model(source) => source.exit_kind(),
            ExportError::ModelNormals { source, .. } | ExportError::Collada { source, .. } => {
                source.exit_kind()
            }
            ExportError::Gltf { source, .. } => source.exit_kind(),
            ExportError::Ply(e) => e.exit_kind(),
            ExportError::Io { source, .. } => source.exit_kind(),
            ExportError::EmptySequence { .. } | ExportError::OutputNotDirectory { .. } => {
                ExitKind::BadInput
            }
        }
    }
}

/// The frame number of a `surface_NNNNNN.ply` name.
fn surface_frame(name: &str) -> Option<u32> {
    let digits = name.strip_prefix("surface_")?.strip_suffix(".ply")?;
    (digits.len() >= 6 && digits.bytes().all(|b| b.is_ascii_digit()))
        .then(|| digits.parse().ok())
        .flatten()
}

/// The document name for frame `frame` of a sequence, with the format's `extension`.
pub fn document_file_name(frame: u32, extension: &str) -> String {
    format!("frame_{frame:06}.{extension}")
}

/// Runs the export.
pub fn run(config: &ExportConfig) -> Result<ExportSummary, ExportError> {
    let started = std::time::Instant::now();
    let model = match &config.model {
        Some((path, options)) => {
            let (loaded, _) = load_model(path, options).map_err(ExportError::Model)?;
            let mesh = surface_from_model(&loaded.mesh.vertices, &loaded.mesh.triangles).map_err(
                |source| ExportError::ModelNormals {
                    path: path.clone(),
                    source,
                },
            )?;
            Some(mesh)
        }
        None => None,
    };
    let jobs: Vec<(Option<PathBuf>, PathBuf)> = match &config.input {
        ExportInput::Surface(surface) => vec![(surface.clone(), config.output.clone())],
        ExportInput::Sequence(dir) => sequence(dir, &config.output, config.format.extension())?,
    };
    // A sequence is checked whole before anything is written (a malformed surface fails the
    // run cleanly), then read again one surface at a time as it is written, so memory holds one
    // mesh whatever the sequence's length. A single surface (perhaps stdin) is read once.
    let mut single: Option<Option<SurfaceMesh>> = None;
    match &config.input {
        ExportInput::Surface(surface) => {
            single = Some(surface.as_deref().map(ply::read_ply).transpose()?);
        }
        ExportInput::Sequence(_) => {
            for path in jobs.iter().filter_map(|(input, _)| input.as_deref()) {
                ply::read_ply(path)?;
            }
        }
    }
    if let ExportInput::Sequence(_) = config.input {
        std::fs::create_dir_all(&config.output).map_err(|source| ExportError::Io {
            path: config.output.clone(),
            source,
        })?;
    }
    let progress = Progress::new(jobs.len() as u64, "documents", config.quiet);
    let mut summary = ExportSummary::default();
    for (input, target) in &jobs {
        let water = match single.take() {
            Some(water) => water,
            None => input.as_deref().map(ply::read_ply).transpose()?,
        };
        match &config.format {
            ExportFormat::Collada(options) => write_atomically(target, |file| {
                write_collada(file, water.as_ref(), model.as_ref(), options)
            })
            .map_err(|source| ExportError::Collada {
                path: target.clone(),
                source,
            })?,
            ExportFormat::Gltf(options) => write_atomically(target, |file| {
                write_glb(file, water.as_ref(), model.as_ref(), options)
            })
            .map_err(|source| ExportError::Gltf {
                path: target.clone(),
                source,
            })?,
        }
        summary.documents += 1;
        summary.triangles += water.as_ref().map_or(0, |w| w.triangles.len());
        if !is_stdio(target) {
            summary.bytes += std::fs::metadata(target).map_or(0, |m| m.len());
        }
        progress.inc(1);
    }
    summary.wall_time = started.elapsed();
    progress.finish(summary.line());
    Ok(summary)
}

/// The (surface, document) pairs of a sequence directory, in frame order.
fn sequence(
    dir: &Path,
    output: &Path,
    extension: &str,
) -> Result<Vec<(Option<PathBuf>, PathBuf)>, ExportError> {
    if is_stdio(output) || output.is_file() {
        return Err(ExportError::OutputNotDirectory {
            path: output.to_path_buf(),
        });
    }
    let entries = std::fs::read_dir(dir).map_err(|source| ExportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut frames = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| ExportError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        if let Some(frame) = entry.file_name().to_str().and_then(surface_frame) {
            frames.push((frame, entry.path()));
        }
    }
    if frames.is_empty() {
        return Err(ExportError::EmptySequence {
            path: dir.to_path_buf(),
        });
    }
    frames.sort();
    Ok(frames
        .into_iter()
        .map(|(frame, path)| {
            (
                Some(path),
                output.join(document_file_name(frame, extension)),
            )
        })
        .collect())
}

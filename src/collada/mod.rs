//! COLLADA 1.4.1 export of the water surface and the scene model (METHOD.md §4, last point:
//! "the water surface and the model geometry are exported to COLLADA for 3ds Max or Blender").
//!
//! What it does: [`write_collada`] streams one `.dae` document holding up to two meshes (the
//! water, the model), each as indexed shared vertices with per-vertex normals, a material
//! (translucent blue water, grey model), a visual scene instantiating both and the `<scene>`.
//! Numbers go straight from the input slices into text pieces of 4096 rows, formatted in
//! parallel (rayon) and written in order (no copy of a mesh: memory stays flat whatever its
//! size, and the bytes do not depend on the thread count), floats shortest-round-trip by `zmij`:
//! reading a file back gives the very same f32 values, and the same inputs give the same bytes.
//! [`surface_from_model`] turns the model's f64 triangle mesh into a [`SurfaceMesh`] with
//! area-weighted vertex normals.
//!
//! Format choices (docs/collada.md explains them for users):
//! - the normal shares the position's index (`VERTEX` and `NORMAL` inputs both at `offset="0"`
//!   of `<triangles>`), which every reader we test loads (assimp, pycollada, Blender 3.4);
//! - world Z up is kept as `Z_UP`, or rotated to `Y_UP` by `(x, y, z) -> (x, z, -y)` (a proper
//!   rotation, so the winding and the outward normals stay right);
//! - transparency follows COLLADA 1.4.1 `opaque="A_ONE"`: opacity = alpha of `<transparent>` ×
//!   `<transparency>`; we write alpha 1 and `<transparency>` = the opacity;
//! - ids are fixed (`water-…`, `model-…`), so they are unique and start with a letter whatever
//!   the user names the objects; names must be XML NCNames (COLLADA 1.4.1 types `name` so).
//!
//! What it does not do: textures, animation, several frames per file, polygons other than
//! triangles, reading COLLADA.

mod model;
mod timestamp;
mod writer;

pub use model::surface_from_model;
pub use timestamp::{format_unix_seconds, is_xs_date_time, timestamp_from_source_date_epoch};

use crate::cli::{Classify, ExitKind};
use crate::surface_mesh::SurfaceMesh;
use std::fmt;
use std::io::{self, Write};
use std::str::FromStr;

/// Which axis the written file declares as up (`<asset><up_axis>`).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub enum UpAxis {
    /// `Y_UP`: the world's Z-up coordinates are rotated, `(x, y, z) -> (x, z, -y)`.
    YUp,
    /// `Z_UP`: the world's coordinates as they are (Blender's and 3ds Max's convention).
    #[default]
    ZUp,
}

impl UpAxis {
    /// The `<up_axis>` text.
    pub fn as_collada(self) -> &'static str {
        match self {
            UpAxis::YUp => "Y_UP",
            UpAxis::ZUp => "Z_UP",
        }
    }

    /// A world (Z-up) point or vector in the file's frame.
    #[inline]
    pub fn from_world(self, [x, y, z]: [f32; 3]) -> [f32; 3] {
        match self {
            UpAxis::YUp => [x, z, -y],
            UpAxis::ZUp => [x, y, z],
        }
    }
}

impl fmt::Display for UpAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_collada())
    }
}

impl FromStr for UpAxis {
    type Err = ColladaError;
    /// Accepts `y`, `z` (any case) and the COLLADA spellings `Y_UP`, `Z_UP`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text.to_ascii_lowercase().as_str() {
            "y" | "y_up" => Ok(UpAxis::YUp),
            "z" | "z_up" => Ok(UpAxis::ZUp),
            _ => Err(ColladaError::InvalidUpAxis(text.to_string())),
        }
    }
}

/// How one mesh is shaded: a diffuse colour and an opacity (1 = opaque).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Look {
    /// Linear RGB, each in [0, 1].
    pub diffuse: [f32; 3],
    /// In [0, 1]; below 1 the effect carries `<transparent>`/`<transparency>`.
    pub opacity: f32,
}

impl Look {
    /// Translucent blue.
    pub const WATER: Look = Look {
        diffuse: [0.1, 0.35, 0.75],
        opacity: 0.6,
    };
    /// Opaque light grey.
    pub const MODEL: Look = Look {
        diffuse: [0.6, 0.6, 0.6],
        opacity: 1.0,
    };
}

/// Everything about the document that is not geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct ColladaOptions {
    pub up_axis: UpAxis,
    /// `<created>`, an xs:dateTime (`2026-01-31T12:00:00Z`); pin it for reproducible files.
    pub created: String,
    /// `<modified>`, an xs:dateTime.
    pub modified: String,
    /// Name of the water's node and geometry (an XML NCName, e.g. `water_0042`).
    pub water_name: String,
    /// Name of the model's node and geometry (an XML NCName).
    pub model_name: String,
    pub water_look: Look,
    pub model_look: Look,
}

impl ColladaOptions {
    /// Defaults with both dates set to `timestamp` (an xs:dateTime).
    pub fn with_timestamp(timestamp: impl Into<String>) -> Self {
        let timestamp = timestamp.into();
        ColladaOptions {
            up_axis: UpAxis::default(),
            created: timestamp.clone(),
            modified: timestamp,
            water_name: "water".to_string(),
            model_name: "model".to_string(),
            water_look: Look::WATER,
            model_look: Look::MODEL,
        }
    }

    /// Defaults dated from `SOURCE_DATE_EPOCH` if it is set (reproducible builds), else now.
    pub fn from_env() -> Result<Self, ColladaError> {
        let epoch = std::env::var("SOURCE_DATE_EPOCH").ok();
        let timestamp =
            timestamp_from_source_date_epoch(epoch.as_deref(), std::time::SystemTime::now())?;
        Ok(Self::with_timestamp(timestamp))
    }
}

/// Which of the two meshes an error is about.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum MeshRole {
    Water,
    Model,
}

impl MeshRole {
    /// The prefix of every id of this mesh's elements.
    pub(crate) fn id(self) -> &'static str {
        match self {
            MeshRole::Water => "water",
            MeshRole::Model => "model",
        }
    }
}

impl fmt::Display for MeshRole {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MeshRole::Water => "water mesh",
            MeshRole::Model => "model mesh",
        })
    }
}

/// Why a COLLADA document could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ColladaError {
    #[error("{mesh}: triangle {triangle} refers to vertex {index}, but the mesh has {vertex_count} vertices")]
    IndexOutOfRange {
        mesh: MeshRole,
        triangle: usize,
        index: u32,
        vertex_count: usize,
    },
    #[error("{mesh}: vertex {vertex} has a non-finite {what} (NaN or infinite); expected finite coordinates")]
    NonFinite {
        mesh: MeshRole,
        vertex: usize,
        what: &'static str,
    },
    #[error(
        "{mesh}: vertex {vertex} coordinate {value} does not fit in f32 (|x| ≤ 3.4e38 expected)"
    )]
    OutOfF32Range {
        mesh: MeshRole,
        vertex: usize,
        value: f64,
    },
    #[error("{mesh}: {normals} normals for {positions} positions; expected one normal per vertex")]
    NormalCount {
        mesh: MeshRole,
        normals: usize,
        positions: usize,
    },
    #[error("{mesh}: {vertex_count} vertices; at most {} can be indexed by u32", u32::MAX as u64 + 1)]
    TooManyVertices { mesh: MeshRole, vertex_count: usize },
    #[error("{field} `{value}` is not an XML name; expected an ASCII letter or `_` first, then letters, digits, `_`, `-` or `.`")]
    InvalidName { field: &'static str, value: String },
    #[error("{field} `{value}` is not an xs:dateTime; expected e.g. `2026-01-31T12:00:00Z`")]
    InvalidTimestamp { field: &'static str, value: String },
    #[error("SOURCE_DATE_EPOCH `{0}` is not a non-negative whole number of seconds")]
    SourceDateEpoch(String),
    #[error("{field} {value} is outside [0, 1]")]
    InvalidLook { field: &'static str, value: f32 },
    #[error("up axis `{0}` is not one of y, z")]
    InvalidUpAxis(String),
    #[error("nothing to export: the water mesh and the model are both missing or empty")]
    NothingToExport,
    #[error("writing the COLLADA document")]
    Io(#[source] io::Error),
}

impl Classify for ColladaError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            ColladaError::Io(_) => ExitKind::Runtime,
            _ => ExitKind::BadInput,
        }
    }
}

impl From<io::Error> for ColladaError {
    fn from(error: io::Error) -> Self {
        ColladaError::Io(error)
    }
}

/// Writes one COLLADA 1.4.1 document with the water surface and/or the model to `out`.
///
/// A missing or empty mesh is left out (no empty `library_*`, no node); both missing is
/// [`ColladaError::NothingToExport`]. Every input is checked before the first byte is written,
/// so a bad input never produces partial output. `out` needs no buffer of its own: the writer
/// hands it pieces of ~120 KB (an `AtomicFile` or a plain `File` are both fine).
pub fn write_collada<W: Write>(
    out: W,
    water: Option<&SurfaceMesh>,
    model: Option<&SurfaceMesh>,
    options: &ColladaOptions,
) -> Result<(), ColladaError> {
    validate_options(options)?;
    let water = water.filter(|mesh| !mesh.is_empty());
    let model = model.filter(|mesh| !mesh.is_empty());
    let mut meshes = Vec::with_capacity(2);
    if let Some(mesh) = water {
        validate_mesh(MeshRole::Water, mesh)?;
        meshes.push(writer::Object {
            role: MeshRole::Water,
            name: &options.water_name,
            mesh,
            look: options.water_look,
        });
    }
    if let Some(mesh) = model {
        validate_mesh(MeshRole::Model, mesh)?;
        meshes.push(writer::Object {
            role: MeshRole::Model,
            name: &options.model_name,
            mesh,
            look: options.model_look,
        });
    }
    if meshes.is_empty() {
        return Err(ColladaError::NothingToExport);
    }
    writer::write_document(out, &meshes, options)?;
    Ok(())
}

fn validate_options(options: &ColladaOptions) -> Result<(), ColladaError> {
    for (field, value) in [
        ("created date", &options.created),
        ("modified date", &options.modified),
    ] {
        if !is_xs_date_time(value) {
            return Err(ColladaError::InvalidTimestamp {
                field,
                value: value.clone(),
            });
        }
    }
    for (field, value) in [
        ("water name", &options.water_name),
        ("model name", &options.model_name),
    ] {
        if !is_ncname(value) {
            return Err(ColladaError::InvalidName {
                field,
                value: value.clone(),
            });
        }
    }
    for (colour_field, opacity_field, look) in [
        (
            "water colour component",
            "water opacity",
            &options.water_look,
        ),
        (
            "model colour component",
            "model opacity",
            &options.model_look,
        ),
    ] {
        let in_unit = |v: f32| (0.0..=1.0).contains(&v);
        if let Some(&value) = look.diffuse.iter().find(|&&v| !in_unit(v)) {
            return Err(ColladaError::InvalidLook {
                field: colour_field,
                value,
            });
        }
        if !in_unit(look.opacity) {
            return Err(ColladaError::InvalidLook {
                field: opacity_field,
                value: look.opacity,
            });
        }
    }
    Ok(())
}

/// Checks what a reader would choke on: indices in range, finite values, one normal per vertex.
pub(crate) fn validate_mesh(role: MeshRole, mesh: &SurfaceMesh) -> Result<(), ColladaError> {
    let vertex_count = mesh.positions.len();
    if vertex_count as u64 > u32::MAX as u64 + 1 {
        return Err(ColladaError::TooManyVertices {
            mesh: role,
            vertex_count,
        });
    }
    if mesh.normals.len() != vertex_count {
        return Err(ColladaError::NormalCount {
            mesh: role,
            normals: mesh.normals.len(),
            positions: vertex_count,
        });
    }
    for (what, values) in [("position", &mesh.positions), ("normal", &mesh.normals)] {
        if let Some(vertex) = values.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
            return Err(ColladaError::NonFinite {
                mesh: role,
                vertex,
                what,
            });
        }
    }
    for (triangle, corners) in mesh.triangles.iter().enumerate() {
        if let Some(&index) = corners.iter().find(|&&i| i as usize >= vertex_count) {
            return Err(ColladaError::IndexOutOfRange {
                mesh: role,
                triangle,
                index,
                vertex_count,
            });
        }
    }
    Ok(())
}

/// An XML NCName restricted to ASCII (what COLLADA 1.4.1 requires of `name`; ids and `sid`s we
/// write are fixed ASCII anyway).
fn is_ncname(text: &str) -> bool {
    let mut chars = text.chars();
    match chars.next() {
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {}
        _ => return false,
    }
    chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

#[cfg(test)]
mod tests;

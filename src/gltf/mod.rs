//! glTF 2.0 export of the water surface and the scene model, as binary `.glb` (the format of
//! today's engines and web viewers, beside the paper's COLLADA of [`crate::collada`]).
//!
//! What it does: [`write_glb`] streams one GLB file (glTF 2.0 specification, section 4.4): the
//! 12-byte header, a JSON chunk (the document, [`document`], serialised through serde) and a
//! binary chunk holding, per mesh, the positions (f32 VEC3), the normals (f32 VEC3) and the
//! triangle indices (u32), tightly packed and 4-byte aligned. Up to two meshes, each a node of
//! the one scene: the water (a translucent material, `alphaMode` `BLEND`, double-sided) and the
//! model (opaque). The binary chunk is written in pieces straight from the input slices (no
//! copy of a mesh), so memory stays flat whatever the mesh size; the bytes depend only on the
//! inputs.
//!
//! Format choices (docs/gltf.md explains them for users):
//! - glTF is Y-up and in metres (specification 3.4): the world's Z-up point `(x, y, z)` is
//!   written `(x, z, −y)`, a proper rotation, so windings and outward normals stay right;
//! - `min`/`max` of every POSITION accessor are those of the f32 values written (the
//!   specification requires them, and the Khronos validator checks them exactly);
//! - materials are core PBR (`baseColorFactor` = the COLLADA look's colour and opacity,
//!   metallic 0, roughness 0.1 for water and 0.8 for the model): no extension is needed;
//! - an empty water mesh is left out (glTF forbids accessors of zero elements).
//!
//! What it does not do: textures, animation, several frames per file, Draco compression.

mod document;

use crate::cli::{Classify, ExitKind};
use crate::collada::{validate_mesh, ColladaError, Look, MeshRole, UpAxis};
use crate::surface_mesh::SurfaceMesh;
use std::io::{self, Write};

/// The GLB header's magic `glTF`, the JSON chunk's `JSON` and the binary chunk's `BIN\0`,
/// little-endian u32s.
const MAGIC: u32 = 0x4654_6C67;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
/// Values (vertices or triangles, 12 bytes each) converted per write of the binary chunk: ~48 KB
/// pieces.
const PIECE: usize = 4096;

/// Why a GLB file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// A mesh a reader would choke on (the checks of the COLLADA writer).
    #[error(transparent)]
    Mesh(ColladaError),
    #[error("nothing to export: the water mesh and the model are both missing or empty")]
    NothingToExport,
    #[error("{bytes} bytes of geometry; a GLB file holds at most 4 GiB (u32 lengths)")]
    TooLarge { bytes: u64 },
    #[error("writing the glTF file")]
    Io(#[source] io::Error),
}

impl Classify for GltfError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            GltfError::Io(_) => ExitKind::Runtime,
            _ => ExitKind::BadInput,
        }
    }
}

impl From<io::Error> for GltfError {
    fn from(error: io::Error) -> Self {
        GltfError::Io(error)
    }
}

/// What the file holds besides geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfOptions {
    /// Names of the water's and the model's node and mesh.
    pub water_name: String,
    pub model_name: String,
    pub water_look: Look,
    pub model_look: Look,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions {
            water_name: "water".to_string(),
            model_name: "model".to_string(),
            water_look: Look::WATER,
            model_look: Look::MODEL,
        }
    }
}

/// One mesh of the file, with where its arrays sit in the binary chunk.
pub(crate) struct Part<'a> {
    pub role: MeshRole,
    pub name: &'a str,
    pub look: Look,
    pub mesh: &'a SurfaceMesh,
    /// Offset of its positions in the binary chunk; normals and indices follow.
    pub offset: u64,
    /// `min`, `max` of the written positions.
    pub bounds: ([f32; 3], [f32; 3]),
}

impl Part<'_> {
    /// Bytes of each array: positions, normals, indices.
    pub fn lengths(&self) -> [u64; 3] {
        let vertices = self.mesh.positions.len() as u64 * 12;
        [vertices, vertices, self.mesh.triangles.len() as u64 * 12]
    }
}

/// A world point or normal in the file's Y-up frame.
#[inline]
fn to_file(point: [f32; 3]) -> [f32; 3] {
    UpAxis::YUp.from_world(point)
}

/// Writes one GLB file with the water surface and/or the model to `out`.
///
/// A missing or empty mesh is left out; both missing is [`GltfError::NothingToExport`]. Every
/// input is checked before the first byte is written, so a bad input never produces partial
/// output.
pub fn write_glb<W: Write>(
    mut out: W,
    water: Option<&SurfaceMesh>,
    model: Option<&SurfaceMesh>,
    options: &GltfOptions,
) -> Result<(), GltfError> {
    let mut parts = Vec::with_capacity(2);
    let mut offset = 0u64;
    for (role, mesh, name, look) in [
        (
            MeshRole::Water,
            water,
            &options.water_name,
            options.water_look,
        ),
        (
            MeshRole::Model,
            model,
            &options.model_name,
            options.model_look,
        ),
    ] {
        let Some(mesh) = mesh.filter(|mesh| !mesh.is_empty()) else {
            continue;
        };
        validate_mesh(role, mesh).map_err(GltfError::Mesh)?;
        let part = Part {
            role,
            name,
            look,
            mesh,
            offset,
            bounds: bounds(&mesh.positions),
        };
        offset += part.lengths().iter().sum::<u64>();
        parts.push(part);
    }
    if parts.is_empty() {
        return Err(GltfError::NothingToExport);
    }
    let binary_length = offset;
    let mut json = serde_json::to_vec(&document::Document::new(&parts, binary_length))
        .expect("the document serialises (plain numbers and strings)");
    // Chunks are 4-byte aligned: JSON padded with spaces, the binary chunk is already aligned
    // (every array is a multiple of 4 bytes).
    json.resize(json.len().next_multiple_of(4), b' ');
    let total = 12 + 8 + json.len() as u64 + 8 + binary_length;
    if total > u32::MAX as u64 {
        return Err(GltfError::TooLarge { bytes: total });
    }
    let mut header = Vec::with_capacity(20);
    for word in [MAGIC, 2, total as u32, json.len() as u32, CHUNK_JSON] {
        header.extend_from_slice(&word.to_le_bytes());
    }
    out.write_all(&header)?;
    out.write_all(&json)?;
    out.write_all(&(binary_length as u32).to_le_bytes())?;
    out.write_all(&CHUNK_BIN.to_le_bytes())?;
    let mut piece = Vec::with_capacity(PIECE * 12);
    for part in &parts {
        for values in [&part.mesh.positions, &part.mesh.normals] {
            for chunk in values.chunks(PIECE) {
                piece.clear();
                for &value in chunk {
                    for c in to_file(value) {
                        piece.extend_from_slice(&c.to_le_bytes());
                    }
                }
                out.write_all(&piece)?;
            }
        }
        for chunk in part.mesh.triangles.chunks(PIECE) {
            piece.clear();
            for corners in chunk {
                for i in corners {
                    piece.extend_from_slice(&i.to_le_bytes());
                }
            }
            out.write_all(&piece)?;
        }
    }
    out.flush()?;
    Ok(())
}

/// Component-wise `min`, `max` of the positions in the file's frame.
fn bounds(positions: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut low = [f32::INFINITY; 3];
    let mut high = [f32::NEG_INFINITY; 3];
    for &p in positions {
        let p = to_file(p);
        for k in 0..3 {
            low[k] = low[k].min(p[k]);
            high[k] = high[k].max(p[k]);
        }
    }
    (low, high)
}

#[cfg(test)]
mod tests;

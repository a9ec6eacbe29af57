//! One way in for every mesh file: [`load_mesh`] picks the reader by the file's extension and
//! every reader ends in [`LoadedMesh`], with the same cleanup and the same per-face bookkeeping.
//!
//! Why it exists: the grid, the simulation's setup and the export must see the same triangles
//! (welded, degenerate faces dropped, in the file's order, see [`TriMesh::from_triangles`])
//! whatever format the city came in, and the mesh report must be able to say where a defective
//! face was stated in the file and which object (building) it belongs to.
//!
//! Formats (case-insensitive extensions): `.obj` (Wavefront, [`super::obj`]), `.stl` (binary or
//! ASCII, [`super::stl`]), `.gltf` / `.glb` (glTF 2.0, [`super::gltf`]). The same
//! [`ObjOptions`] (scale, up axis) apply to all of them; glTF is Y-up metres by its
//! specification, which is the options' default. Not here: materials, textures, normals, colours,
//! animation: only the geometry matters downstream.

use super::{MeshError, ObjOptions, TriMesh, UpAxis};
use crate::geometry::{FaceId, Vec3};
use std::collections::HashMap;
use std::fmt;
use std::path::Path;

/// The extensions [`load_mesh`] reads, as its error message lists them.
pub const SUPPORTED_EXTENSIONS: &str = ".obj, .stl, .gltf or .glb";

/// The mesh file formats.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Obj,
    Stl,
    /// glTF 2.0, JSON with external or data-URI buffers.
    Gltf,
    /// glTF 2.0 binary container.
    Glb,
}

impl MeshFormat {
    /// The format of `path` by its extension (case-insensitive).
    pub fn of(path: &Path) -> Result<MeshFormat, MeshError> {
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("obj") => Ok(MeshFormat::Obj),
            Some("stl") => Ok(MeshFormat::Stl),
            Some("gltf") => Ok(MeshFormat::Gltf),
            Some("glb") => Ok(MeshFormat::Glb),
            _ => Err(MeshError::UnsupportedFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// How many dropped degenerate faces [`LoadedMesh::degenerate_sources`] keeps.
pub const DEGENERATE_EXAMPLES: usize = 5;

/// What the per-face source positions of a [`LoadedMesh`] count.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub enum SourceUnit {
    /// 1-based line of the statement that made the face: the `f` (or `l`) statement of an OBJ
    /// file, the `facet` line of an ASCII STL file. 0 if unknown.
    Line,
    /// 0-based number of the triangle in the file's own order, before cleanup: the facet of a
    /// binary STL file, the triangle of a glTF file counted over the default scene's primitives
    /// in node order.
    #[default]
    Triangle,
}

/// Where a face was stated in its file, for messages: `line 12` or `triangle 7 of the file`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct FaceSource {
    pub unit: SourceUnit,
    pub value: u32,
}

impl fmt::Display for FaceSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.unit, self.value) {
            (SourceUnit::Line, 0) => f.write_str("line unknown"),
            (SourceUnit::Line, line) => write!(f, "line {line}"),
            (SourceUnit::Triangle, t) => write!(f, "triangle {t} of the file"),
        }
    }
}

/// A loaded mesh, what loading dropped, and per face its object and where it came from.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    pub mesh: TriMesh,
    /// Zero-area faces skipped.
    pub degenerate_skipped: usize,
    /// Vertices merged into another at the same position.
    pub vertices_welded: usize,
    /// Triangles before cleanup (after triangulation).
    pub triangles_read: usize,
    /// Object names, in order of first appearance (never empty for a loaded mesh): OBJ `o`/`g`
    /// names, glTF node or mesh names, the STL solid name; the file stem where the file names
    /// none.
    pub objects: Vec<String>,
    /// Per face of `mesh.triangles`: its index in `objects`.
    pub face_object: Vec<u32>,
    /// Per face of `mesh.triangles`: where the file stated it, in `source_unit`s.
    pub face_source: Vec<u32>,
    /// Where the file stated the first few faces dropped as degenerate (at most
    /// [`DEGENERATE_EXAMPLES`]).
    pub degenerate_sources: Vec<u32>,
    pub source_unit: SourceUnit,
}

impl LoadedMesh {
    /// A mesh built in memory as one object named `name`; each face's source is its own index.
    pub fn from_mesh(mesh: TriMesh, name: &str) -> LoadedMesh {
        let faces = mesh.face_count();
        LoadedMesh {
            mesh,
            degenerate_skipped: 0,
            vertices_welded: 0,
            triangles_read: faces,
            objects: vec![name.to_string()],
            face_object: vec![0; faces],
            face_source: (0..faces as u32).collect(),
            degenerate_sources: Vec::new(),
            source_unit: SourceUnit::Triangle,
        }
    }

    /// Where `face` was stated in the file.
    pub fn source_of(&self, face: FaceId) -> FaceSource {
        FaceSource {
            unit: self.source_unit,
            value: self.face_source.get(face.0 as usize).copied().unwrap_or(0),
        }
    }

    /// The name of the object `face` belongs to.
    pub fn object_of(&self, face: FaceId) -> &str {
        self.face_object
            .get(face.0 as usize)
            .and_then(|&o| self.objects.get(o as usize))
            .map_or("", String::as_str)
    }
}

/// Reads a mesh file of any supported format, chosen by its extension (see the module doc).
pub fn load_mesh(path: impl AsRef<Path>, options: &ObjOptions) -> Result<LoadedMesh, MeshError> {
    let path = path.as_ref();
    match MeshFormat::of(path)? {
        MeshFormat::Obj => super::obj::load_obj(path, options),
        MeshFormat::Stl => super::stl::load_stl(path, options),
        MeshFormat::Gltf | MeshFormat::Glb => super::gltf::load_gltf(path, options),
    }
}

/// A model as every stage uses it: [`load_mesh`], then the windings repaired
/// ([`super::topology`]: consistent within each shell, outward) so that the grid's sign, the
/// walls and the export do not depend on how an exporter wound the faces. A consistently wound
/// mesh comes back unchanged (same triangles, same hash). Returns the analysis too (the report
/// and the winding number's closure).
pub fn load_model(
    path: impl AsRef<Path>,
    options: &ObjOptions,
) -> Result<(LoadedMesh, super::report::MeshAnalysis), MeshError> {
    let mut loaded = load_mesh(path, options)?;
    let analysis = super::report::analyse(&loaded);
    if analysis.topology.flipped.iter().any(|&f| f) {
        loaded.mesh = analysis.topology.repaired(&loaded.mesh);
    }
    Ok((loaded, analysis))
}

/// Triangles as a reader collected them, in world coordinates, before cleanup.
#[derive(Default)]
pub(crate) struct RawMesh {
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle: object index.
    pub face_object: Vec<u32>,
    /// Per triangle: source position.
    pub face_source: Vec<u32>,
    pub objects: Vec<String>,
    object_index: HashMap<String, u32>,
}

impl RawMesh {
    /// The index of object `name`, added if new.
    pub fn object(&mut self, name: &str) -> u32 {
        if let Some(&i) = self.object_index.get(name) {
            return i;
        }
        let i = self.objects.len() as u32;
        self.objects.push(name.to_string());
        self.object_index.insert(name.to_string(), i);
        i
    }
}

/// Scale, then rotate a file's point into the Z-up world (the rotation of [`UpAxis::Y`] is
/// proper, so windings and outward normals are kept).
pub(crate) fn to_world(p: Vec3, options: &ObjOptions) -> Vec3 {
    let v = p * options.scale;
    match options.up_axis {
        UpAxis::Z => v,
        UpAxis::Y => Vec3::new(v.x, -v.z, v.y),
    }
}

/// Refuses a scale that is not a positive finite number.
pub(crate) fn check_scale(path: &Path, options: &ObjOptions) -> Result<(), MeshError> {
    if options.scale.is_finite() && options.scale > 0.0 {
        Ok(())
    } else {
        Err(MeshError::Invalid {
            path: path.to_path_buf(),
            what: format!("scale {} is not a positive finite number", options.scale),
        })
    }
}

/// The file stem, the object name of a file that names none.
pub(crate) fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "mesh".to_string())
}

/// Welds, drops degenerate faces (carrying each kept face's object and source along) and
/// refuses an empty result. Vertices must be finite (each reader says where one is not).
pub(crate) fn finish(path: &Path, raw: RawMesh, unit: SourceUnit) -> Result<LoadedMesh, MeshError> {
    let triangles_read = raw.triangles.len();
    let (mesh, stats, kept) =
        TriMesh::from_triangles_kept(&raw.vertices, &raw.triangles).map_err(|e| {
            MeshError::Invalid {
                path: path.to_path_buf(),
                what: e.to_string(),
            }
        })?;
    if mesh.is_empty() {
        return Err(MeshError::Empty {
            path: path.to_path_buf(),
        });
    }
    let pick = |per_face: &[u32]| -> Vec<u32> {
        kept.iter()
            .map(|&t| per_face.get(t as usize).copied().unwrap_or(0))
            .collect()
    };
    let mut degenerate_sources = Vec::new();
    let mut next_kept = kept.iter().peekable();
    for t in 0..triangles_read {
        if next_kept.peek() == Some(&&(t as u32)) {
            next_kept.next();
        } else if degenerate_sources.len() < DEGENERATE_EXAMPLES {
            degenerate_sources.push(raw.face_source.get(t).copied().unwrap_or(0));
        } else {
            break;
        }
    }
    let mut objects = raw.objects;
    if objects.is_empty() {
        objects.push(file_stem(path));
    }
    Ok(LoadedMesh {
        face_object: pick(&raw.face_object),
        face_source: pick(&raw.face_source),
        degenerate_sources,
        mesh,
        degenerate_skipped: stats.degenerate_skipped,
        vertices_welded: stats.vertices_welded,
        triangles_read,
        objects,
        source_unit: unit,
    })
}

//! The scene model as the library sees it: a triangle mesh in world coordinates (metres, Z up).
//!
//! Why it exists: every stage that touches the obstacle (the nearest-face grid of METHOD.md 3,
//! the surface fitting of 4, the export) works on the same triangulated, welded, transformed
//! triangles, in the same order, so that a [`FaceId`] means the same face everywhere and the
//! [`TriMesh::hash`] of the triangles identifies the mesh an artifact was built from.
//!
//! [`TriMesh::from_triangles`] is the one way in: it welds vertices at bit-identical positions
//! (OBJ exporters duplicate a position per normal or texture coordinate; the pseudonormals of the
//! grid need the shared edges), drops zero-area faces and rejects non-finite coordinates.
//!
//! Reading files: [`load_mesh`] dispatches by extension to [`obj`], [`stl`] and [`gltf`]; every
//! reader returns a [`LoadedMesh`] carrying, per face, its object and where the file stated it.
//! Loading never changes windings nor fills holes: [`topology`] measures and repairs windings,
//! [`report`] counts every defect, [`closure`] and [`winding`] decide inside and outside
//! (docs/meshes.md). Not here: holes filled, self-intersections resolved, vertices merged
//! within a tolerance.

pub mod closure;
pub mod generate;
pub mod gltf;
pub mod intersect;
pub mod load;
pub mod obj;
pub mod report;
pub mod stl;
pub mod topology;
pub mod winding;

pub use load::{
    load_mesh, load_model, FaceSource, LoadedMesh, MeshFormat, SourceUnit, SUPPORTED_EXTENSIONS,
};
pub use obj::{load_obj, ObjOptions, UpAxis};

/// The options of every format ([`ObjOptions`] by its historical name).
pub type MeshOptions = ObjOptions;

use crate::cli::{Classify, ExitKind};
use crate::geometry::{Aabb, FaceId, Vec3};
use std::collections::HashMap;
use std::path::PathBuf;

/// A triangle mesh: vertices in metres (world, Z up) and counter-clockwise triangles (seen from
/// the side the normals point to). Meshes read from files are built by
/// [`TriMesh::from_triangles`], so their vertices are welded, every vertex is used, and no
/// triangle has zero area; the test-shape generators of `collision::shapes` append unwelded
/// faces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why a mesh could not be read or built.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{}: cannot read", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a text OBJ file (invalid UTF-8 near byte {offset})", path.display())]
    NotText { path: PathBuf, offset: usize },
    #[error("{}: line {line}: {what}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        what: String,
    },
    #[error("{}: {what}", path.display())]
    Invalid { path: PathBuf, what: String },
    #[error("{}: no triangles (expected a mesh with at least one face of non-zero area)", path.display())]
    Empty { path: PathBuf },
    /// A binary or structured file (STL, glTF): `at` names the byte offset, the facet, the
    /// accessor or the primitive.
    #[error("{}: {at}: {what}", path.display())]
    At {
        path: PathBuf,
        at: String,
        what: String,
    },
    #[error("{}: unsupported mesh format (expected a file ending in {})", path.display(), load::SUPPORTED_EXTENSIONS)]
    UnsupportedFormat { path: PathBuf },
    /// For meshes built in memory (tests, generators): which vertex or triangle is wrong.
    #[error("{0}")]
    Build(String),
}

impl Classify for MeshError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            MeshError::Read { source, .. } => source.exit_kind(),
            _ => ExitKind::BadInput,
        }
    }
}

/// What [`TriMesh::from_triangles`] removed.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct CleanupStats {
    /// Faces of (numerically) zero area: collinear or repeated vertices.
    pub degenerate_skipped: usize,
    /// Vertices merged into an earlier vertex at the same position.
    pub vertices_welded: usize,
}

/// Relative area below which a triangle counts as degenerate: |ab × ac| ≤ this · |ab|·|ac|, i.e.
/// the sine of its widest-spanned angle is at rounding level (collinear points).
const DEGENERATE_SINE: f64 = 1e-12;

impl TriMesh {
    /// Builds a mesh from raw vertices and triangles: welds vertices at bit-identical positions,
    /// drops degenerate triangles, renumbers the remaining vertices in order of first use.
    /// Errors on an out-of-range index or a non-finite coordinate (the message names which).
    pub fn from_triangles(
        vertices: &[Vec3],
        triangles: &[[u32; 3]],
    ) -> Result<(TriMesh, CleanupStats), MeshError> {
        Self::from_triangles_kept(vertices, triangles).map(|(mesh, stats, _)| (mesh, stats))
    }

    /// [`TriMesh::from_triangles`], also returning for each kept triangle its index in
    /// `triangles` (increasing): the loaders carry per-face data (object, source line) through
    /// the cleanup with it.
    pub fn from_triangles_kept(
        vertices: &[Vec3],
        triangles: &[[u32; 3]],
    ) -> Result<(TriMesh, CleanupStats, Vec<u32>), MeshError> {
        if let Some(i) = vertices
            .iter()
            .position(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(MeshError::Build(format!(
                "vertex {i} has a non-finite coordinate ({:?}); expected finite numbers",
                vertices[i].as_slice()
            )));
        }
        let mut stats = CleanupStats::default();
        // Welding: the first vertex at a position represents all the others.
        let mut by_position: HashMap<[u64; 3], u32> = HashMap::with_capacity(vertices.len());
        let mut welded: Vec<u32> = Vec::with_capacity(vertices.len());
        for (i, v) in vertices.iter().enumerate() {
            // +0.0 and -0.0 are the same position.
            let key = [v.x + 0.0, v.y + 0.0, v.z + 0.0].map(f64::to_bits);
            let representative = *by_position.entry(key).or_insert(i as u32);
            if representative != i as u32 {
                stats.vertices_welded += 1;
            }
            welded.push(representative);
        }
        let mut renumber = vec![u32::MAX; vertices.len()];
        let mut mesh = TriMesh::default();
        let mut kept = Vec::with_capacity(triangles.len());
        for (t, triangle) in triangles.iter().enumerate() {
            if let Some(&bad) = triangle.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(MeshError::Build(format!(
                    "triangle {t} refers to vertex {bad}, but there are {} vertices",
                    vertices.len()
                )));
            }
            let w = triangle.map(|i| welded[i as usize]);
            let [a, b, c] = w.map(|i| vertices[i as usize]);
            let (ab, ac) = (b - a, c - a);
            let area2 = ab.cross(&ac).norm();
            if w[0] == w[1]
                || w[1] == w[2]
                || w[0] == w[2]
                || area2 <= DEGENERATE_SINE * ab.norm() * ac.norm()
            {
                stats.degenerate_skipped += 1;
                continue;
            }
            let mut out = [0u32; 3];
            for k in 0..3 {
                let old = w[k] as usize;
                if renumber[old] == u32::MAX {
                    renumber[old] = mesh.vertices.len() as u32;
                    mesh.vertices.push(vertices[old]);
                }
                out[k] = renumber[old];
            }
            mesh.triangles.push(out);
            kept.push(t as u32);
        }
        Ok((mesh, stats, kept))
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    pub fn face_count(&self) -> usize {
        self.triangles.len()
    }

    /// The three corners of a face.
    #[inline]
    pub fn triangle(&self, face: FaceId) -> [Vec3; 3] {
        self.triangles[face.0 as usize].map(|i| self.vertices[i as usize])
    }

    /// The bounding box (`None` for an empty mesh).
    pub fn bounds(&self) -> Option<Aabb> {
        Aabb::around(&self.vertices)
    }

    /// Total surface area, m².
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|f| {
                let [a, b, c] = self.triangle(FaceId(f as u32));
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    }

    /// blake3 of the triangles as the grid sees them: vertex count (u64), coordinates (f64), triangle
    /// count (u64), indices (u32), all little-endian. Two meshes with the same hash give the
    /// same grid.
    pub fn hash(&self) -> [u8; 32] {
        hash_parts(&self.vertices, &self.triangles)
    }
}

/// The mesh hash of [`TriMesh::hash`], from its arrays.
pub(crate) fn hash_parts(vertices: &[Vec3], triangles: &[[u32; 3]]) -> [u8; 32] {
    let mut hasher = blake3::Hasher::new();
    hasher.update(&(vertices.len() as u64).to_le_bytes());
    let mut buffer = Vec::with_capacity(64 * 1024);
    for chunk in vertices.chunks(2048) {
        buffer.clear();
        for v in chunk {
            for c in v.iter() {
                buffer.extend_from_slice(&c.to_le_bytes());
            }
        }
        hasher.update(&buffer);
    }
    hasher.update(&(triangles.len() as u64).to_le_bytes());
    for chunk in triangles.chunks(4096) {
        buffer.clear();
        for t in chunk {
            for i in t {
                buffer.extend_from_slice(&i.to_le_bytes());
            }
        }
        hasher.update(&buffer);
    }
    *hasher.finalize().as_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welds_and_skips_degenerate() {
        let v = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0), // duplicate of 1
            Vec3::new(2.0, 0.0, 0.0), // collinear with 0 and 1
            Vec3::new(7.0, 7.0, 7.0), // unused
        ];
        let (mesh, stats) =
            TriMesh::from_triangles(&v, &[[0, 1, 2], [3, 0, 2], [0, 1, 4]]).expect("valid mesh");
        // [3, 0, 2] welds to [1, 0, 2] (a valid, reversed face); [0, 1, 4] is collinear.
        assert_eq!(stats.degenerate_skipped, 1);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [1, 0, 2]]);
        assert_eq!(mesh.vertices.len(), 3);
        assert_eq!(stats.vertices_welded, 1);
    }

    #[test]
    fn refuses_non_finite_and_bad_index() {
        let v = [Vec3::new(0.0, f64::NAN, 0.0)];
        assert!(TriMesh::from_triangles(&v, &[]).is_err());
        let v = [Vec3::zeros(); 3];
        let e = TriMesh::from_triangles(&v, &[[0, 1, 3]]).unwrap_err();
        assert!(e.to_string().contains("vertex 3"));
    }
}

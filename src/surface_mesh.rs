//! An indexed triangle mesh with per-vertex normals: what `reconstruct` produces and `export`
//! consumes (the water surface; the model is converted to one for export).
//!
//! f32, as in the PLY and COLLADA files it is read from and written to.

/// Welded vertices (each shared by its triangles), unit normals, counter-clockwise triangles seen
/// from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl SurfaceMesh {
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }
}

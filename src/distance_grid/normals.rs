//! Angle-weighted pseudonormals (Bærentzen & Aanæs 2005) of a triangle mesh: per face, per edge
//! (stored once for each of a face's three edges) and per vertex.
//!
//! Why: the sign of `(p − q) · n`, with `q` the closest point and `n` the pseudonormal of the
//! feature `q` lies on, is the inside/outside sign of `p` for a closed, consistently wound
//! mesh, also when `q` is on an edge or a vertex, where the face normal alone gets it wrong.
//!
//! - face: the unit normal of `(b − a) × (c − a)` (counter-clockwise seen from outside).
//! - edge: the normalised sum of the normals of the faces sharing it (each weighted by π);
//!   a boundary edge (one face) takes its face's normal.
//! - vertex: the normalised sum of the incident faces' normals, each weighted by the face's angle
//!   at the vertex.
//!
//! When a sum cancels (two coincident faces of opposite winding, a zero-thickness wall) the edge
//! falls back to each face's own normal and the vertex to its first incident face's normal:
//! finite, and the best sign available for a surface without an inside.

use crate::geometry::{FaceId, Vec3};
use crate::mesh::TriMesh;

/// Norm below which a summed normal counts as cancelled.
const CANCELLED: f64 = 1e-9;

/// The pseudonormals of every feature of a mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pseudonormals {
    /// Per face: its unit normal.
    pub face: Vec<Vec3>,
    /// Per face: the pseudonormals of its edges `ab`, `bc`, `ca`.
    pub edge: Vec<[Vec3; 3]>,
    /// Per vertex.
    pub vertex: Vec<Vec3>,
}

impl Pseudonormals {
    /// Computes them (sequentially, in face order: deterministic; milliseconds per 100 k faces).
    pub fn of(mesh: &TriMesh) -> Pseudonormals {
        let n_faces = mesh.triangles.len();
        let face: Vec<Vec3> = (0..n_faces)
            .map(|f| {
                let [a, b, c] = mesh.triangle(FaceId(f as u32));
                (b - a).cross(&(c - a)).normalize()
            })
            .collect();

        // Edges: (low vertex, high vertex, face, slot), sorted so that a shared edge is a run.
        let mut edges: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(3 * n_faces);
        for (f, t) in mesh.triangles.iter().enumerate() {
            for slot in 0..3u8 {
                let (i, j) = (t[slot as usize], t[(slot as usize + 1) % 3]);
                edges.push((i.min(j), i.max(j), f as u32, slot));
            }
        }
        edges.sort_unstable();
        let mut edge = vec![[Vec3::zeros(); 3]; n_faces];
        let mut start = 0;
        while start < edges.len() {
            let (lo, hi) = (edges[start].0, edges[start].1);
            let mut end = start;
            let mut sum = Vec3::zeros();
            while end < edges.len() && edges[end].0 == lo && edges[end].1 == hi {
                sum += face[edges[end].2 as usize];
                end += 1;
            }
            let norm = sum.norm();
            for &(_, _, f, slot) in &edges[start..end] {
                edge[f as usize][slot as usize] = if norm > CANCELLED {
                    sum / norm
                } else {
                    face[f as usize]
                };
            }
            start = end;
        }

        let mut sum = vec![Vec3::zeros(); mesh.vertices.len()];
        let mut first_face = vec![u32::MAX; mesh.vertices.len()];
        for (f, t) in mesh.triangles.iter().enumerate() {
            let corners = t.map(|i| mesh.vertices[i as usize]);
            for k in 0..3 {
                let v = t[k] as usize;
                let e1 = corners[(k + 1) % 3] - corners[k];
                let e2 = corners[(k + 2) % 3] - corners[k];
                let angle = e1.cross(&e2).norm().atan2(e1.dot(&e2));
                sum[v] += face[f] * angle;
                if first_face[v] == u32::MAX {
                    first_face[v] = f as u32;
                }
            }
        }
        let vertex = sum
            .iter()
            .zip(&first_face)
            .map(|(s, &f)| {
                let norm = s.norm();
                if norm > CANCELLED {
                    s / norm
                } else {
                    face[f as usize]
                }
            })
            .collect();
        Pseudonormals { face, edge, vertex }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_vertex_normal_points_away_from_centroid() {
        let v = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        // Outward-wound tetrahedron.
        let t = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let (mesh, _) = TriMesh::from_triangles(&v, &t).unwrap();
        let n = Pseudonormals::of(&mesh);
        let centroid = Vec3::repeat(0.25);
        for (i, p) in mesh.vertices.iter().enumerate() {
            assert!((n.vertex[i]).dot(&(p - centroid)) > 0.0);
        }
        for f in 0..4 {
            for e in n.edge[f] {
                assert!((e.norm() - 1.0).abs() < 1e-12);
            }
        }
        // Vertex 0's three faces are the axis planes, all at right angles: normal −(1,1,1)/√3.
        assert!((n.vertex[0] + Vec3::repeat(1.0).normalize()).norm() < 1e-12);
    }
}

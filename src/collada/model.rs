//! The scene model (a city, a box: f64 vertices and triangles as loaded from OBJ) as a
//! [`SurfaceMesh`] for export, with area-weighted vertex normals.
//!
//! Area weighting: a vertex's normal is the normalised sum of its triangles' cross products
//! `(b − a) × (c − a)`, whose length is twice the triangle's area, so large faces dominate and
//! slivers barely count. Sums run in f64, in triangle order (deterministic), and only the result
//! is rounded to f32. A vertex no triangle gives a direction to (unused, or only on degenerate
//! triangles) gets +Z, the world's up: any unit vector keeps readers happy and none is right.

use super::{ColladaError, MeshRole};
use crate::geometry::Vec3;
use crate::surface_mesh::SurfaceMesh;

/// The model mesh with f32 positions and area-weighted unit vertex normals.
///
/// Fails on an index out of range, a non-finite coordinate, or one too large for f32.
pub fn surface_from_model(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
) -> Result<SurfaceMesh, ColladaError> {
    let role = MeshRole::Model;
    if vertices.len() as u64 > u32::MAX as u64 + 1 {
        return Err(ColladaError::TooManyVertices {
            mesh: role,
            vertex_count: vertices.len(),
        });
    }
    let mut positions = Vec::with_capacity(vertices.len());
    for (vertex, point) in vertices.iter().enumerate() {
        if !point.iter().all(|c| c.is_finite()) {
            return Err(ColladaError::NonFinite {
                mesh: role,
                vertex,
                what: "position",
            });
        }
        if let Some(&value) = point.iter().find(|c| c.abs() > f32::MAX as f64) {
            return Err(ColladaError::OutOfF32Range {
                mesh: role,
                vertex,
                value,
            });
        }
        positions.push([point.x as f32, point.y as f32, point.z as f32]);
    }
    let mut sums = vec![Vec3::zeros(); vertices.len()];
    for (triangle, corners) in triangles.iter().enumerate() {
        if let Some(&index) = corners.iter().find(|&&i| i as usize >= vertices.len()) {
            return Err(ColladaError::IndexOutOfRange {
                mesh: role,
                triangle,
                index,
                vertex_count: vertices.len(),
            });
        }
        let [a, b, c] = corners.map(|i| vertices[i as usize]);
        let twice_area_normal = (b - a).cross(&(c - a));
        for &i in corners {
            sums[i as usize] += twice_area_normal;
        }
    }
    let normals = sums
        .iter()
        .map(|sum| {
            let length = sum.norm();
            // Below this the direction is rounding noise (or overflowed to infinity).
            if length.is_finite() && length > f64::MIN_POSITIVE {
                let unit = sum / length;
                [unit.x as f32, unit.y as f32, unit.z as f32]
            } else {
                [0.0, 0.0, 1.0]
            }
        })
        .collect();
    Ok(SurfaceMesh {
        positions,
        normals,
        triangles: triangles.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f32; 3], b: [f64; 3]) -> bool {
        // f32 rounding of a unit vector: half an ulp of 1.0 is 6e-8; 1e-6 leaves room for the
        // f64 -> f32 cast of each component after normalising.
        a.iter().zip(b).all(|(x, y)| (*x as f64 - y).abs() < 1e-6)
    }

    #[test]
    fn shared_vertex_normal_is_area_weighted() {
        // Two triangles meeting at the edge (0,1): one in the z = 0 plane with area 2 (normal
        // +z), one in the x = 0 plane with area 1 (legs 2 and 1, normal +x). Vertices 0 and 1
        // average them weighted 2 : 1, i.e. direction (1, 0, 2) / √5.
        let vertices = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(-2.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let triangles = [[0, 1, 2], [0, 1, 3]];
        let mesh = surface_from_model(&vertices, &triangles).unwrap();
        let length = 5f64.sqrt();
        let shared = [1.0 / length, 0.0, 2.0 / length];
        assert!(close(mesh.normals[0], shared), "{:?}", mesh.normals[0]);
        assert!(close(mesh.normals[1], shared), "{:?}", mesh.normals[1]);
        assert!(close(mesh.normals[2], [0.0, 0.0, 1.0]));
        assert!(close(mesh.normals[3], [1.0, 0.0, 0.0]));
        assert_eq!(mesh.triangles, triangles);
        assert_eq!(mesh.positions[2], [-2.0, 0.0, 0.0]);
    }

    #[test]
    fn cube_corner_normals_follow_the_face_areas() {
        // A closed unit cube, counter-clockwise from outside, each face split (a,b,c) + (a,c,d).
        // Corners a and c of a face touch both of its triangles (the whole face area), b and d
        // one (half of it); so a corner's normal is, independently of any cross product,
        // normalise(Σ over its 3 faces of weight × the face's outward axis), weight 1 or 1/2.
        let vertices: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f64, (i >> 1 & 1) as f64, (i >> 2 & 1) as f64))
            .collect();
        let faces: [([u32; 4], [f64; 3]); 6] = [
            ([0, 2, 3, 1], [0.0, 0.0, -1.0]),
            ([4, 5, 7, 6], [0.0, 0.0, 1.0]),
            ([0, 1, 5, 4], [0.0, -1.0, 0.0]),
            ([2, 6, 7, 3], [0.0, 1.0, 0.0]),
            ([0, 4, 6, 2], [-1.0, 0.0, 0.0]),
            ([1, 3, 7, 5], [1.0, 0.0, 0.0]),
        ];
        let triangles: Vec<[u32; 3]> = faces
            .iter()
            .flat_map(|([a, b, c, d], _)| [[*a, *b, *c], [*a, *c, *d]])
            .collect();
        let mesh = surface_from_model(&vertices, &triangles).unwrap();
        for (corner, normal) in mesh.normals.iter().enumerate() {
            let mut sum = Vec3::zeros();
            for (quad, axis) in &faces {
                if let Some(k) = quad.iter().position(|&v| v as usize == corner) {
                    let weight = if k % 2 == 0 { 1.0 } else { 0.5 };
                    sum += weight * Vec3::from(*axis);
                }
            }
            let expected = sum.normalize();
            assert!(
                close(*normal, [expected.x, expected.y, expected.z]),
                "corner {corner}: {normal:?} vs {expected:?}"
            );
        }
    }

    #[test]
    fn unused_and_degenerate_vertices_get_up() {
        let vertices = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(5.0, 5.0, 5.0),
        ];
        let mesh = surface_from_model(&vertices, &[[0, 1, 2]]).unwrap();
        assert!(mesh.normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
    }

    #[test]
    fn bad_models_are_refused() {
        let vertices = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        let error = surface_from_model(&vertices, &[[0, 1, 3]]).unwrap_err();
        assert_eq!(
            error.to_string(),
            "model mesh: triangle 0 refers to vertex 3, but the mesh has 3 vertices"
        );
        let nan = [Vec3::zeros(), Vec3::new(f64::NAN, 0.0, 0.0), Vec3::y()];
        let error = surface_from_model(&nan, &[[0, 1, 2]]).unwrap_err();
        assert!(error
            .to_string()
            .contains("vertex 1 has a non-finite position"));
        let huge = [Vec3::zeros(), Vec3::new(1e39, 0.0, 0.0), Vec3::y()];
        let error = surface_from_model(&huge, &[[0, 1, 2]]).unwrap_err();
        assert!(error.to_string().contains("does not fit in f32"), "{error}");
    }
}

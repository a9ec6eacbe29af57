//! Generated scene shapes: triangle meshes of boxes and of a synthetic city, and an exact
//! analytic [`SurfaceField`] over a union of axis-aligned boxes.
//!
//! Why it exists: the colliders' tests, the benchmark and simple scenes (the box tank of the
//! paper's Table 1) need meshes whose answers are known exactly, without an OBJ file. The
//! [`AabbField`] is the distance method's reference field (exact distances, closest points and
//! normals), independent of the nearest-face grid.
//!
//! Meshes are wound outward (counter-clockwise seen from outside), World Z up.
//!
//! Not here: reading meshes (`tobj`, in the preprocess stage), the nearest-face grid.

use crate::bvh::BvhError;
use crate::geometry::{FaceId, SurfaceField, SurfaceQuery, Vec3};

pub use crate::mesh::TriMesh;

/// Generators of test shapes, appended to a mesh (not welded: each box face has its own
/// vertices; [`TriMesh::from_triangles`] welds them where a consumer needs shared edges).
impl TriMesh {
    /// Appends the axis-aligned box `[min, max]`, each face split into `cells × cells` quads
    /// (two triangles each), outward winding; `bottom = false` leaves out the `−z` face (a
    /// building standing on the ground).
    pub fn add_box(&mut self, min: Vec3, max: Vec3, cells: usize, bottom: bool) {
        let cells = cells.max(1);
        for axis in 0..3 {
            for positive in [false, true] {
                if axis == 2 && !positive && !bottom {
                    continue;
                }
                // Tangent axes ordered so that e_a × e_b is the outward normal.
                let (mut a, mut b) = ((axis + 1) % 3, (axis + 2) % 3);
                if !positive {
                    std::mem::swap(&mut a, &mut b);
                }
                let mut corner = min;
                corner[axis] = if positive { max[axis] } else { min[axis] };
                self.add_grid(corner, a, b, min, max, cells);
            }
        }
    }

    /// Appends the plane `z = height` over `[min.xy, max.xy]` as `cells × cells` quads, normal +z.
    pub fn add_ground(&mut self, min: Vec3, max: Vec3, height: f64, cells: usize) {
        let mut corner = min;
        corner.z = height;
        self.add_grid(corner, 0, 1, min, max, cells.max(1));
    }

    fn add_grid(&mut self, corner: Vec3, a: usize, b: usize, min: Vec3, max: Vec3, cells: usize) {
        let base = self.vertices.len() as u32;
        let n = cells as u32 + 1;
        for j in 0..=cells {
            for i in 0..=cells {
                let mut p = corner;
                // Exact end coordinates (no accumulated roundoff): meshes meet at shared edges.
                p[a] = lerp(min[a], max[a], i, cells);
                p[b] = lerp(min[b], max[b], j, cells);
                self.vertices.push(p);
            }
        }
        for j in 0..cells as u32 {
            for i in 0..cells as u32 {
                let v00 = base + j * n + i;
                let v10 = v00 + 1;
                let v01 = v00 + n;
                let v11 = v01 + 1;
                self.triangles.push([v00, v10, v11]);
                self.triangles.push([v00, v11, v01]);
            }
        }
    }
}

fn lerp(lo: f64, hi: f64, i: usize, n: usize) -> f64 {
    if i == n {
        hi
    } else {
        lo + (hi - lo) * (i as f64 / n as f64)
    }
}

/// A synthetic city tile: a ground plane and a grid of box buildings on it.
#[derive(Clone, Debug)]
pub struct City {
    /// The mesh: ground plane (z = 0) and buildings without bottoms.
    pub mesh: TriMesh,
    /// The same scene as solid boxes (the ground as a slab 1 m thick below z = 0), for
    /// [`AabbField`] with [`FluidSide::Outside`](super::FluidSide::Outside).
    pub boxes: Vec<(Vec3, Vec3)>,
}

/// `buildings` boxes on a `size × size` m tile centred on the origin, on a regular layout with
/// deterministic pseudo-random footprints and heights (5–30 m); the ground is split into
/// `ground_cells²` quads and each building face into `building_cells²` quads.
pub fn city(size: f64, buildings: usize, ground_cells: usize, building_cells: usize) -> City {
    let mut mesh = TriMesh::default();
    let half = 0.5 * size;
    mesh.add_ground(
        Vec3::new(-half, -half, 0.0),
        Vec3::new(half, half, 0.0),
        0.0,
        ground_cells,
    );
    let mut boxes = vec![(Vec3::new(-half, -half, -1.0), Vec3::new(half, half, 0.0))];
    let per_row = (buildings as f64).sqrt().ceil().max(1.0) as usize;
    let slot = size / per_row as f64;
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        // SplitMix64: a fixed sequence, so every run builds the same city.
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..buildings {
        let (i, j) = (k % per_row, k / per_row);
        let cx = -half + (i as f64 + 0.5) * slot;
        let cy = -half + (j as f64 + 0.5) * slot;
        let wx = slot * (0.3 + 0.3 * next());
        let wy = slot * (0.3 + 0.3 * next());
        let height = 5.0 + 25.0 * next();
        let min = Vec3::new(cx - 0.5 * wx, cy - 0.5 * wy, 0.0);
        let max = Vec3::new(cx + 0.5 * wx, cy + 0.5 * wy, height);
        mesh.add_box(min, max, building_cells, false);
        boxes.push((min, max));
    }
    City { mesh, boxes }
}

/// Distance field of a union of axis-aligned boxes, outward normals: exact outside the union;
/// inside it, the nearest face projection that is on the union's boundary (exact for one box or
/// disjoint boxes; a close upper bound of the depth where boxes touch). `face` in the answer is
/// the index of the box. Points farther than `band` from every box get `None`, like the grid.
#[derive(Clone, Debug)]
pub struct AabbField {
    pub boxes: Vec<(Vec3, Vec3)>,
    pub band: f64,
}

impl AabbField {
    pub fn new(boxes: Vec<(Vec3, Vec3)>, band: f64) -> Self {
        AabbField { boxes, band }
    }
}

/// Signed distance, closest point and outward normal of one box. Inside (or on) the box the
/// closest point is on the nearest face (ties to the lowest axis, the min face first), so a point
/// exactly on a face, edge or vertex gets a finite, unit normal.
pub fn box_query(min: &Vec3, max: &Vec3, p: &Vec3) -> (f64, Vec3, Vec3) {
    let c = p.sup(min).inf(max);
    let diff = p - c;
    let dist = diff.norm();
    if dist > 0.0 {
        return (dist, c, diff / dist);
    }
    let mut best = (f64::INFINITY, 0usize, false);
    for k in 0..3 {
        for (positive, gap) in [(false, p[k] - min[k]), (true, max[k] - p[k])] {
            if gap < best.0 {
                best = (gap, k, positive);
            }
        }
    }
    let (gap, k, positive) = best;
    let mut cp = *p;
    cp[k] = if positive { max[k] } else { min[k] };
    let mut n = Vec3::zeros();
    n[k] = if positive { 1.0 } else { -1.0 };
    (-gap, cp, n)
}

impl AabbField {
    /// Closest point on the union's boundary from a point inside the union: the nearest clamped
    /// projection onto a box face whose outer side (a hair along the face normal) is not inside
    /// another box, so internal faces (a building's base on the ground slab) are never chosen.
    fn inside_query(&self, p: &Vec3) -> Option<(usize, (f64, Vec3, Vec3))> {
        let mut best: Option<(usize, (f64, Vec3, Vec3))> = None;
        for (i, (lo, hi)) in self.boxes.iter().enumerate() {
            for k in 0..3 {
                for positive in [false, true] {
                    let mut q = p.sup(lo).inf(hi);
                    q[k] = if positive { hi[k] } else { lo[k] };
                    let mut n = Vec3::zeros();
                    n[k] = if positive { 1.0 } else { -1.0 };
                    let outer = q + n * (1e-9 * (1.0 + q.norm()));
                    let covered = self.boxes.iter().enumerate().any(|(j, (a, b))| {
                        j != i && (0..3).all(|m| outer[m] >= a[m] && outer[m] <= b[m])
                    });
                    let dist = (p - q).norm();
                    if !covered && best.is_none_or(|(_, b)| dist < -b.0) {
                        best = Some((i, (-dist, q, n)));
                    }
                }
            }
        }
        best
    }
}

impl SurfaceField for AabbField {
    fn query(&self, point: &Vec3) -> Option<SurfaceQuery> {
        let mut best: Option<(usize, (f64, Vec3, Vec3))> = None;
        for (i, (lo, hi)) in self.boxes.iter().enumerate() {
            let q = box_query(lo, hi, point);
            // Outside every box, the nearest box's closest point is the union's (exact).
            if best.is_none_or(|(_, b)| q.0 < b.0) {
                best = Some((i, q));
            }
        }
        if best.is_some_and(|(_, b)| b.0 < 0.0) && self.boxes.len() > 1 {
            best = self.inside_query(point).or(best);
        }
        let (i, (sd, cp, n)) = best?;
        (sd.abs() <= self.band).then_some(SurfaceQuery {
            distance: sd.abs(),
            signed_distance: sd,
            normal: n,
            closest_point: cp,
            face: FaceId(i as u32),
        })
    }
}

/// Exact distance field of a triangle mesh by brute force (every face per query, O(faces)): the
/// reference [`SurfaceField`] of the tests, and of the nearest-face grid's. Closest point by
/// Voronoi regions of the triangle (face, edge or vertex); normal and sign from the
/// angle-weighted pseudonormal of that feature (Bærentzen & Aanæs 2005), which gives the right
/// sign for any point near a closed, consistently wound mesh. Vertices are welded by exact
/// coordinates first, so meshes with per-face vertex copies (as [`TriMesh::add_box`] makes) get
/// the right edge and vertex normals. Ties go to the lowest face id.
#[derive(Clone, Debug)]
pub struct MeshField {
    faces: Vec<MeshFace>,
    band: f64,
}

#[derive(Clone, Debug)]
struct MeshFace {
    id: FaceId,
    p: [Vec3; 3],
    /// Pseudonormals: the face, its edges (01, 12, 20), its vertices.
    face: Vec3,
    edges: [Vec3; 3],
    vertices: [Vec3; 3],
}

enum Feature {
    Face,
    Edge(usize),
    Vertex(usize),
}

impl MeshField {
    /// Errors on a vertex index out of range; skips zero-area triangles (they have no normal).
    pub fn new(mesh: &TriMesh, band: f64) -> Result<Self, BvhError> {
        use std::collections::HashMap;
        for (face, t) in mesh.triangles.iter().enumerate() {
            if let Some(&index) = t.iter().find(|&&i| i as usize >= mesh.vertices.len()) {
                return Err(BvhError::IndexOutOfRange {
                    face,
                    index,
                    vertex_count: mesh.vertices.len(),
                });
            }
        }
        let key = |v: &Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let mut weld: HashMap<[u64; 3], usize> = HashMap::new();
        let ids: Vec<usize> = mesh
            .vertices
            .iter()
            .map(|v| {
                let n = weld.len();
                *weld.entry(key(v)).or_insert(n)
            })
            .collect();
        let mut vertex_n = vec![Vec3::zeros(); weld.len()];
        let mut edge_n: HashMap<(usize, usize), Vec3> = HashMap::new();
        let mut normals = Vec::with_capacity(mesh.triangles.len());
        for t in &mesh.triangles {
            let p = t.map(|i| mesh.vertices[i as usize]);
            let Some(n) = (p[1] - p[0]).cross(&(p[2] - p[0])).try_normalize(0.0) else {
                normals.push(None);
                continue;
            };
            normals.push(Some(n));
            for k in 0..3 {
                let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
                let angle = (b - a).angle(&(c - a));
                vertex_n[ids[t[k] as usize]] += angle * n;
                let (i, j) = (ids[t[k] as usize], ids[t[(k + 1) % 3] as usize]);
                *edge_n.entry((i.min(j), i.max(j))).or_insert(Vec3::zeros()) += n;
            }
        }
        let faces = mesh
            .triangles
            .iter()
            .zip(&normals)
            .enumerate()
            .filter_map(|(id, (t, n))| Some((id, t, (*n)?)))
            .map(|(id, t, n)| {
                let w = t.map(|i| ids[i as usize]);
                MeshFace {
                    id: FaceId(id as u32),
                    p: t.map(|i| mesh.vertices[i as usize]),
                    face: n,
                    edges: [0, 1, 2].map(|k| {
                        let (i, j) = (w[k], w[(k + 1) % 3]);
                        edge_n[&(i.min(j), i.max(j))].normalize()
                    }),
                    vertices: w.map(|i| vertex_n[i].normalize()),
                }
            })
            .collect();
        Ok(MeshField { faces, band })
    }
}

/// Closest point of triangle `p` to `x` and the feature it lies on (Ericson, Real-Time Collision
/// Detection, 5.1.5).
fn closest_on_triangle(x: &Vec3, p: &[Vec3; 3]) -> (Vec3, Feature) {
    let (a, b, c) = (p[0], p[1], p[2]);
    let (ab, ac, ap) = (b - a, c - a, x - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = x - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = x - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

impl SurfaceField for MeshField {
    fn query(&self, point: &Vec3) -> Option<SurfaceQuery> {
        let mut best: Option<(f64, FaceId, Vec3, Vec3)> = None;
        for f in &self.faces {
            let (cp, feature) = closest_on_triangle(point, &f.p);
            let d2 = (point - cp).norm_squared();
            if best.is_none_or(|(b, ..)| d2 < b) {
                let n = match feature {
                    Feature::Face => f.face,
                    Feature::Edge(k) => f.edges[k],
                    Feature::Vertex(k) => f.vertices[k],
                };
                best = Some((d2, f.id, cp, n));
            }
        }
        let (d2, i, cp, n) = best?;
        let distance = d2.sqrt();
        let sign = if (point - cp).dot(&n) < 0.0 {
            -1.0
        } else {
            1.0
        };
        (distance <= self.band).then_some(SurfaceQuery {
            distance,
            signed_distance: sign * distance,
            normal: n,
            closest_point: cp,
            face: i,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_mesh_is_closed_and_outward() {
        let mut m = TriMesh::default();
        m.add_box(Vec3::zeros(), Vec3::new(1.0, 2.0, 3.0), 2, true);
        assert_eq!(m.triangles.len(), 6 * 2 * 4);
        // Divergence theorem: Σ (centroid·n) area = 3 V for an outward closed mesh.
        let mut flux = 0.0;
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.vertices[i as usize]);
            flux += ((a + b + c) / 3.0).dot(&(b - a).cross(&(c - a))) * 0.5;
        }
        assert!((flux - 3.0 * 6.0).abs() < 1e-12, "flux {flux}");
    }

    #[test]
    fn mesh_field_matches_box_field() {
        let (lo, hi) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 0.5));
        let mut m = TriMesh::default();
        m.add_box(lo, hi, 2, true);
        let mesh = MeshField::new(&m, 100.0).unwrap();
        let exact = AabbField::new(vec![(lo, hi)], 100.0);
        let mut s = 1u64;
        for _ in 0..5000 {
            let mut r = || {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64
            };
            let p = Vec3::new(3.0 * r() - 1.0, 4.0 * r() - 1.0, 2.5 * r() - 1.0);
            let (a, b) = (mesh.query(&p).unwrap(), exact.query(&p).unwrap());
            // Same distance and sign to roundoff (1e-12 on O(1) coordinates); the normal agrees
            // wherever the closest point is unique (off the medial surface inside).
            assert!(
                (a.signed_distance - b.signed_distance).abs() < 1e-12,
                "{p:?}"
            );
            assert!((a.closest_point - b.closest_point).norm() < 1e-9 || b.signed_distance < 0.0);
        }
    }

    #[test]
    fn box_field_on_features_is_finite() {
        let f = AabbField::new(vec![(Vec3::zeros(), Vec3::repeat(1.0))], 10.0);
        for p in [
            Vec3::new(0.0, 0.5, 0.5),
            Vec3::new(0.0, 0.0, 0.5),
            Vec3::zeros(),
        ] {
            let q = f.query(&p).unwrap();
            assert_eq!(q.distance, 0.0);
            assert!((q.normal.norm() - 1.0).abs() < 1e-15);
        }
        let q = f.query(&Vec3::new(2.0, 0.5, 0.5)).unwrap();
        assert_eq!((q.signed_distance, q.normal), (1.0, Vec3::x()));
        assert!(f.query(&Vec3::new(20.0, 0.0, 0.0)).is_none());
    }
}

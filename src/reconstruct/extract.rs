//! Marching cubes over one brick's colour field: triangles between edge crossings, one vertex per
//! crossed grid edge, named by a global edge key so that bricks can be welded afterwards
//! (METHOD.md section 4).
//!
//! Vertex placement: linear interpolation of the field along the edge, `t = (iso − c_a) / (c_b −
//! c_a)`, clamped to `[CORNER_CLEARANCE, 1 − CORNER_CLEARANCE]`. Without the clamp a corner whose
//! value equals the iso-level (a flat face of a lattice block lying on a grid plane does that)
//! would put the crossings of all its edges on the same point and make zero-area triangles;
//! collapsing them onto the corner instead would merge vertices of different sheets and can break
//! the manifold. With the clamp, a triangle's three vertices are interior points of three distinct
//! edges of a convex cube, which are never collinear: no triangle is degenerate by construction.
//! The clamp moves a vertex by at most `CORNER_CLEARANCE` cells.
//!
//! Normals: the negative gradient of the colour field (central differences at the two edge
//! corners, interpolated with `t`), pointing out of the fluid.

use super::density_field::{BrickField, Grid};
use crate::geometry::Vec3;
use crate::marching_cubes::{self, CORNER_OFFSETS, EDGES, EDGE_AXIS};

/// Closest a crossing may get to a grid corner, as a fraction of the edge.
pub const CORNER_CLEARANCE: f64 = 1e-3;

/// A grid edge's global name: its lower vertex and axis, `((k·2²⁰ + j)·2²⁰ + i)·4 + axis`.
#[inline]
pub fn edge_key(vertex: [i64; 3], axis: usize) -> u64 {
    ((((vertex[2] as u64) << 40) | ((vertex[1] as u64) << 20) | vertex[0] as u64) << 2)
        | axis as u64
}

/// What one brick contributes: vertices named by edge key, triangles in local indices.
#[derive(Default)]
pub struct BrickMesh {
    pub keys: Vec<u64>,
    pub positions: Vec<Vec3>,
    /// Unit normals in f32 already: nothing computes with them, and they are written as f32.
    pub normals: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl BrickMesh {
    /// Frees the buffers' spare capacity.
    pub fn shrink_to_fit(&mut self) {
        self.keys.shrink_to_fit();
        self.positions.shrink_to_fit();
        self.normals.shrink_to_fit();
        self.triangles.shrink_to_fit();
    }
}

/// Scratch reused across bricks: local vertex index of each edge slot of the brick.
pub struct EdgeSlots {
    side: usize,
    slots: Vec<u32>,
    touched: Vec<usize>,
}

impl EdgeSlots {
    pub fn new(brick: i64) -> Self {
        let side = brick as usize + 1;
        EdgeSlots {
            side,
            slots: vec![u32::MAX; 3 * side * side * side],
            touched: Vec::new(),
        }
    }

    fn reset(&mut self) {
        for &slot in &self.touched {
            self.slots[slot] = u32::MAX;
        }
        self.touched.clear();
    }
}

/// Extracts the triangles of the brick's `B³` cells (cell `c` spans vertices `c ..= c + 1`; the
/// ghost layer only feeds the gradients).
pub fn extract_brick(
    grid: &Grid,
    field: &BrickField,
    iso: f64,
    slots: &mut EdgeSlots,
    out: &mut BrickMesh,
) {
    slots.reset();
    let brick = grid.brick as usize;
    let side = field.side;
    // Local vertex (with ghost) of cell-corner offset o from cell c: c + 1 + o.
    let corner_stride: [usize; 8] = CORNER_OFFSETS.map(|o| (o[2] * side + o[1]) * side + o[0]);
    for cz in 0..brick {
        for cy in 0..brick {
            let row = field.index([1, cy + 1, cz + 1]);
            for cx in 0..brick {
                let base = row + cx;
                let mut case = 0usize;
                for (corner, stride) in corner_stride.iter().enumerate() {
                    if field.values[base + stride] as f64 > iso {
                        case |= 1 << corner;
                    }
                }
                if case == 0 || case == 255 {
                    continue;
                }
                for triangle in marching_cubes::triangles(case) {
                    let mut local = [0u32; 3];
                    for (k, &edge) in triangle.iter().enumerate() {
                        local[k] =
                            edge_vertex(grid, field, iso, slots, out, [cx, cy, cz], edge as usize);
                    }
                    out.triangles.push(local);
                }
            }
        }
    }
}

fn edge_vertex(
    grid: &Grid,
    field: &BrickField,
    iso: f64,
    slots: &mut EdgeSlots,
    out: &mut BrickMesh,
    cell: [usize; 3],
    edge: usize,
) -> u32 {
    let axis = EDGE_AXIS[edge];
    let lower = CORNER_OFFSETS[EDGES[edge].0];
    let a = [0, 1, 2].map(|k| cell[k] + lower[k]);
    let side = slots.side;
    let slot = ((axis * side + a[2]) * side + a[1]) * side + a[0];
    if slots.slots[slot] != u32::MAX {
        return slots.slots[slot];
    }
    let mut b = a;
    b[axis] += 1;
    // Ghost-offset local indices.
    let la = a.map(|x| x + 1);
    let lb = b.map(|x| x + 1);
    let (ca, cb) = (field.at(la), field.at(lb));
    let t = ((iso - ca) / (cb - ca)).clamp(CORNER_CLEARANCE, 1.0 - CORNER_CLEARANCE);
    let global = [0, 1, 2].map(|k| field.first[k] + la[k] as i64);
    let mut position = Vec3::new(global[0] as f64, global[1] as f64, global[2] as f64);
    position[axis] += t;
    let gradient = gradient(field, la) * (1.0 - t) + gradient(field, lb) * t;
    let norm = gradient.norm();
    let normal = if norm > 0.0 {
        -gradient / norm
    } else {
        Vec3::zeros()
    };
    let index = out.keys.len() as u32;
    out.keys.push(edge_key(global, axis));
    out.positions.push(grid.origin + position * grid.cell);
    out.normals.push(normal.cast::<f32>().into());
    slots.slots[slot] = index;
    slots.touched.push(slot);
    index
}

/// Central-difference gradient at a local vertex that has both neighbours along every axis.
#[inline]
fn gradient(field: &BrickField, v: [usize; 3]) -> Vec3 {
    let mut g = Vec3::zeros();
    for axis in 0..3 {
        let (mut lo, mut hi) = (v, v);
        lo[axis] -= 1;
        hi[axis] += 1;
        g[axis] = field.at(hi) - field.at(lo);
    }
    g
}

/// What lies on one face of a brick's own box: whether some vertex is outside (field at or below
/// `iso`) and whether some vertex is inside.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct FaceSigns {
    pub outside: bool,
    pub inside: bool,
}

/// The signs on each face of the brick's own box (−x, +x, −y, +y, −z, +z): a surface can only
/// continue into the neighbour across a face that has both.
pub fn face_signs(grid: &Grid, field: &BrickField, iso: f64) -> [FaceSigns; 6] {
    let b = grid.brick as usize;
    let mut result = [FaceSigns::default(); 6];
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for (side, layer) in [(0usize, 1usize), (1, b + 1)] {
            let signs = &mut result[2 * axis + side];
            'face: for i in 1..=b + 1 {
                for j in 1..=b + 1 {
                    let mut local = [0usize; 3];
                    local[axis] = layer;
                    local[u] = i;
                    local[v] = j;
                    if field.at(local) <= iso {
                        signs.outside = true;
                    } else {
                        signs.inside = true;
                    }
                    if signs.outside && signs.inside {
                        break 'face;
                    }
                }
            }
        }
    }
    result
}

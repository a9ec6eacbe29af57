//! The closure of an open model by its bounding box below the ground, for the winding number.
//!
//! Why it exists: a city model is an open, single-sided ground sheet with buildings on it; its
//! winding number is ½ all along the ground and says nothing about the ground slab. Closing the
//! model "by its bounding box below the ground" gives the slab an inside: every open boundary
//! edge lying on a lateral face of the mesh's bounding box (x or y at its minimum or maximum,
//! within [`LATERAL_TOLERANCE`] of the box diagonal) gets a vertical skirt down to a depth well
//! below the model (the box's bottom minus its largest horizontal extent), and the skirts'
//! bottom edges are closed by a cap fanned from the centre of the box's bottom. With it, the
//! city's ground slab below z = 0 has w = 1, the streets w ≈ 0 and building interiors w > ½.
//!
//! - Skirts follow the repaired winding of the edge's face, so they continue the surface: an
//!   upward-facing ground gets outward-facing skirts and a downward-facing cap. Where the
//!   boundary on the lateral faces is one closed loop (the ground's rim) the closure is a
//!   closed chain; elsewhere its vertical ends stay open and the winding number stays
//!   fractional there.
//! - An edge whose face lies in that lateral plane itself (a wall standing on the box's side,
//!   its bottom edge resting on the ground's rim) gets no skirt: the ground's rim below it has
//!   one, and a second would count the slab twice.
//! - Holes elsewhere (an open building bottom, a missing wall) stay open: the winding number's
//!   fractional values decide there, inside being w ≥ ½.
//!
//! The closure's faces take part in the winding number only (they are not distances: the grid
//! measures to the model's own faces). Not here: closing holes that do not reach the box's
//! sides (hole filling), closures other than "below the ground".

use super::topology::{EdgeKind, Topology};
use super::TriMesh;
use crate::geometry::Vec3;

/// Distance from a lateral face of the bounding box, relative to the box diagonal, within which
/// a vertex lies on it.
pub const LATERAL_TOLERANCE: f64 = 1e-7;

/// The closure's faces and the boundary edges it closes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Closure {
    /// Skirt and cap triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[Vec3; 3]>,
    /// Indices into [`Topology::edges`] of the boundary edges skirted.
    pub closed_edges: Vec<usize>,
    /// Height of the cap, m.
    pub bottom: f64,
}

impl Closure {
    /// The closure of `mesh`, whose repaired windings and open edges `topology` describes.
    pub fn of(mesh: &TriMesh, topology: &Topology) -> Closure {
        let Some(bounds) = mesh.bounds() else {
            return Closure::default();
        };
        let size = bounds.max - bounds.min;
        let tolerance = LATERAL_TOLERANCE * size.norm();
        let bottom = bounds.min.z - size.x.max(size.y).max(size.z);
        // The lateral planes: (axis, coordinate).
        let planes = [
            (0, bounds.min.x),
            (0, bounds.max.x),
            (1, bounds.min.y),
            (1, bounds.max.y),
        ];
        let on = |p: &Vec3, (axis, value): (usize, f64)| (p[axis] - value).abs() <= tolerance;
        let mut closure = Closure {
            bottom,
            ..Closure::default()
        };
        // Skirted edges as the repaired faces run them, u → v, with their lateral plane.
        let mut skirted: Vec<(usize, Vec3, Vec3)> = Vec::new();
        for (index, edge) in topology.edges.iter().enumerate() {
            if edge.kind != EdgeKind::Boundary || !edge.is_open() {
                continue;
            }
            let (face, forward) = edge.faces[0];
            let (lo, hi) = (
                mesh.vertices[edge.lo as usize],
                mesh.vertices[edge.hi as usize],
            );
            let corners = mesh.triangle(face);
            let Some(plane) = (0..4).find(|&k| {
                on(&lo, planes[k])
                    && on(&hi, planes[k])
                    && !corners.iter().all(|c| on(c, planes[k]))
            }) else {
                continue;
            };
            let forward = forward ^ topology.flipped[face.0 as usize];
            let (u, v) = if forward { (lo, hi) } else { (hi, lo) };
            skirted.push((plane, u, v));
            closure.closed_edges.push(index);
        }
        if skirted.is_empty() {
            return closure;
        }
        // The collar: each edge's own skirt down to just below the model, v → u → u' → v' (it
        // runs the edge against the face, so it continues the surface).
        let step = skirted
            .iter()
            .map(|(_, u, v)| (v - u).norm())
            .fold(0.0, f64::max)
            .max(tolerance);
        let collar = bounds.min.z - step;
        let at = |p: &Vec3, z: f64| Vec3::new(p.x, p.y, z);
        for (_, u, v) in &skirted {
            push_quad(
                &mut closure.triangles,
                [*v, *u, at(u, collar), at(v, collar)],
            );
        }
        // Below the collar, one graded rectangle per run of contiguous edges along a plane, and
        // the cap fanned from the bottom's centre over the runs: few, well-shaped faces, which
        // the winding tree can expand from afar (the winding number depends on the surface, not
        // on how it is cut, so the T-junctions with the collar do not matter).
        let centre = Vec3::new(
            0.5 * (bounds.min.x + bounds.max.x),
            0.5 * (bounds.min.y + bounds.max.y),
            bottom,
        );
        for (u, v) in runs(&skirted, &planes, tolerance) {
            let (u_top, v_top) = (at(&u, collar), at(&v, collar));
            let (u_bottom, v_bottom) = (at(&u, bottom), at(&v, bottom));
            push_graded(&mut closure.triangles, [v_top, u_top, u_bottom], step);
            push_subdivided(
                &mut closure.triangles,
                [centre, v_bottom, u_bottom],
                0.25 * (collar - bottom),
            );
        }
        closure
    }
}

/// Maximal runs of contiguous skirted edges along one plane and one direction, as their first
/// and last points (projected along the plane's horizontal axis).
fn runs(
    skirted: &[(usize, Vec3, Vec3)],
    planes: &[(usize, f64); 4],
    tolerance: f64,
) -> Vec<(Vec3, Vec3)> {
    let mut out = Vec::new();
    for (k, &(axis, _)) in planes.iter().enumerate() {
        // The horizontal axis along the plane.
        let along = 1 - axis;
        for direction in [1.0, -1.0] {
            let mut intervals: Vec<(f64, f64, Vec3, Vec3)> = skirted
                .iter()
                .filter(|(plane, u, v)| {
                    *plane == k && (v[along] - u[along]) * direction > tolerance
                })
                .map(|(_, u, v)| (u[along] * direction, v[along] * direction, *u, *v))
                .collect();
            intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut current: Option<(f64, Vec3, Vec3)> = None;
            for (start, end, u, v) in intervals {
                current = match current {
                    Some((reach, first, _)) if (start - reach).abs() <= tolerance => {
                        Some((end, first, v))
                    }
                    Some((_, first, last)) => {
                        out.push((first, last));
                        Some((end, u, v))
                    }
                    None => Some((end, u, v)),
                };
            }
            if let Some((_, first, last)) = current {
                out.push((first, last));
            }
        }
    }
    out
}

/// Appends quad `a b c d` (counter-clockwise seen from outside) as two triangles, skipping a
/// zero-area one.
fn push_quad(triangles: &mut Vec<[Vec3; 3]>, [a, b, c, d]: [Vec3; 4]) {
    for t in [[a, b, c], [a, c, d]] {
        if (t[1] - t[0]).cross(&(t[2] - t[0])).norm() > 0.0 {
            triangles.push(t);
        }
    }
}

/// Appends the vertical rectangle `v_top u_top u_bottom` (and the fourth corner below `v_top`) in rows whose height doubles
/// from `first` downwards, each row in tiles about as wide as it is tall.
fn push_graded(triangles: &mut Vec<[Vec3; 3]>, [v_top, u_top, u_bottom]: [Vec3; 3], first: f64) {
    let depth = u_top.z - u_bottom.z;
    let width = (v_top - u_top).norm();
    if depth <= 0.0 || width <= 0.0 {
        return;
    }
    let point = |s: f64, t: f64| {
        let top = u_top + (v_top - u_top) * s;
        Vec3::new(top.x, top.y, u_top.z - t * depth)
    };
    let mut t0 = 0.0;
    let mut height = first.max(depth * 1e-6);
    while t0 < 1.0 {
        let t1 = (t0 + height / depth).min(1.0);
        let tiles = ((width / height).ceil() as usize).clamp(1, 4096);
        for i in 0..tiles {
            let (s0, s1) = (i as f64 / tiles as f64, (i + 1) as f64 / tiles as f64);
            push_quad(
                triangles,
                [point(s1, t0), point(s0, t0), point(s0, t1), point(s1, t1)],
            );
        }
        t0 = t1;
        height *= 2.0;
    }
}

/// Appends triangle `t`, split at its edges' midpoints until no edge is longer than `longest`
/// (every piece keeps its orientation).
fn push_subdivided(triangles: &mut Vec<[Vec3; 3]>, t: [Vec3; 3], longest: f64) {
    let edge = (0..3)
        .map(|k| (t[(k + 1) % 3] - t[k]).norm())
        .fold(0.0, f64::max);
    if edge <= longest || triangles.len() > 1 << 20 {
        if (t[1] - t[0]).cross(&(t[2] - t[0])).norm() > 0.0 {
            triangles.push(t);
        }
        return;
    }
    let [a, b, c] = t;
    let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
    for piece in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
        push_subdivided(triangles, piece, longest);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::winding::WindingTree;

    #[test]
    fn an_upward_sheet_becomes_a_slab() {
        // A 4 × 3 ground sheet split into 1 m quads, facing up, as a city's ground is.
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for j in 0..=3 {
            for i in 0..=4 {
                vertices.push(Vec3::new(i as f64, j as f64, 0.0));
            }
        }
        let at = |i: u32, j: u32| j * 5 + i;
        for j in 0..3 {
            for i in 0..4 {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        let (sheet, _) = TriMesh::from_triangles(&vertices, &triangles).unwrap();
        let topology = Topology::of(&sheet, &[]);
        let closure = Closure::of(&sheet, &topology);
        // The rim: 2 × (4 + 3) edges, all on the box's sides.
        assert_eq!(closure.closed_edges.len(), 14);
        assert_eq!(closure.bottom, -4.0);
        let tree = WindingTree::of_model(&sheet, &topology.flipped, Some(&closure));
        let below = tree.brute_force(&Vec3::new(1.3, 1.7, -0.5));
        let above = tree.brute_force(&Vec3::new(1.3, 1.7, 0.5));
        let outside = tree.brute_force(&Vec3::new(-0.5, 1.7, -0.5));
        assert!((below - 1.0).abs() < 1e-12, "{below}");
        assert!(
            above.abs() < 1e-12 && outside.abs() < 1e-12,
            "{above} {outside}"
        );
    }
}

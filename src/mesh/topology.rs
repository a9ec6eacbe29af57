//! Edge adjacency, shells and orientation repair of a triangle mesh.
//!
//! Why it exists: the grid's inside/outside sign and the winding number ([`super::winding`])
//! both trust the faces' windings, and real city models come with flipped faces. This module
//! finds which faces disagree with their neighbours and flips them, so that every shell is wound
//! one way and faces outward.
//!
//! - Edges are keyed by their sorted vertex pair *within one object* (see
//!   [`super::LoadedMesh::objects`]): two objects meeting at an edge are two solids touching
//!   (a building on the ground), whose windings need not agree there, so nothing propagates
//!   across objects. Per object, an edge with 1 face is a boundary edge, with 2 faces manifold
//!   (consistently wound when the two faces traverse it in opposite directions), with more
//!   non-manifold. [`Topology::shared_edges`] counts edges with faces of several objects.
//! - T-junctions: a boundary edge overlapped along a positive length by collinear boundary edges
//!   of the same object (a roof quad on façades split into bays, the usual output of CAD tools)
//!   is geometrically closed; the overlapping faces are neighbours for the repair, with the same
//!   rule (consistent when they run in opposite directions), and an edge covered over its whole
//!   length is not open. Detected on a uniform hash grid of the boundary edges, tolerance
//!   [`COLLINEAR_TOLERANCE`] of the model's size.
//! - Duplicated faces (the same three vertices as an earlier face) are left out of the edges:
//!   each is a shell of its own, never flipped ([`duplicates`]).
//! - Shells: faces connected through manifold edges and T-junctions (not through non-manifold
//!   edges, whose pairing is ambiguous). A shell is closed when it has no open boundary edge.
//! - Repair: a breadth-first walk of each shell from its lowest face flips faces so that every
//!   neighbour pair agrees (a non-orientable shell, such as a Möbius band, keeps the first
//!   orientation reached and is counted). Then each shell faces outward: a closed shell by the
//!   sign of its signed volume Σ a·(b × c)/6 (positive is outward; taken about the shell's box
//!   centre to keep the rounding small), an open shell, or a closed one of no volume (a doubly
//!   covered sheet), by the area-weighted majority of its faces' original windings (a tie keeps
//!   the lowest face's winding).
//!
//! Deterministic: sequential, edges sorted, walks in face order; O(F log F). Not here: merging
//! nearby vertices (only bit-identical positions are welded, by [`TriMesh::from_triangles`]),
//! splitting T-junctions, filling holes, resolving self-intersections (see [`super::report`]).

use super::TriMesh;
use crate::geometry::{Aabb, FaceId, Vec3};
use std::collections::{HashMap, VecDeque};

/// Distance, relative to the model's bounding-box diagonal, within which boundary edges count as
/// collinear for a T-junction.
pub const COLLINEAR_TOLERANCE: f64 = 1e-9;

/// One face's use of an edge.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Incidence {
    lo: u32,
    hi: u32,
    object: u32,
    face: u32,
    /// The face runs along the edge from `lo` to `hi`.
    forward: bool,
}

/// Kind of an edge within one object.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum EdgeKind {
    /// One face: a hole's rim, the edge of an open sheet (or a T-junction, see the module doc).
    Boundary,
    /// Two faces.
    Manifold { consistent: bool },
    /// More than two faces.
    NonManifold,
}

/// An edge of one object: its vertices (`lo < hi`), its faces and what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    pub lo: u32,
    pub hi: u32,
    pub object: u32,
    pub kind: EdgeKind,
    /// Faces using the edge, each with `true` when it runs from `lo` to `hi`.
    pub faces: Vec<(FaceId, bool)>,
    /// For a boundary edge: the length of it covered by collinear boundary edges of the same
    /// object (T-junctions), as a fraction of its length (0 to 1).
    pub covered: f64,
}

impl Edge {
    /// A boundary edge not closed by T-junctions: a hole in the surface.
    pub fn is_open(&self) -> bool {
        self.kind == EdgeKind::Boundary && self.covered < 1.0 - 1e-9
    }
}

/// A connected shell (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct Shell {
    /// Its faces, increasing.
    pub faces: Vec<FaceId>,
    pub object: u32,
    /// Its edges cancel as a chain: no rim (see [`Topology::of`]'s code comments).
    pub closed: bool,
    /// Rim edges that are open boundary edges (holes).
    pub rim_open: usize,
    /// Rim edges that are non-manifold (shared with other shells of the object).
    pub rim_non_manifold: usize,
    /// The geometry fixes which side is out. `false` for a closed shell without volume (a
    /// doubly covered sheet: the same faces twice in opposite windings) and for an open shell
    /// whose whole rim is non-manifold (a partition between two solids, such as the wall two
    /// touching solids share): their windings are kept as the walk and the vote leave them.
    pub determined: bool,
    /// Some pair of neighbours could not be made to agree (non-orientable).
    pub non_orientable: bool,
    /// A duplicated face (see [`duplicates`]), alone in its shell and never flipped.
    pub duplicate: bool,
    /// Signed volume after the repair, m³ (meaningful for closed shells: positive).
    pub volume: f64,
}

/// The adjacency of a mesh: edges per object, shells, and the repaired orientation.
#[derive(Clone, Debug)]
pub struct Topology {
    pub edges: Vec<Edge>,
    pub shells: Vec<Shell>,
    /// Per face: its shell.
    pub face_shell: Vec<u32>,
    /// Per face: the repair reverses its winding.
    pub flipped: Vec<bool>,
    /// Edges (sorted vertex pairs) used by faces of more than one object.
    pub shared_edges: usize,
    /// Pairs of neighbours through T-junctions.
    pub t_junction_links: usize,
}

impl Topology {
    /// Analyses `mesh`; `face_object[f]` is the object of face `f` (an empty slice puts every
    /// face in one object).
    pub fn of(mesh: &TriMesh, face_object: &[u32]) -> Topology {
        let n_faces = mesh.triangles.len();
        let object_of = |f: usize| face_object.get(f).copied().unwrap_or(0);
        let duplicate = duplicates(mesh);
        let mut incidences: Vec<Incidence> = Vec::with_capacity(3 * n_faces);
        for (f, t) in mesh.triangles.iter().enumerate() {
            if duplicate[f] {
                continue;
            }
            for k in 0..3 {
                let (i, j) = (t[k], t[(k + 1) % 3]);
                incidences.push(Incidence {
                    lo: i.min(j),
                    hi: i.max(j),
                    object: object_of(f),
                    face: f as u32,
                    forward: i < j,
                });
            }
        }
        incidences.sort_unstable();

        let mut edges = Vec::new();
        let mut shared_edges = 0;
        let mut start = 0;
        while start < incidences.len() {
            let (lo, hi) = (incidences[start].lo, incidences[start].hi);
            let mut end = start;
            let mut objects = 0;
            while end < incidences.len() && incidences[end].lo == lo && incidences[end].hi == hi {
                let object = incidences[end].object;
                let run = end;
                while end < incidences.len()
                    && incidences[end].lo == lo
                    && incidences[end].hi == hi
                    && incidences[end].object == object
                {
                    end += 1;
                }
                objects += 1;
                let faces: Vec<(FaceId, bool)> = incidences[run..end]
                    .iter()
                    .map(|i| (FaceId(i.face), i.forward))
                    .collect();
                let kind = match faces.len() {
                    1 => EdgeKind::Boundary,
                    2 => EdgeKind::Manifold {
                        consistent: faces[0].1 != faces[1].1,
                    },
                    _ => EdgeKind::NonManifold,
                };
                edges.push(Edge {
                    lo,
                    hi,
                    object,
                    kind,
                    faces,
                    covered: 0.0,
                });
            }
            if objects > 1 {
                shared_edges += 1;
            }
            start = end;
        }

        // Neighbour pairs: (face, face, they run the shared edge in the same direction).
        let mut links: Vec<(u32, u32, bool)> = Vec::new();
        for e in &edges {
            if let EdgeKind::Manifold { consistent } = e.kind {
                links.push((e.faces[0].0 .0, e.faces[1].0 .0, !consistent));
            }
        }
        let t_links = t_junctions(mesh, &mut edges);
        let t_junction_links = t_links.len();
        links.extend(t_links);

        let mut adjacency: Vec<Vec<(u32, bool)>> = vec![Vec::new(); n_faces];
        for &(f, g, same) in &links {
            adjacency[f as usize].push((g, same));
            adjacency[g as usize].push((f, same));
        }
        for list in &mut adjacency {
            list.sort_unstable();
        }

        // Breadth-first walks: parity[f] = "f must be flipped to agree with the walk's seed".
        let mut face_shell = vec![u32::MAX; n_faces];
        let mut parity = vec![false; n_faces];
        let mut shells = Vec::new();
        let mut queue = VecDeque::new();
        for seed in 0..n_faces {
            if face_shell[seed] != u32::MAX {
                continue;
            }
            let id = shells.len() as u32;
            face_shell[seed] = id;
            queue.push_back(seed as u32);
            let mut faces = Vec::new();
            let mut non_orientable = false;
            while let Some(f) = queue.pop_front() {
                faces.push(FaceId(f));
                for &(g, same) in &adjacency[f as usize] {
                    // Running the edge the same way means opposite orientations.
                    let want = parity[f as usize] ^ same;
                    if face_shell[g as usize] == u32::MAX {
                        face_shell[g as usize] = id;
                        parity[g as usize] = want;
                        queue.push_back(g);
                    } else if parity[g as usize] != want {
                        non_orientable = true;
                    }
                }
            }
            faces.sort_unstable();
            shells.push(Shell {
                faces,
                object: object_of(seed),
                duplicate: duplicate[seed],
                closed: true,
                non_orientable,
                volume: 0.0,
                rim_open: 0,
                rim_non_manifold: 0,
                determined: true,
            });
        }
        // A shell is closed when its faces' edges cancel as a chain (on every edge, as many of
        // its faces run one way as the other; a T-covered boundary edge is cancelled by the
        // edges covering it). Where they do not, the edge bounds the shell: open if it is a
        // boundary edge, else a non-manifold edge shared with other shells.
        let mut sums: Vec<(u32, i64)> = Vec::new();
        for e in &edges {
            sums.clear();
            for &(f, forward) in &e.faces {
                let sign = if forward ^ parity[f.0 as usize] {
                    1
                } else {
                    -1
                };
                let shell = face_shell[f.0 as usize];
                match sums.iter_mut().find(|(s, _)| *s == shell) {
                    Some((_, sum)) => *sum += sign,
                    None => sums.push((shell, sign)),
                }
            }
            for &(shell, sum) in &sums {
                if sum == 0 || (e.kind == EdgeKind::Boundary && !e.is_open()) {
                    continue;
                }
                let shell = &mut shells[shell as usize];
                if e.kind == EdgeKind::NonManifold {
                    shell.rim_non_manifold += 1;
                } else {
                    shell.rim_open += 1;
                }
            }
        }
        for shell in &mut shells {
            shell.closed = !shell.duplicate && shell.rim_open == 0 && shell.rim_non_manifold == 0;
        }

        // Orient each shell outward.
        let mut flipped = parity;
        for shell in &mut shells {
            let volume_walked = signed_volume(mesh, &shell.faces, &flipped);
            let scale = shell_scale(mesh, &shell.faces);
            let has_volume = volume_walked.abs() > 1e-9 * scale * scale * scale;
            // Its two sides are interchangeable: a doubly covered closed sheet, or an open piece
            // whose whole rim lies on other shells' edges (a partition between two solids).
            shell.determined = if shell.duplicate {
                false
            } else if shell.closed {
                has_volume
            } else {
                shell.rim_open > 0
            };
            let reverse = if shell.duplicate {
                false
            } else if shell.closed && has_volume {
                volume_walked < 0.0
            } else {
                // Area agreeing with the walk's orientation minus area disagreeing.
                let mut vote = 0.0;
                for f in &shell.faces {
                    let area = face_area(mesh, *f);
                    vote += if flipped[f.0 as usize] { -area } else { area };
                }
                // A tie keeps the lowest face's own winding (it is never flipped by the walk).
                vote < 0.0
            };
            if reverse {
                for f in &shell.faces {
                    flipped[f.0 as usize] = !flipped[f.0 as usize];
                }
            }
            shell.volume = if reverse {
                -volume_walked
            } else {
                volume_walked
            };
        }
        Topology {
            edges,
            shells,
            face_shell,
            flipped,
            shared_edges,
            t_junction_links,
        }
    }

    /// Number of faces the repair flips.
    pub fn flipped_count(&self) -> usize {
        self.flipped.iter().filter(|&&f| f).count()
    }

    /// `mesh` with the repaired windings (the same vertices; flipped faces have their second and
    /// third corners swapped, so their first corner stays first).
    pub fn repaired(&self, mesh: &TriMesh) -> TriMesh {
        TriMesh {
            vertices: mesh.vertices.clone(),
            triangles: mesh
                .triangles
                .iter()
                .zip(&self.flipped)
                .map(|(&[a, b, c], &flip)| if flip { [a, c, b] } else { [a, b, c] })
                .collect(),
        }
    }
}

/// Per face: it has the same three vertices (in any order or winding) as an earlier face. Such
/// copies take no part in the adjacency (they would make every edge they touch non-manifold,
/// cutting their original out of its shell): each is a shell of its own, kept as it is, and the
/// report counts it.
pub fn duplicates(mesh: &TriMesh) -> Vec<bool> {
    let mut keys: Vec<([u32; 3], u32)> = mesh
        .triangles
        .iter()
        .enumerate()
        .map(|(f, t)| {
            let mut k = *t;
            k.sort_unstable();
            (k, f as u32)
        })
        .collect();
    keys.sort_unstable();
    let mut duplicate = vec![false; mesh.triangles.len()];
    for w in keys.windows(2) {
        if w[0].0 == w[1].0 {
            duplicate[w[1].1 as usize] = true;
        }
    }
    duplicate
}

fn face_area(mesh: &TriMesh, f: FaceId) -> f64 {
    let [a, b, c] = mesh.triangle(f);
    0.5 * (b - a).cross(&(c - a)).norm()
}

/// The diagonal of the faces' bounding box.
fn shell_scale(mesh: &TriMesh, faces: &[FaceId]) -> f64 {
    shell_box(mesh, faces).map_or(0.0, |b| (b.max - b.min).norm())
}

fn shell_box(mesh: &TriMesh, faces: &[FaceId]) -> Option<Aabb> {
    Aabb::around(
        faces
            .iter()
            .flat_map(|&f| mesh.triangles[f.0 as usize].iter())
            .map(|&i| &mesh.vertices[i as usize]),
    )
}

/// Σ a·(b × c)/6 over `faces` as `flipped` orients them, about the faces' box centre.
fn signed_volume(mesh: &TriMesh, faces: &[FaceId], flipped: &[bool]) -> f64 {
    let Some(bounds) = shell_box(mesh, faces) else {
        return 0.0;
    };
    let centre = (bounds.min + bounds.max) * 0.5;
    faces
        .iter()
        .map(|&f| {
            let [a, b, c] = mesh.triangle(f).map(|p| p - centre);
            let v = a.dot(&b.cross(&c)) / 6.0;
            if flipped[f.0 as usize] {
                -v
            } else {
                v
            }
        })
        .sum()
}

/// Finds T-junctions between boundary edges of the same object (see the module doc): records
/// the covered fraction of each boundary edge and returns the neighbour pairs.
fn t_junctions(mesh: &TriMesh, edges: &mut [Edge]) -> Vec<(u32, u32, bool)> {
    let boundary: Vec<usize> = (0..edges.len())
        .filter(|&e| edges[e].kind == EdgeKind::Boundary)
        .collect();
    if boundary.len() < 2 {
        return Vec::new();
    }
    let Some(bounds) = mesh.bounds() else {
        return Vec::new();
    };
    let tolerance = COLLINEAR_TOLERANCE * (bounds.max - bounds.min).norm();
    let segment = |e: usize| {
        let edge = &edges[e];
        (
            mesh.vertices[edge.lo as usize],
            mesh.vertices[edge.hi as usize],
        )
    };
    // Hash grid with cells of twice the mean boundary edge length.
    let mean = boundary
        .iter()
        .map(|&e| {
            let (a, b) = segment(e);
            (b - a).norm()
        })
        .sum::<f64>()
        / boundary.len() as f64;
    let cell = (2.0 * mean).max(tolerance * 1e3);
    let key = |p: &Vec3| [0, 1, 2].map(|k| ((p[k] - bounds.min[k]) / cell).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (slot, &e) in boundary.iter().enumerate() {
        let (a, b) = segment(e);
        let lo = key(&(a.inf(&b) - Vec3::repeat(tolerance)));
        let hi = key(&(a.sup(&b) + Vec3::repeat(tolerance)));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    grid.entry([x, y, z]).or_default().push(slot as u32);
                }
            }
        }
    }
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for list in grid.values() {
        for (i, &s) in list.iter().enumerate() {
            for &t in &list[i + 1..] {
                pairs.push((s.min(t), s.max(t)));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();

    let mut covered = vec![0.0; boundary.len()];
    let mut links = Vec::new();
    for (s, t) in pairs {
        let (e1, e2) = (boundary[s as usize], boundary[t as usize]);
        if edges[e1].object != edges[e2].object {
            continue;
        }
        let (a, b) = segment(e1);
        let (c, d) = segment(e2);
        let Some(overlap) = collinear_overlap(&a, &b, &c, &d, tolerance) else {
            continue;
        };
        covered[s as usize] += overlap / (b - a).norm();
        covered[t as usize] += overlap / (d - c).norm();
        // Directions as the faces run them: `lo → hi` when forward.
        let (f1, fw1) = edges[e1].faces[0];
        let (f2, fw2) = edges[e2].faces[0];
        let aligned = (b - a).dot(&(d - c)) > 0.0;
        links.push((f1.0, f2.0, aligned == (fw1 == fw2)));
    }
    for (slot, &e) in boundary.iter().enumerate() {
        edges[e].covered = covered[slot].min(1.0);
    }
    links
}

/// The length along which segments `ab` and `cd` overlap, if they are collinear within
/// `tolerance` and overlap by more than it.
fn collinear_overlap(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3, tolerance: f64) -> Option<f64> {
    let ab = b - a;
    let length = ab.norm();
    let u = ab / length;
    let off_line = |p: &Vec3| {
        let ap = p - a;
        (ap - u * ap.dot(&u)).norm()
    };
    if off_line(c) > tolerance || off_line(d) > tolerance {
        return None;
    }
    let (tc, td) = ((c - a).dot(&u), (d - a).dot(&u));
    let overlap = tc.max(td).min(length) - tc.min(td).max(0.0);
    (overlap > tolerance).then_some(overlap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> TriMesh {
        let v: Vec<Vec3> = vertices
            .iter()
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect();
        TriMesh::from_triangles(&v, triangles).unwrap().0
    }

    #[test]
    fn t_junction_links_a_big_face_to_split_neighbours() {
        // A unit square (two triangles, normal +z) whose edge y = 0 meets a wall along it split
        // in two, at x = 0.5: the wall's top edges overlap the square's edge, not share it.
        let m = mesh(
            &[
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.5, 0.0, 0.0],
                [0.0, 0.0, -1.0],
                [0.5, 0.0, -1.0],
                [1.0, 0.0, -1.0],
            ],
            // Square; then the wall below y = 0 facing −y, its second triangle reversed.
            &[
                [0, 1, 2],
                [0, 2, 3],
                [5, 6, 4],
                [5, 4, 0],
                [6, 7, 1],
                [6, 4, 1],
            ],
        );
        let t = Topology::of(&m, &[]);
        assert_eq!(t.shells.len(), 1);
        assert_eq!(t.t_junction_links, 2);
        // The wall's reversed triangle disagrees with its neighbours: the only one flipped.
        assert_eq!(t.flipped, vec![false, false, false, false, false, true]);
        let covered = t
            .edges
            .iter()
            .filter(|e| e.kind == EdgeKind::Boundary && !e.is_open())
            .count();
        // The square's edge y = 0 and the wall's two top edges.
        assert_eq!(covered, 3);
    }

    #[test]
    fn mobius_band_is_non_orientable_and_inside_out_box_is_reversed() {
        let n = 8;
        let mut v = Vec::new();
        for i in 0..n {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            let twist = a / 2.0;
            for s in [-0.3, 0.3] {
                let r = 1.0 + s * twist.cos();
                v.push([r * a.cos(), r * a.sin(), s * twist.sin()]);
            }
        }
        let mut t = Vec::new();
        for i in 0..n as u32 {
            let (a, b) = (2 * i, 2 * i + 1);
            // The last strip joins with the sides swapped: the half twist.
            let (c, d) = if i + 1 == n as u32 {
                (1, 0)
            } else {
                (2 * i + 2, 2 * i + 3)
            };
            t.push([a, c, d]);
            t.push([a, d, b]);
        }
        let band = Topology::of(&mesh(&v, &t), &[]);
        assert!(band.shells[0].non_orientable);
        let cube = crate::mesh::generate::box_mesh(Vec3::zeros(), Vec3::repeat(1.0), 1);
        let inside_out = TriMesh {
            vertices: cube.vertices.clone(),
            triangles: cube.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect(),
        };
        let t = Topology::of(&inside_out, &[]);
        assert!(t.shells[0].closed && t.shells[0].determined);
        assert_eq!(t.flipped_count(), 12);
        assert!((t.shells[0].volume - 1.0).abs() < 1e-12);
        assert_eq!(t.repaired(&inside_out), cube);
    }
}

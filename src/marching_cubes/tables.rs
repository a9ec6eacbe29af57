//! The 256-case triangle table, generated at first use from the cube's geometry (no hand-typed
//! table: every entry follows from one rule, which is what makes neighbouring cubes agree).
//!
//! Rule: on each of the six faces, the iso-line segments join the edge crossings so that every
//! run of inside corners is cut off on its own ("separated" convention: on an ambiguous face,
//! whose inside corners are diagonal, the two inside corners are *not* connected). The decision
//! depends only on the four corner signs of that face, so the two cubes sharing a face draw the
//! same segments on it, and the union of the cubes' polygons is a closed 2-manifold wherever the
//! field is below the iso-level at the border of the grid. Each face contributes directed
//! segments (inside corners on the left seen from outside the cube); every crossed edge is left by
//! exactly one segment and entered by exactly one, so the segments chain into closed loops, one
//! polygon per loop, fan-triangulated.

use super::{CORNER_OFFSETS, EDGES};
use std::sync::LazyLock;

/// The most triangles one cube can produce. Loops have at least 3 crossings and at most 12
/// crossings exist, so `12 - 2` bounds the triangles of one loop and of all loops together.
pub const MAX_TRIANGLES: usize = 10;

/// The triangles of one case, as triples of cube edge indices (see [`EDGES`]), wound
/// counter-clockwise seen from the outside (the side where the field is below the iso-level).
#[derive(Copy, Clone, Debug)]
pub struct CaseTriangles {
    pub count: u8,
    pub triangles: [[u8; 3]; MAX_TRIANGLES],
}

impl CaseTriangles {
    pub fn as_slice(&self) -> &[[u8; 3]] {
        &self.triangles[..self.count as usize]
    }
}

/// The table, indexed by the case number (bit `c` set when corner `c` is inside).
pub static CASES: LazyLock<[CaseTriangles; 256]> = LazyLock::new(build_cases);

/// Corners of each face in counter-clockwise order seen from outside the cube.
fn faces() -> [[usize; 4]; 6] {
    let mut faces = [[0usize; 4]; 6];
    for axis in 0..3 {
        for side in 0..2 {
            // e_u × e_v = e_axis for (u, v) = (axis+1, axis+2): counter-clockwise around +axis;
            // swapped on the low side, whose outward normal is -axis.
            let (mut u, mut v) = ((axis + 1) % 3, (axis + 2) % 3);
            if side == 0 {
                std::mem::swap(&mut u, &mut v);
            }
            let corner = |a: usize, b: usize| -> usize {
                let mut offset = [0usize; 3];
                offset[axis] = side;
                offset[u] = a;
                offset[v] = b;
                offset[0] | (offset[1] << 1) | (offset[2] << 2)
            };
            faces[axis * 2 + side] = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
        }
    }
    faces
}

fn edge_between(a: usize, b: usize) -> usize {
    let (lo, hi) = (a.min(b), a.max(b));
    EDGES
        .iter()
        .position(|&(p, q)| p == lo && q == hi)
        .expect("face corners are joined by a cube edge")
}

fn build_cases() -> [CaseTriangles; 256] {
    debug_assert_eq!(CORNER_OFFSETS.len(), 8);
    let faces = faces();
    let mut cases = [CaseTriangles {
        count: 0,
        triangles: [[0; 3]; MAX_TRIANGLES],
    }; 256];
    for (case, entry) in cases.iter_mut().enumerate() {
        let inside = |corner: usize| case & (1 << corner) != 0;
        // next[e] = the crossing that follows crossing `e` along its loop.
        let mut next = [usize::MAX; 12];
        for face in &faces {
            for k in 0..4 {
                let (here, after) = (face[k], face[(k + 1) % 4]);
                if !inside(here) || inside(after) {
                    continue;
                }
                // An exit (inside -> outside walking counter-clockwise): join it to the entry
                // that opened this run of inside corners.
                let mut first = k;
                while inside(face[(first + 3) % 4]) {
                    first = (first + 3) % 4;
                }
                let before = face[(first + 3) % 4];
                let exit = edge_between(here, after);
                let entry = edge_between(before, face[first]);
                next[exit] = entry;
            }
        }
        let mut visited = [false; 12];
        let mut count = 0;
        for start in 0..12 {
            if next[start] == usize::MAX || visited[start] {
                continue;
            }
            let mut loop_edges = Vec::with_capacity(12);
            let mut edge = start;
            while !visited[edge] {
                visited[edge] = true;
                loop_edges.push(edge as u8);
                edge = next[edge];
            }
            // Walking a loop with the inside on the left seen from outside the cube turns it
            // counter-clockwise around the normal that points into the fluid; the fan is wound
            // the other way so that triangles face the outside.
            for i in 1..loop_edges.len() - 1 {
                entry.triangles[count] = [loop_edges[0], loop_edges[i + 1], loop_edges[i]];
                count += 1;
            }
        }
        entry.count = count as u8;
    }
    cases
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_and_full_cases_have_no_triangles() {
        assert_eq!(CASES[0].count, 0);
        assert_eq!(CASES[255].count, 0);
    }

    #[test]
    fn single_corner_gives_one_triangle_facing_away_from_it() {
        for corner in 0..8 {
            let case = &CASES[1 << corner];
            assert_eq!(case.count, 1, "corner {corner}");
            let [a, b, c] = case.triangles[0].map(|e| super::super::edge_midpoint(e as usize));
            let normal = cross(sub(b, a), sub(c, a));
            let centroid = [
                (a[0] + b[0] + c[0]) / 3.0,
                (a[1] + b[1] + c[1]) / 3.0,
                (a[2] + b[2] + c[2]) / 3.0,
            ];
            let o = CORNER_OFFSETS[corner].map(|x| x as f64);
            // The inside corner is behind the triangle: its normal points away from it.
            assert!(dot(normal, sub(o, centroid)) < 0.0, "corner {corner}");
        }
    }

    #[test]
    fn complementary_cases_cross_the_same_edges() {
        for case in 1..255usize {
            let crossed = |c: usize| {
                let mut edges: Vec<u8> = CASES[c].as_slice().iter().flatten().copied().collect();
                edges.sort_unstable();
                edges.dedup();
                edges
            };
            assert_eq!(crossed(case), crossed(255 - case), "case {case}");
        }
    }

    #[test]
    fn every_case_forms_closed_edge_loops_within_the_cube() {
        // Inside one cube, every polygon edge that lies on a cube face is used once, and every
        // diagonal of a fan twice with opposite directions: check each case's triangle set has
        // boundary edges only on faces (both endpoints on the same face).
        let faces = faces();
        let on_same_face = |a: usize, b: usize| {
            faces.iter().any(|f| {
                let has = |e: usize| f.contains(&EDGES[e].0) && f.contains(&EDGES[e].1);
                has(a) && has(b)
            })
        };
        for case in 0..256usize {
            let mut directed = std::collections::HashMap::<(u8, u8), i32>::new();
            for t in CASES[case].as_slice() {
                for k in 0..3 {
                    *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
                }
            }
            for (&(a, b), &n) in &directed {
                assert_eq!(n, 1, "case {case}: edge {a}-{b} used {n} times");
                if !directed.contains_key(&(b, a)) {
                    assert!(on_same_face(a as usize, b as usize), "case {case}");
                }
            }
        }
    }

    /// Directed boundary edges of a case's triangles (those whose reverse is not in the cube):
    /// the iso-line segments it draws on its faces.
    fn face_segments(case: usize) -> std::collections::HashSet<(usize, usize)> {
        let directed: std::collections::HashSet<(usize, usize)> = CASES[case]
            .as_slice()
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k] as usize, t[(k + 1) % 3] as usize)))
            .collect();
        directed
            .iter()
            .copied()
            .filter(|&(a, b)| !directed.contains(&(b, a)))
            .collect()
    }

    #[test]
    fn neighbouring_cubes_draw_the_same_segments_on_their_shared_face() {
        // Exhaustive: for each case of cube A, each axis, and each of the 16 cases of its +axis
        // neighbour B that agree on the shared corners, A's segments on the shared face are B's
        // segments on it, reversed (so the two cubes' triangles meet edge to edge, oppositely
        // oriented: closed and manifold across the face).
        let edge_of = |a: usize, b: usize| edge_between(a, b);
        for axis in 0..3 {
            let bit = 1 << axis;
            let on_face = |e: usize, side: usize| {
                let (a, b) = EDGES[e];
                (a & bit != 0) == (side == 1) && (b & bit != 0) == (side == 1)
            };
            // A's edge on its +axis face -> the same edge seen from B (its -axis face).
            let to_b = |e: usize| {
                let (a, b) = EDGES[e];
                edge_of(a ^ bit, b ^ bit)
            };
            for case_a in 0..256usize {
                let shared: Vec<usize> = (0..8).filter(|c| c & bit != 0).collect();
                let free: Vec<usize> = (0..8).filter(|c| c & bit != 0).collect();
                for extra in 0..16usize {
                    let mut case_b = 0usize;
                    for &c in &shared {
                        if case_a & (1 << c) != 0 {
                            case_b |= 1 << (c ^ bit);
                        }
                    }
                    for (k, &c) in free.iter().enumerate() {
                        if extra & (1 << k) != 0 {
                            case_b |= 1 << c;
                        }
                    }
                    let from_a: std::collections::HashSet<(usize, usize)> = face_segments(case_a)
                        .into_iter()
                        .filter(|&(x, y)| on_face(x, 1) && on_face(y, 1))
                        .map(|(x, y)| (to_b(y), to_b(x)))
                        .collect();
                    let from_b: std::collections::HashSet<(usize, usize)> = face_segments(case_b)
                        .into_iter()
                        .filter(|&(x, y)| on_face(x, 0) && on_face(y, 0))
                        .collect();
                    assert_eq!(from_a, from_b, "axis {axis}, cases {case_a} / {case_b}");
                }
            }
        }
    }

    fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
}

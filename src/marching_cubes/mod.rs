//! Marching cubes: the cube's numbering and the case table that turns the signs of a cube's eight
//! corners into triangles between its edges (METHOD.md section 4, "marching cubes over the
//! density field").
//!
//! Why it exists: `reconstruct` extracts the water surface as an iso-surface of the colour field;
//! this module is the field-independent part (which edges a case crosses and how their crossings
//! are joined). It does not evaluate fields, interpolate crossings or number vertices: that is
//! `reconstruct`'s job, which knows the grid.
//!
//! Conventions: corner `c` of a cube sits at offset `(c & 1, (c >> 1) & 1, (c >> 2) & 1)` cells
//! from the cube's lowest corner; a case number has bit `c` set when corner `c` is *inside*
//! (field above the iso-level). Edge `e` joins `EDGES[e].0 < EDGES[e].1`, which differ along
//! `EDGE_AXIS[e]`. Triangles are wound counter-clockwise seen from the outside. Ambiguous faces
//! are resolved by one fixed rule (see [`tables`]), so neighbouring cubes always agree and the
//! surface is closed and edge-manifold when the grid border is outside.

pub mod tables;

pub use tables::{CaseTriangles, CASES, MAX_TRIANGLES};

/// Offsets of the eight corners from the cube's lowest corner, in cells.
pub const CORNER_OFFSETS: [[usize; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [0, 1, 0],
    [1, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [0, 1, 1],
    [1, 1, 1],
];

/// The twelve edges as (lower corner, upper corner).
pub const EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// The axis (0 = x, 1 = y, 2 = z) along which each edge runs.
pub const EDGE_AXIS: [usize; 12] = [0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2];

/// The case number of a cube from its corners' inside flags.
#[inline]
pub fn case_index(inside: [bool; 8]) -> usize {
    inside
        .iter()
        .enumerate()
        .fold(0, |case, (corner, &i)| case | ((i as usize) << corner))
}

/// The triangles (as edge triples) of a case.
#[inline]
pub fn triangles(case: usize) -> &'static [[u8; 3]] {
    CASES[case].as_slice()
}

/// Midpoint of a cube edge in cell units (for tests and diagnostics).
pub fn edge_midpoint(edge: usize) -> [f64; 3] {
    let (a, b) = EDGES[edge];
    let (pa, pb) = (CORNER_OFFSETS[a], CORNER_OFFSETS[b]);
    [0, 1, 2].map(|k| (pa[k] + pb[k]) as f64 / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_join_corners_differing_along_their_axis() {
        for (e, &(a, b)) in EDGES.iter().enumerate() {
            assert!(a < b);
            assert_eq!(a ^ b, 1 << EDGE_AXIS[e], "edge {e}");
        }
    }

    #[test]
    fn case_index_sets_one_bit_per_inside_corner() {
        let mut inside = [false; 8];
        inside[0] = true;
        inside[7] = true;
        assert_eq!(case_index(inside), 0b1000_0001);
    }
}

//! The inside of the union of the model's solids where the pseudonormal cannot tell it: the
//! generalised winding number (`crate::mesh::winding`) in the grid cells near faces that the
//! mesh report found unreliable (overlapping or touching shells, non-manifold edges, duplicated
//! faces, undetermined shells: `MeshAnalysis::unreliable`), near holes that do not rest
//! on another shell, and beyond the sides of the model's box along its rim (see
//! [`cells_near`]).
//!
//! Why: the grid's sign is the angle-weighted pseudonormal of the nearest feature (Bærentzen &
//! Aanæs 2005), exact for a closed, consistently wound, non-intersecting surface. Next to a
//! buried wall of two overlapping buildings, or through a hole, the nearest feature's side is
//! not the union's. There the grid asks the winding number (`w ≥ ½`: inside), which does not
//! depend on windings (after the repair) or on the shells being disjoint and tolerates holes;
//! the distance, closest point and face stay the exact nearest ones, and the normal is turned
//! to agree with the sign. Everywhere else the pseudonormal is kept, so a clean model gives the
//! same answers as before, bit for bit.
//!
//! Stored in the grid file: a bit per cell slot and the closure's triangles (the model closed by
//! its bounding box below the ground: `crate::mesh::closure`); the tree is rebuilt at load
//! (milliseconds per 10 k faces). Costs a winding-number evaluation (about 15 µs) per query in
//! those cells only.

use crate::geometry::Vec3;
use crate::mesh::report::MeshAnalysis;
use crate::mesh::winding::{WindingTree, DEFAULT_BETA};

/// The winding-number sign of a grid (see the module doc).
#[derive(Clone, Debug)]
pub struct WindingSign {
    /// One bit per cell slot: the cell's sign comes from the winding number.
    cells: Vec<u64>,
    /// The closure's triangles (counter-clockwise seen from outside).
    closure: Vec<[Vec3; 3]>,
    tree: WindingTree,
}

impl PartialEq for WindingSign {
    /// The tree is derived from the mesh and the closure.
    fn eq(&self, other: &Self) -> bool {
        self.cells == other.cells && self.closure == other.closure
    }
}

impl WindingSign {
    /// The sign for the model of the face corners `faces` (already repaired) and its closure,
    /// in the cell slots whose bit is set in `cells` (`None` when no bit is set: the
    /// pseudonormal everywhere).
    pub fn new(
        faces: &[[Vec3; 3]],
        cells: Vec<u64>,
        closure: Vec<[Vec3; 3]>,
    ) -> Option<WindingSign> {
        if cells.iter().all(|&w| w == 0) {
            return None;
        }
        let mut triangles = faces.to_vec();
        triangles.extend_from_slice(&closure);
        Some(WindingSign {
            cells,
            closure,
            tree: WindingTree::new(triangles, DEFAULT_BETA),
        })
    }

    /// Whether slot `slot`'s sign comes from the winding number.
    #[inline]
    pub fn covers(&self, slot: usize) -> bool {
        self.cells
            .get(slot / 64)
            .is_some_and(|w| w >> (slot % 64) & 1 == 1)
    }

    /// Inside the union of the solids (`w ≥ ½`).
    pub fn inside(&self, p: &Vec3) -> bool {
        self.tree.inside(p)
    }

    pub fn cells(&self) -> &[u64] {
        &self.cells
    }

    pub fn closure(&self) -> &[[Vec3; 3]] {
        &self.closure
    }

    /// Cells whose sign comes from the winding number.
    pub fn count(&self) -> u64 {
        self.cells.iter().map(|w| w.count_ones() as u64).sum()
    }
}

/// The bits of the cell slots of `grid` that hold among their candidates a face flagged in
/// `analysis.unreliable`, a face along a hole that does not rest on another shell, or (in the
/// cells that reach beyond the sides of the model's bounding box) a face along the rim that
/// the closure closes.
///
/// Why resting holes are left out: a building modelled without a floor, standing on the
/// ground sheet, has its walls' bottom edges open, yet together with the ground it closes its
/// inside. The winding number of such a building is fractional (½ at its floor), and the
/// pseudonormal is right wherever the water can be (outside the building); asking the winding
/// number in every cell along every building's base would cost a winding-number evaluation
/// per particle there. An edge rests when five points along it lie on a face of another shell
/// (within [`RESTING_TOLERANCE`] of the model's box diagonal).
///
/// Why the rim: beyond the rim, below the ground, the nearest feature is the rim edge, whose
/// pseudonormal is its face's (up): "inside", where the closure's skirt says outside. Water
/// falling off the edge of the model would be pushed back up, and the volume map would
/// integrate a wall that is not there. Within the box's sides the rim's pseudonormal is right.
pub fn cells_near(grid: &super::DistanceGrid, analysis: &MeshAnalysis) -> Vec<u64> {
    let mut unreliable = analysis.unreliable.clone();
    unreliable.resize(grid.mesh().face_count(), false);
    let Some(bounds) = grid.mesh().bounds() else {
        return Vec::new();
    };
    let tolerance = RESTING_TOLERANCE * (bounds.max - bounds.min).norm();
    let face_shell = &analysis.topology.face_shell;
    for hole in &analysis.holes {
        let [a, b] = hole.ends;
        let rests = (0..5).all(|k| {
            let p = a + (b - a) * (k as f64 / 4.0);
            let Some((slot, _)) = grid.cell_of(&p) else {
                return false;
            };
            let others = grid
                .slot_candidates(slot)
                .iter()
                .copied()
                .filter(|&f| face_shell.get(f as usize) != Some(&hole.shell));
            grid.nearest_among(&p, others)
                .is_some_and(|q| q.distance <= tolerance)
        });
        if !rests {
            unreliable[hole.face.0 as usize] = true;
        }
    }
    let flagged = |flags: &[bool], f: u32| flags.get(f as usize).copied().unwrap_or(false);
    let beyond_sides = |slot: usize| {
        let cell = grid.slot_box(slot);
        (0..2).any(|k| cell.min[k] < bounds.min[k] || cell.max[k] > bounds.max[k])
    };
    let slots = grid.brick_keys().len() * super::BRICK_CELLS;
    let mut bits = vec![0u64; slots.div_ceil(64)];
    for slot in 0..slots {
        let candidates = grid.slot_candidates(slot);
        let marked = candidates.iter().any(|&f| flagged(&unreliable, f))
            || (candidates.iter().any(|&f| flagged(&analysis.rim, f)) && beyond_sides(slot));
        if marked {
            bits[slot / 64] |= 1 << (slot % 64);
        }
    }
    bits
}

/// Distance of a hole's edge from another shell's face, relative to the model's box diagonal,
/// within which it rests on that face.
pub const RESTING_TOLERANCE: f64 = 1e-7;

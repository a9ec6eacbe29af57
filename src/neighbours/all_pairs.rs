//! All-pairs neighbour search: every pair tested, O(N²) (METHOD.md section 2, the reference).
//!
//! What it does: for each particle (in parallel, in fixed chunks), tests every other particle
//! with the same `|x_i − x_j|² < h²` as the cell methods, so its lists are the ground truth the
//! others are tested against. Lists are ascending by construction.
//!
//! What it does not do: scale; use it for a few thousand particles.

use super::NeighbourLists;
use crate::geometry::Vec3;

pub(crate) fn build(support_radius_sq: f64, positions: &[Vec3], lists: &mut NeighbourLists) {
    let n = positions.len();
    lists.fill(n, |p, chunk| {
        let x = positions[p];
        chunk.candidates += n as u64;
        for (q, y) in positions.iter().enumerate() {
            if (x - y).norm_squared() < support_radius_sq && q != p {
                chunk.indices.push(q as u32);
            }
        }
    });
}

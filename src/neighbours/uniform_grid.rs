//! Uniform grid neighbour search: a dense array of cells of side `h` over the whole domain
//! (METHOD.md section 2, "uniform grid").
//!
//! What it does: a counting sort puts the particle indices into cells (stable, so ascending
//! within a cell), with a copy of the positions in the same order for locality. Cells
//! `(i−1..=i+1, j, k)` are consecutive in the dense array, so a particle's 27 neighbour cells are
//! 9 contiguous ranges; each list is sorted ascending at the end (the grid's order is by cell,
//! not by index).
//!
//! What it does not do: scale to huge sparse domains: its memory is one `u32` per cell of the
//! domain, refused above `MAX_GRID_CELLS` by `NeighbourSearch::new`.

use super::{push_within_mapped, CellGrid, NeighbourLists};
use crate::geometry::Vec3;
use rayon::prelude::*;

pub(crate) struct UniformGrid {
    grid: CellGrid,
    cell_of: Vec<u32>,
    /// `cell_start[c]..cell_start[c + 1]` indexes `by_cell` for cell `c`.
    cell_start: Vec<u32>,
    by_cell: Vec<u32>,
    by_cell_positions: Vec<Vec3>,
}

impl UniformGrid {
    pub fn new(grid: CellGrid) -> Self {
        UniformGrid {
            grid,
            cell_of: Vec::new(),
            cell_start: Vec::new(),
            by_cell: Vec::new(),
            by_cell_positions: Vec::new(),
        }
    }

    #[inline]
    fn linear(&self, c: [u32; 3]) -> usize {
        let [nx, ny, _] = self.grid.dims;
        c[0] as usize + nx as usize * (c[1] as usize + ny as usize * c[2] as usize)
    }

    pub fn build(&mut self, positions: &[Vec3], lists: &mut NeighbourLists) {
        let n = positions.len();
        let cells = self
            .grid
            .dims
            .iter()
            .map(|&d| d as usize)
            .product::<usize>();
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.resize(n, 0);
        let this = &*self;
        cell_of
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(c, x)| *c = this.linear(this.grid.cell(x)) as u32);
        self.cell_of = cell_of;

        super::counting_sort(
            &self.cell_of,
            cells,
            positions,
            &mut self.cell_start,
            &mut self.by_cell,
            &mut self.by_cell_positions,
        );

        let this = &*self;
        let h2 = this.grid.support_radius_sq;
        let largest = this.grid.largest();
        lists.fill(n, |p, chunk| {
            let x = positions[p];
            let [i, j, k] = this.grid.cell(&x);
            let first = chunk.indices.len();
            for nk in k.saturating_sub(1)..=(k + 1).min(largest[2]) {
                for nj in j.saturating_sub(1)..=(j + 1).min(largest[1]) {
                    let low = this.linear([i.saturating_sub(1), nj, nk]);
                    let high = this.linear([(i + 1).min(largest[0]), nj, nk]);
                    let start = this.cell_start[low] as usize;
                    let end = this.cell_start[high + 1] as usize;
                    chunk.candidates += (end - start) as u64;
                    push_within_mapped(
                        &x,
                        &this.by_cell_positions[start..end],
                        &this.by_cell[start..end],
                        p as u32,
                        h2,
                        &mut chunk.indices,
                    );
                }
            }
            chunk.indices[first..].sort_unstable();
        });
    }
}

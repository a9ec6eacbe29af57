//! Cell indexing, the paper's neighbour search (METHOD.md section 2, after Onderik).
//!
//! What it does: gives particle `n` in cell `(i, j, k)` the 64-bit key
//! `n + 2^I i + 2^(I+J) j + 2^(I+J+K) k`, with `2^I > N`, `2^J > ⌊Bx/h⌋`, `2^K > ⌊By/h⌋` and
//! `2^L > ⌊Bz/h⌋` bits for `k`, checking `I + J + K + L ≤ 64`. An LSD radix sort of the keys
//! (`radix_sort.rs`) orders particles by cell (z, then y, then x) and, within a cell, by index:
//! since `n` is inside the key, the sorted keys *are* the new particle order.
//!
//! Non-empty cells: choice made here, a sorted cell list searched by binary search instead of
//! the paper's hash table. The sorted keys hand us the list of non-empty cells in ascending code
//! for free, and because `x` is the least significant coordinate the three cells
//! `(i−1..=i+1, j, k)` are consecutive codes, so their particles form one contiguous range of the
//! sorted order: each cell's 27 neighbour cells are 9 contiguous ranges, found once per cell (not
//! per particle) with two binary searches each.
//!
//! Each pair is tested once (half stencil): a particle scans only the candidates after it in
//! the sorted order (the rest of its own row and the rows `(j + 1, k)`, `(·, k + 1)`, all in
//! ascending index), skipping a corner row whose nearest edge is farther than `h`; a
//! sequential transpose then gives every particle its earlier neighbours, in ascending order,
//! and the full list is earlier ++ later: ascending without any sort.
//!
//! What it does not do: move the caller's particles. It keeps a sorted copy of the positions;
//! the solver applies [`CellIndex::order`] to its particles (`Particles::permute`), after which
//! the next step's keys are already nearly sorted and the copy is skipped when the order is the
//! identity.

use super::radix_sort::RadixSorter;
use super::{bits_above, write_within, CellGrid, NeighbourError, NeighbourLists};
use crate::geometry::Vec3;
use rayon::prelude::*;

/// 5 contiguous particle ranges `(start, end)` of the sorted order: the half of a cell's 27
/// neighbour cells that comes after it, rows of cells `(i−1..=i+1, j + dj, k + dk)` for
/// `(dj, dk)` = (0, 0) (from the cell itself on), (1, 0), (−1, 1), (0, 1), (1, 1); empty
/// beyond the grid.
type CellRows = [(u32, u32); 5];

pub(crate) struct CellIndex {
    grid: CellGrid,
    /// `I`, `J`, `K`, `L` of the key.
    particle_bits: u32,
    x_bits: u32,
    y_bits: u32,
    z_bits: u32,
    keys: Vec<u64>,
    sorter: RadixSorter,
    order: Vec<u32>,
    identity: bool,
    sorted_positions: Vec<Vec3>,
    /// Codes `i + 2^J j + 2^(J+K) k` of the non-empty cells, ascending.
    cell_codes: Vec<u64>,
    /// `cell_start[c]..cell_start[c + 1]`: the sorted particles of cell `c`.
    cell_start: Vec<u32>,
    /// The non-empty cell of each sorted particle.
    cell_of: Vec<u32>,
    cell_rows: Vec<CellRows>,
    /// Neighbours after each particle in the sorted order (the half stencil).
    upper: NeighbourLists,
    /// The transpose of `upper`: `lower[lower_start[q]..lower_start[q + 1]]` are q's earlier
    /// neighbours, ascending.
    lower: Vec<u32>,
    lower_start: Vec<u32>,
    lower_cursor: Vec<u32>,
}

impl CellIndex {
    pub fn new(grid: CellGrid) -> Self {
        let largest = grid.largest();
        CellIndex {
            grid,
            particle_bits: 1,
            x_bits: bits_above(largest[0] as u64),
            y_bits: bits_above(largest[1] as u64),
            z_bits: bits_above(largest[2] as u64),
            keys: Vec::new(),
            sorter: RadixSorter::default(),
            order: Vec::new(),
            identity: true,
            sorted_positions: Vec::new(),
            cell_codes: Vec::new(),
            cell_start: Vec::new(),
            cell_of: Vec::new(),
            cell_rows: Vec::new(),
            upper: NeighbourLists::default(),
            lower: Vec::new(),
            lower_start: Vec::new(),
            lower_cursor: Vec::new(),
        }
    }

    fn cell_bits(&self) -> u32 {
        self.x_bits + self.y_bits + self.z_bits
    }

    /// Checks `I + J + K + L ≤ 64` for `particles` particles.
    pub fn check_budget(
        &self,
        particles: usize,
        support_radius: f64,
        domain_size: Vec3,
    ) -> Result<(), NeighbourError> {
        let particle_bits = bits_above(particles as u64).max(1);
        if particle_bits + self.cell_bits() > 64 {
            return Err(NeighbourError::KeyBudget {
                size_x: domain_size.x,
                size_y: domain_size.y,
                size_z: domain_size.z,
                support_radius,
                particles,
                cell_bits: self.cell_bits(),
                particle_bits,
            });
        }
        Ok(())
    }

    pub fn set_capacity(&mut self, particles: usize) {
        self.particle_bits = bits_above(particles as u64).max(1);
    }

    pub fn fits(&self, particles: usize) -> bool {
        bits_above(particles as u64) <= self.particle_bits
    }

    pub fn order(&self) -> Option<&[u32]> {
        (!self.identity).then_some(&self.order[..])
    }

    #[inline]
    fn code(&self, c: [u32; 3]) -> u64 {
        c[0] as u64 | (c[1] as u64) << self.x_bits | (c[2] as u64) << (self.x_bits + self.y_bits)
    }

    pub fn build(&mut self, positions: &[Vec3], lists: &mut NeighbourLists) {
        let n = positions.len();
        let shift = self.particle_bits;
        let mask = (1u64 << shift) - 1;

        let mut keys = std::mem::take(&mut self.keys);
        keys.resize(n, 0);
        let this = &*self;
        keys.par_iter_mut()
            .zip(positions.par_iter())
            .enumerate()
            .for_each(|(index, (key, x))| {
                *key = index as u64 | this.code(this.grid.cell(x)) << shift;
            });
        self.sorter.sort(&mut keys, shift + self.cell_bits());
        self.keys = keys;

        self.order.clear();
        self.order
            .extend(self.keys.iter().map(|&k| (k & mask) as u32));
        self.identity = self.order.iter().enumerate().all(|(i, &o)| i as u32 == o);
        if !self.identity {
            self.sorted_positions.clear();
            let order = &self.order;
            self.sorted_positions
                .extend(order.iter().map(|&o| positions[o as usize]));
        }

        // Runs of equal cell code in the sorted keys are the non-empty cells.
        self.cell_codes.clear();
        self.cell_start.clear();
        self.cell_of.clear();
        let mut previous = u64::MAX;
        for (p, &key) in self.keys.iter().enumerate() {
            let code = key >> shift;
            if code != previous {
                self.cell_codes.push(code);
                self.cell_start.push(p as u32);
                previous = code;
            }
            self.cell_of.push(self.cell_codes.len() as u32 - 1);
        }
        self.cell_start.push(n as u32);

        self.cell_rows.resize(self.cell_codes.len(), [(0, 0); 5]);
        let mut rows = std::mem::take(&mut self.cell_rows);
        let this = &*self;
        rows.par_iter_mut()
            .zip(this.cell_codes.par_iter())
            .enumerate()
            .for_each(|(cell, (rows, &code))| *rows = this.neighbour_rows(cell, code));
        self.cell_rows = rows;

        let sorted: &[Vec3] = if self.identity {
            positions
        } else {
            &self.sorted_positions
        };
        let h2 = self.grid.support_radius_sq;
        let cell_of = &self.cell_of;
        let cell_rows = &self.cell_rows;
        let grid = &self.grid;
        let h = 1.0 / grid.inverse_cell;
        // Half the stencil: only neighbours after p in the sorted order. Rows 0..4 (k − 1, and
        // j − 1 at k) hold only cells of lower code, hence only earlier particles; the own row
        // is scanned from p + 1. The earlier neighbours come from the transpose below, so each
        // pair is tested once.
        let upper = &mut self.upper;
        upper.fill(n, |p, chunk| {
            let x = sorted[p];
            // Distances from x to the faces of its cell across y and z: a corner row
            // (j ± 1, k + 1) whose nearest edge is farther than h holds no neighbour.
            let fy = (x.y - grid.origin.y) * grid.inverse_cell;
            let fz = (x.z - grid.origin.z) * grid.inverse_cell;
            let (ly, lz) = ((fy - fy.floor()) * h, (fz - fz.floor()) * h);
            let gaps_y = [ly * ly, 0.0, (h - ly) * (h - ly)];
            let gaps_z = [lz * lz, 0.0, (h - lz) * (h - lz)];
            let rows = &cell_rows[cell_of[p] as usize];
            // The rows worth scanning, then one resize of the output for all their candidates.
            let mut active = [(0u32, 0u32); 5];
            let (mut count, mut total) = (0, 0);
            // (dj, dk) + 1 of the rows, as indices into the gaps.
            const OFFSETS: [(usize, usize); 5] = [(1, 1), (2, 1), (0, 2), (1, 2), (2, 2)];
            for (r, &(start, end)) in rows.iter().enumerate() {
                let start = if r == 0 { p as u32 + 1 } else { start };
                let (dj, dk) = OFFSETS[r];
                if start < end && gaps_z[dk] + gaps_y[dj] < h2 {
                    active[count] = (start, end);
                    count += 1;
                    total += (end - start) as usize;
                }
            }
            chunk.candidates += total as u64;
            let base = chunk.indices.len();
            chunk.indices.resize(base + total, 0);
            let mut written = 0;
            for &(start, end) in &active[..count] {
                let range = &sorted[start as usize..end as usize];
                written += write_within(&x, range, start, h2, &mut chunk.indices[base + written..]);
            }
            chunk.indices.truncate(base + written);
        });

        // Transpose: the earlier neighbours of q are the p < q whose upper list holds q,
        // gathered in ascending p (sequential: one pass over the half pairs).
        self.lower_start.clear();
        self.lower_start.resize(n + 1, 0);
        for p in 0..n {
            for &q in self.upper.neighbours(p) {
                self.lower_start[q as usize + 1] += 1;
            }
        }
        for q in 0..n {
            self.lower_start[q + 1] += self.lower_start[q];
        }
        self.lower_cursor.clear();
        self.lower_cursor.extend_from_slice(&self.lower_start[..n]);
        self.lower.resize(self.lower_start[n] as usize, 0);
        for p in 0..n {
            for &q in self.upper.neighbours(p) {
                let slot = &mut self.lower_cursor[q as usize];
                self.lower[*slot as usize] = p as u32;
                *slot += 1;
            }
        }

        let (upper, lower, lower_start) = (&self.upper, &self.lower, &self.lower_start);
        lists.fill(n, |p, chunk| {
            let earlier = &lower[lower_start[p] as usize..lower_start[p + 1] as usize];
            chunk.indices.extend_from_slice(earlier);
            chunk.indices.extend_from_slice(upper.neighbours(p));
        });
        // Pair tests made: those of the half stencil.
        lists.set_candidates(self.upper.candidate_count());
    }

    /// The 9 particle ranges of the neighbour cells of the cell with `code`.
    fn neighbour_rows(&self, cell: usize, code: u64) -> CellRows {
        let x_mask = (1u64 << self.x_bits) - 1;
        let y_mask = (1u64 << self.y_bits) - 1;
        let i = (code & x_mask) as u32;
        let j = ((code >> self.x_bits) & y_mask) as u32;
        let k = (code >> (self.x_bits + self.y_bits)) as u32;
        let largest = self.grid.largest();
        let mut rows = [(0u32, 0u32); 5];
        // The own row, from this cell on: its end is at most two non-empty cells further.
        let high = self.code([(i + 1).min(largest[0]), j, k]);
        let mut last = cell + 1;
        while last < self.cell_codes.len() && self.cell_codes[last] <= high {
            last += 1;
        }
        rows[0] = (self.cell_start[cell], self.cell_start[last]);
        // Rows (j + 1, k), (j − 1..=j + 1, k + 1): all after this cell.
        let later = &self.cell_codes[cell + 1..];
        let targets = [
            (j + 1, k),
            (j.wrapping_sub(1), k + 1),
            (j, k + 1),
            (j + 1, k + 1),
        ];
        for (slot, (nj, nk)) in targets.into_iter().enumerate() {
            if nj > largest[1] || nk > largest[2] {
                continue; // wrapped below 0 or beyond the grid
            }
            let low = self.code([i.saturating_sub(1), nj, nk]);
            let high = self.code([(i + 1).min(largest[0]), nj, nk]);
            let first = cell + 1 + later.partition_point(|&c| c < low);
            let last = cell + 1 + later.partition_point(|&c| c <= high);
            rows[slot + 1] = (self.cell_start[first], self.cell_start[last]);
        }
        rows
    }
}

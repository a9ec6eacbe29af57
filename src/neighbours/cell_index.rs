//! Cell indexing, the paper's neighbour search (METHOD.md section 2, after Onderik).
//!
//! What it does: gives particle `n` in cell `(i, j, k)` the 64-bit key
//! `n + 2^I i + 2^(I+J) j + 2^(I+J+K) k`, with `2^I > N`, `2^J > ⌊Bx/h⌋`, `2^K > ⌊By/h⌋` and
//! `2^L > ⌊Bz/h⌋` bits for `k`, checking `I + J + K + L ≤ 64`. An LSD radix sort of the keys
//! (`radix_sort.rs`) orders particles by cell (z, then y, then x) and, within a cell, by index:
//! since `n` is inside the key, the sorted keys *are* the new particle order. Given the
//! particles' ids (the solver does), each cell's run of keys is then ordered by id
//! ([`order_cells_by`]), so the order depends only on which particles are present.
//!
//! Non-empty cells: choice made here, a sorted cell list instead of the paper's hash table.
//! The sorted keys hand us the list of non-empty cells in ascending code for free, and because
//! `x` is the least significant coordinate the three cells `(i−1..=i+1, j, k)` are consecutive
//! codes, so their particles form one contiguous range of the sorted order: each cell's 27
//! neighbour cells are 9 contiguous ranges ("rows"), found once per cell. A row's first and
//! last cells grow with the cell's code, so they are found by one binary search per chunk of
//! cells and then by walking forward (the binary search per cell and row cost a quarter of a
//! Fig 2 search at side 15).
//!
//! Each particle scans its 9 rows on its own (the whole stencil: every pair is tested from both
//! sides), skipping a corner row whose nearest edge is farther than `h`, in parallel chunks; the
//! rows come in ascending order, so its list is ascending without a sort. The test runs four
//! candidates at a time in SIMD lanes over the sorted positions stored one array per axis
//! (`write_within_lanes`). Measured on Fig 2's 15 000 random particles (2 threads, the two
//! builds run in turn, median of 1 000 searches): against the former half stencil (each pair
//! tested once, then a sequential transpose for the earlier neighbours), 91 ms against 347 ms
//! at side 2 and 2.1-2.2 ms against 2.8-3.2 ms at side 15; the transpose's two extra half
//! lists are gone as well (a 107 200-particle dam break peaks at 83 MB instead of 103 MB).
//!
//! What it does not do: move the caller's particles. It keeps a sorted copy of the positions;
//! the solver applies [`CellIndex::order`] to its particles (`Particles::permute`), after which
//! the next step's keys are already nearly sorted and the copy is skipped when the order is the
//! identity.

use super::radix_sort::RadixSorter;
use super::{
    bits_above, write_within_lanes, CellGrid, NeighbourError, NeighbourLists, LANE_PADDING,
};
use crate::geometry::Vec3;
use crate::particles::ParticleId;
use rayon::prelude::*;

/// Rows of neighbour cells: `(dj, dk)` in {−1, 0, 1}².
const ROWS: usize = 9;

/// Non-empty cells per parallel task of [`CellIndex::neighbour_rows`].
const ROW_CHUNK: usize = 512;

/// The row of the cell itself, `(dj, dk) = (0, 0)`.
const OWN_ROW: usize = 4;

/// 9 contiguous particle ranges `(start, end)` of the sorted order: a cell's 27 neighbour
/// cells as rows of cells `(i−1..=i+1, j + dj, k + dk)` (see [`CellIndex::neighbour_rows`]).
type CellRows = [(u32, u32); ROWS];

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
    /// The positions in the sorted order, one array per axis (for the lanes of
    /// [`write_within_lanes`]).
    sorted_x: Vec<f64>,
    sorted_y: Vec<f64>,
    sorted_z: Vec<f64>,
    /// Codes `i + 2^J j + 2^(J+K) k` of the non-empty cells, ascending.
    cell_codes: Vec<u64>,
    /// `cell_start[c]..cell_start[c + 1]`: the sorted particles of cell `c`.
    cell_start: Vec<u32>,
    /// The non-empty cell of each sorted particle.
    cell_of: Vec<u32>,
    cell_rows: Vec<CellRows>,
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
            sorted_x: Vec::new(),
            sorted_y: Vec::new(),
            sorted_z: Vec::new(),
            cell_codes: Vec::new(),
            cell_start: Vec::new(),
            cell_of: Vec::new(),
            cell_rows: Vec::new(),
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

    /// The sort of [`build`](Self::build) alone: the keys sorted and the new order
    /// ([`order`](Self::order)), without the lists.
    pub fn sort(&mut self, positions: &[Vec3], ids: Option<&[ParticleId]>) {
        let shift = self.particle_bits;
        let mask = (1u64 << shift) - 1;
        let mut keys = std::mem::take(&mut self.keys);
        keys.resize(positions.len(), 0);
        let this = &*self;
        keys.par_iter_mut()
            .zip(positions.par_iter())
            .enumerate()
            .for_each(|(index, (key, x))| {
                *key = index as u64 | this.code(this.grid.cell(x)) << shift;
            });
        self.sorter.sort(&mut keys, shift + self.cell_bits());
        if let Some(ids) = ids {
            order_cells_by(&mut keys, shift, ids);
        }
        self.keys = keys;

        self.order.clear();
        self.order
            .extend(self.keys.iter().map(|&k| (k & mask) as u32));
        self.identity = self.order.iter().enumerate().all(|(i, &o)| i as u32 == o);
    }

    /// The lists of `positions`; with `ids`, the particles of a cell are ordered by id
    /// instead of by index (see [`order_cells_by`]).
    pub fn build(
        &mut self,
        positions: &[Vec3],
        ids: Option<&[ParticleId]>,
        lists: &mut NeighbourLists,
    ) {
        self.sort(positions, ids);
        let n = positions.len();
        let shift = self.particle_bits;

        let order = &self.order;
        for (a, axis) in [&mut self.sorted_x, &mut self.sorted_y, &mut self.sorted_z]
            .into_iter()
            .enumerate()
        {
            axis.clear();
            axis.extend(order.iter().map(|&o| positions[o as usize][a]));
            // Far from any particle: the lanes past the last one never pass the test.
            axis.extend([f64::INFINITY; LANE_PADDING]);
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

        self.cell_rows.resize(self.cell_codes.len(), [(0, 0); ROWS]);
        let mut rows = std::mem::take(&mut self.cell_rows);
        let this = &*self;
        rows.par_chunks_mut(ROW_CHUNK)
            .enumerate()
            .for_each(|(c, rows)| this.neighbour_rows(c * ROW_CHUNK, rows));
        self.cell_rows = rows;

        let sorted = (&self.sorted_x[..], &self.sorted_y[..], &self.sorted_z[..]);
        let h2 = self.grid.support_radius_sq;
        let cell_of = &self.cell_of;
        let cell_rows = &self.cell_rows;
        let grid = &self.grid;
        let h = 1.0 / grid.inverse_cell;
        // The whole stencil, each particle on its own: the 9 rows in ascending order, so the
        // list comes out ascending; p itself is cut out of its own row.
        lists.fill(n, |p, chunk| {
            let x = Vec3::new(sorted.0[p], sorted.1[p], sorted.2[p]);
            // Distances from x to the faces of its cell across y and z: a row (j ± 1, k ± 1)
            // whose nearest edge is farther than h holds no neighbour.
            let fy = (x.y - grid.origin.y) * grid.inverse_cell;
            let fz = (x.z - grid.origin.z) * grid.inverse_cell;
            let (ly, lz) = ((fy - fy.floor()) * h, (fz - fz.floor()) * h);
            let gaps_y = [ly * ly, 0.0, (h - ly) * (h - ly)];
            let gaps_z = [lz * lz, 0.0, (h - lz) * (h - lz)];
            let rows = &cell_rows[cell_of[p] as usize];
            // The ranges worth scanning, then one resize of the output for all their candidates.
            let mut active = [(0u32, 0u32); ROWS + 1];
            let (mut count, mut total) = (0, 0);
            let p32 = p as u32;
            for (r, &(start, end)) in rows.iter().enumerate() {
                let (dj, dk) = (r % 3, r / 3);
                if start >= end || gaps_z[dk] + gaps_y[dj] >= h2 {
                    continue;
                }
                let pieces = if r == OWN_ROW {
                    [(start, p32), (p32 + 1, end)]
                } else {
                    [(start, end), (end, end)]
                };
                for (a, b) in pieces {
                    if a < b {
                        active[count] = (a, b);
                        count += 1;
                        total += (b - a) as usize;
                    }
                }
            }
            chunk.candidates += total as u64;
            let base = chunk.indices.len();
            chunk.reserve(total + LANE_PADDING);
            chunk.indices.resize(base + total + LANE_PADDING, 0);
            let mut written = 0;
            for &range in &active[..count] {
                written +=
                    write_within_lanes(&x, sorted, range, h2, &mut chunk.indices[base + written..]);
            }
            chunk.indices.truncate(base + written);
        });
    }

    /// The 9 particle ranges of the neighbour cells of the non-empty cells `first..first +
    /// rows.len()`: for each, the rows of cells `(i−1..=i+1, j + dj, k + dk)` in ascending
    /// code, `(dj, dk)` from `(−1, −1)` to `(1, 1)` with `dj` fastest; empty beyond the grid.
    /// A row's first and last codes grow with the cell's, so each row's bounds are found by a
    /// binary search for the first cell of the chunk where the row is in the grid, then by
    /// walking forward.
    fn neighbour_rows(&self, first: usize, rows: &mut [CellRows]) {
        let x_mask = (1u64 << self.x_bits) - 1;
        let y_mask = (1u64 << self.y_bits) - 1;
        let largest = self.grid.largest();
        let codes = &self.cell_codes;
        // Per row slot: its bounds for the last cell where the row was inside the grid (None
        // until then: a binary search, not a walk from the start of the cell list).
        let mut cursors: [Option<(usize, usize)>; ROWS] = [None; ROWS];
        for (cell, out) in (first..).zip(rows.iter_mut()) {
            let code = codes[cell];
            let i = (code & x_mask) as u32;
            let j = ((code >> self.x_bits) & y_mask) as u32;
            let k = (code >> (self.x_bits + self.y_bits)) as u32;
            for (slot, row) in out.iter_mut().enumerate() {
                let nj = (j + slot as u32 % 3).wrapping_sub(1);
                let nk = (k + slot as u32 / 3).wrapping_sub(1);
                if nj > largest[1] || nk > largest[2] {
                    *row = (0, 0); // wrapped below 0 or beyond the grid
                    continue;
                }
                let low = self.code([i.saturating_sub(1), nj, nk]);
                let high = self.code([(i + 1).min(largest[0]), nj, nk]);
                let (lo, hi) = match cursors[slot] {
                    None => (
                        codes.partition_point(|&c| c < low),
                        codes.partition_point(|&c| c <= high),
                    ),
                    Some((mut lo, hi)) => {
                        while lo < codes.len() && codes[lo] < low {
                            lo += 1;
                        }
                        let mut hi = hi.max(lo);
                        while hi < codes.len() && codes[hi] <= high {
                            hi += 1;
                        }
                        (lo, hi)
                    }
                };
                cursors[slot] = Some((lo, hi));
                *row = (self.cell_start[lo], self.cell_start[hi]);
            }
        }
    }
}

/// Orders the particles of each cell (each run of equal cell code in the sorted `keys`) by
/// their id, in place. Why: the radix sort keeps the previous order within a cell, which
/// depends on the history of the array; by id, the order of a cell's particles (and so every
/// neighbour list's order, and every sum over it) depends only on which particles are there.
/// A process that holds part of the fluid (one rank of a distributed run, with its halo)
/// then sums each of its particles' neighbours in the same order as one process holding all
/// of it, and gets the same bits. Cells hold a handful of particles, mostly already in order
/// from the last step: an insertion sort.
fn order_cells_by(keys: &mut [u64], shift: u32, ids: &[ParticleId]) {
    let mask = (1u64 << shift) - 1;
    let id = |key: u64| ids[(key & mask) as usize];
    keys.par_chunk_by_mut(|a, b| a >> shift == b >> shift)
        .for_each(|cell| {
            for i in 1..cell.len() {
                let key = cell[i];
                let mut j = i;
                while j > 0 && id(cell[j - 1]) > id(key) {
                    cell[j] = cell[j - 1];
                    j -= 1;
                }
                cell[j] = key;
            }
        });
}

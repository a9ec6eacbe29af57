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
//! per particle) with two binary searches each. Walking the ranges in ascending `(k, j)` visits
//! candidates in ascending sorted index, so the lists come out ordered without sorting.
//!
//! What it does not do: move the caller's particles. It keeps a sorted copy of the positions;
//! the solver applies [`CellIndex::order`] to its particles (`Particles::permute`), after which
//! the next step's keys are already nearly sorted and the copy is skipped when the order is the
//! identity.

use super::radix_sort::RadixSorter;
use super::{bits_above, CellGrid, NeighbourError, NeighbourLists};
use crate::geometry::Vec3;
use rayon::prelude::*;

/// 9 contiguous particle ranges `(start, end)` of the sorted order: a cell's 27 neighbours.
type CellRows = [(u32, u32); 9];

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

        self.cell_rows.resize(self.cell_codes.len(), [(0, 0); 9]);
        let mut rows = std::mem::take(&mut self.cell_rows);
        let this = &*self;
        rows.par_iter_mut()
            .zip(this.cell_codes.par_iter())
            .for_each(|(rows, &code)| *rows = this.neighbour_rows(code));
        self.cell_rows = rows;

        let sorted: &[Vec3] = if self.identity {
            positions
        } else {
            &self.sorted_positions
        };
        let h2 = self.grid.support_radius_sq;
        let cell_of = &self.cell_of;
        let cell_rows = &self.cell_rows;
        lists.fill(n, |p, chunk| {
            let x = sorted[p];
            for &(start, end) in &cell_rows[cell_of[p] as usize] {
                chunk.candidates += (end - start) as u64;
                for q in start..end {
                    if (x - sorted[q as usize]).norm_squared() < h2 && q as usize != p {
                        chunk.indices.push(q);
                    }
                }
            }
        });
    }

    /// The 9 particle ranges of the neighbour cells of the cell with `code`.
    fn neighbour_rows(&self, code: u64) -> CellRows {
        let x_mask = (1u64 << self.x_bits) - 1;
        let y_mask = (1u64 << self.y_bits) - 1;
        let i = (code & x_mask) as u32;
        let j = ((code >> self.x_bits) & y_mask) as u32;
        let k = (code >> (self.x_bits + self.y_bits)) as u32;
        let largest = self.grid.largest();
        let mut rows = [(0u32, 0u32); 9];
        let mut r = 0;
        for nk in k.saturating_sub(1)..=(k + 1).min(largest[2]) {
            for nj in j.saturating_sub(1)..=(j + 1).min(largest[1]) {
                let low = self.code([i.saturating_sub(1), nj, nk]);
                let high = self.code([(i + 1).min(largest[0]), nj, nk]);
                let first = self.cell_codes.partition_point(|&c| c < low);
                let last = self.cell_codes.partition_point(|&c| c <= high);
                rows[r] = (self.cell_start[first], self.cell_start[last]);
                r += 1;
            }
        }
        rows
    }
}

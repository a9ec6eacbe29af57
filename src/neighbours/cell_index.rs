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
//! Each cell's 9 rows are copied once into a per-thread [`Gathered`] stencil (coordinates in
//! f32, relative to the cell's first particle), and each particle of the cell tests all of it
//! (the whole stencil: every pair is tested from both sides), 8 candidates at a time in SIMD
//! lanes, branch-free. The f32 test decides only the clear cases: a pair within a relative
//! `F32_MARGIN` of `h²` is decided again in f64 on the sorted positions, so the lists are
//! exactly those of the f64 test `|x_i − x_j|² < h²` (a test places pairs at `h(1 ± 1e-12)`).
//! Particles outside the domain are clamped into its boundary cells, where candidates may be
//! far apart: a cell next to the grid's faces whose candidates reach beyond `4h` of its origin
//! tests all of them in f64.
//! The rows come in ascending order, so a list is ascending without a sort.
//!
//! The sort: the radix sort below `PARALLEL_SORT_MIN` keys, rayon's parallel sort above it
//! (the keys are unique, so both give the same order); ordering, the gather of the sorted
//! positions, the cell list and each particle's cell are parallel passes.
//!
//! Measured (2 threads, in process, the former per-row scan and this one run in turn): Fig 2's
//! 15 000 random particles at side 15, median 2.1 ms → 1.45-1.55 ms; one million particles in
//! cell order (jittered, 33 neighbours each) 137 ms → 108 ms, 7.3 → 9.2 M particles/s. The
//! per-row scan tested 11 % fewer candidates (it skipped far corner rows) but its ragged row
//! ends were mispredicted branches that cost more than the tests saved. At a million particles
//! the fill is 85 % of the time, the sort 10 %.
//!
//! What it does not do: move the caller's particles. It keeps a sorted copy of the positions;
//! the solver applies [`CellIndex::order`] to its particles (`Particles::permute`), after which
//! the next step's keys are already nearly sorted and the copy is skipped when the order is the
//! identity.

use super::radix_sort::RadixSorter;
use super::{bits_above, CellGrid, NeighbourError, NeighbourLists};
use crate::geometry::Vec3;
use crate::particles::ParticleId;
use rayon::prelude::*;

/// Rows of neighbour cells: `(dj, dk)` in {−1, 0, 1}².
const ROWS: usize = 9;

/// Non-empty cells per parallel task of [`CellIndex::neighbour_rows`].
const ROW_CHUNK: usize = 512;

/// Keys from which the parallel sort is used rather than the radix sort (see
/// [`CellIndex::sort`]).
const PARALLEL_SORT_MIN: usize = 1 << 16;

/// Particles per parallel task of the cell of each particle.
const CELL_OF_CHUNK: usize = 1 << 14;

/// The row of the cell itself, `(dj, dk) = (0, 0)`.
const OWN_ROW: usize = 4;

/// 9 contiguous particle ranges `(start, end)` of the sorted order: a cell's 27 neighbour
/// cells as rows of cells `(i−1..=i+1, j + dj, k + dk)` (see [`CellIndex::neighbour_rows`]).
type CellRows = [(u32, u32); ROWS];

/// The candidates of one cell's 27 neighbour cells, copied out of the sorted positions into
/// contiguous arrays: every particle of the cell then runs one branch-free lane loop over the
/// same candidates, instead of one loop per row with its own ragged end (measured on Fig 2 at
/// side 15: the rows' loop ends and the skipped corner rows were mispredicted branches that
/// cost more than the pair tests). A cell holds a handful of particles and its candidates
/// cost about one particle's test to copy. One per worker thread, grown to the largest stencil
/// met and then reused: the hot loop allocates nothing.
#[derive(Default)]
struct Gathered {
    /// The non-empty cell gathered (`u32::MAX`: none yet).
    cell: u32,
    /// Sorted index `p` of a particle of the cell is at `p + own_shift` in the arrays.
    own_shift: isize,
    /// Where the f32 coordinates are measured from: the cell's first particle.
    origin: Vec3,
    /// The candidates' positions from `origin` in f32, one array per axis, padded to a whole
    /// [`WORD`]: within `2√3 h` of it, so a coordinate is rounded by at most `2.1e-7 h`.
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    /// The sorted index of each candidate (ascending).
    index: Vec<u32>,
    /// Whether every candidate is to be tested in f64: a cell next to the grid's faces may
    /// hold particles outside the domain, clamped into its boundary cells, too far from
    /// `origin` for the f32 coordinates' bound below.
    exact_only: bool,
    /// As many as the candidates: one particle's neighbours, before they are copied to its
    /// list (a slot for every candidate keeps the exact test's write branch-free).
    slots: Vec<u32>,
}

/// Candidates whose test bits fill one `u64`: 8 blocks of [`LANES`].
const WORD: usize = 64;

/// f32 lanes of one test (`wide::f32x8`).
const LANES: usize = 8;

/// The f32 test is sure of a pair with `|x − y|² < (1 − F32_MARGIN) h²` (in) or not below
/// `(1 + F32_MARGIN) h²` (out): the f32 distance² of a pair near `h` is off by at most about
/// `3e-6 h²` (the coordinates' rounding above, through `2 |d| δ`, and the sum's), thirty
/// times below the margin. The pairs between (one in a few thousand) are tested exactly, in
/// f64.
const F32_MARGIN: f64 = 1e-4;

impl Gathered {
    /// Gathers the candidates of `cell`; `near_face`: the cell is within one cell of the
    /// grid's faces, so that clamped particles may be among its candidates (`h` the cell size).
    fn load(
        &mut self,
        cell: u32,
        near_face: bool,
        h: f64,
        rows: &CellRows,
        (xs, ys, zs): (&[f64], &[f64], &[f64]),
    ) {
        self.cell = cell;
        let (own, _) = rows[OWN_ROW];
        self.origin = Vec3::new(xs[own as usize], ys[own as usize], zs[own as usize]);
        let total: usize = rows
            .iter()
            .map(|&(start, end)| (end - start) as usize)
            .sum();
        let padded = total.next_multiple_of(WORD);
        // Far from any particle: the lanes past the last candidate never pass the test.
        for axis in [&mut self.xs, &mut self.ys, &mut self.zs] {
            axis.clear();
            axis.resize(padded, f32::INFINITY);
        }
        self.index.resize(total, 0);
        if self.slots.len() < total {
            self.slots.resize(total, 0);
        }
        let o = self.origin;
        let mut at = 0;
        for (r, &(start, end)) in rows.iter().enumerate() {
            if r == OWN_ROW {
                self.own_shift = at as isize - start as isize;
            }
            let (a, b) = (start as usize, end as usize);
            let to = at..at + (b - a);
            let source = xs[a..b]
                .iter()
                .zip(&ys[a..b])
                .zip(&zs[a..b])
                .zip(start..end);
            let target = self.xs[to.clone()].iter_mut().zip(&mut self.ys[to.clone()]);
            let target = target
                .zip(&mut self.zs[to.clone()])
                .zip(&mut self.index[to]);
            for ((((tx, ty), tz), ti), (((x, y), z), q)) in target.zip(source) {
                *tx = (x - o.x) as f32;
                *ty = (y - o.y) as f32;
                *tz = (z - o.z) as f32;
                *ti = q;
            }
            at += b - a;
        }
        // Unclamped candidates are within 2√3 h of the origin.
        let limit = (4.0 * h) as f32;
        let far = |axis: &[f32]| axis[..total].iter().any(|v| v.abs() > limit);
        self.exact_only = near_face && (far(&self.xs) || far(&self.ys) || far(&self.zs));
    }

    /// Writes to the front of `slots` (as long as the candidates) the sorted indices of the
    /// candidates closer than `h` to the cell's particle `p` (`|x_p − y_q|² < h²`, `h2` = h²),
    /// ascending, `p` itself left out, and returns how many.
    /// Eight candidates at a time in f32 SIMD lanes (`wide::f32x8`) with the margin of
    /// [`F32_MARGIN`], their test bits gathered 64 to a word; the set bits are then read off
    /// and tested exactly, as the other methods do (`(dx² + dy²) + dz²` in f64, nalgebra's
    /// `norm_squared`, on the sorted f64 positions), so all keep the same pairs. The lane loop
    /// has no data-dependent branch (one candidate in six is a neighbour: a branch would
    /// mispredict often) and the read-off one per word.
    #[inline(always)]
    fn push_neighbours(
        &self,
        p: usize,
        (xs, ys, zs): (&[f64], &[f64], &[f64]),
        h2: f64,
        slots: &mut [u32],
    ) -> usize {
        use wide::f32x8;
        let mut written = 0;
        let x = Vec3::new(xs[p], ys[p], zs[p]);
        let from = x - self.origin;
        let (px, py, pz) = (
            f32x8::splat(from.x as f32),
            f32x8::splat(from.y as f32),
            f32x8::splat(from.z as f32),
        );
        // Exact only: no candidate is sure, every one but the padding's is doubtful.
        let (inside, outside) = if self.exact_only {
            (f32x8::splat(-1.0), f32x8::splat(f32::INFINITY))
        } else {
            (
                f32x8::splat((h2 * (1.0 - F32_MARGIN)) as f32),
                f32x8::splat((h2 * (1.0 + F32_MARGIN)) as f32),
            )
        };
        let own = p.wrapping_add_signed(self.own_shift);
        let words = self.xs.chunks_exact(WORD).zip(self.ys.chunks_exact(WORD));
        for (w, ((wx, wy), wz)) in words.zip(self.zs.chunks_exact(WORD)).enumerate() {
            // Per candidate, a bit in `sure` if the f32 distance puts it surely within h, in
            // `maybe` if it may be.
            let (mut sure, mut maybe) = (0u64, 0u64);
            let blocks = wx.chunks_exact(LANES).zip(wy.chunks_exact(LANES));
            for (b, ((bx, by), bz)) in blocks.zip(wz.chunks_exact(LANES)).enumerate() {
                let lanes =
                    |v: &[f32]| f32x8::new([v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]]);
                let (dx, dy, dz) = (px - lanes(bx), py - lanes(by), pz - lanes(bz));
                let d2 = dx * dx + dy * dy + dz * dz;
                sure |= (d2.simd_lt(inside).to_bitmask() as u64 & 255) << (8 * b);
                maybe |= (d2.simd_lt(outside).to_bitmask() as u64 & 255) << (8 * b);
            }
            let base = w * WORD;
            // Branch-free: the particle's own bit cleared when it is in this word.
            let lane = own.wrapping_sub(base);
            let own_bit = ((lane < WORD) as u64) << (lane % WORD);
            let mut bits = sure & !own_bit;
            // The few within the margin of h: the exact test, in f64.
            let mut doubtful = maybe & !sure & !own_bit;
            while doubtful != 0 {
                let bit = doubtful & doubtful.wrapping_neg();
                let q = self.index[base + bit.trailing_zeros() as usize] as usize;
                let y = Vec3::new(xs[q], ys[q], zs[q]);
                if (x - y).norm_squared() < h2 {
                    bits |= bit;
                }
                doubtful &= doubtful - 1;
            }
            while bits != 0 {
                slots[written] = self.index[base + bits.trailing_zeros() as usize];
                written += 1;
                bits &= bits - 1;
            }
        }
        written
    }
}

thread_local! {
    static GATHERED: std::cell::RefCell<Gathered> = std::cell::RefCell::new(Gathered::default());
}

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
    /// The positions in the sorted order, one array per axis (what [`Gathered`] copies).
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

    /// The cell coordinates of a code (the inverse of [`code`](Self::code)).
    #[inline]
    fn coordinates(&self, code: u64) -> [u32; 3] {
        let x_mask = (1u64 << self.x_bits) - 1;
        let y_mask = (1u64 << self.y_bits) - 1;
        [
            (code & x_mask) as u32,
            ((code >> self.x_bits) & y_mask) as u32,
            (code >> (self.x_bits + self.y_bits)) as u32,
        ]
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
        // The keys are unique (the index is in them), so any sort gives the one ascending
        // order. Measured (2 threads): on a step's nearly sorted keys (1 M particles moved by
        // 0.02 h from cell order) rayon's parallel pattern-defeating quicksort takes 10.6 ms
        // against the sequential radix sort's 21.2 ms; on Fig 2's 15 000 keys in random order
        // the radix sort 0.16 ms against 0.24 ms.
        if keys.len() < PARALLEL_SORT_MIN {
            self.sorter.sort(&mut keys, shift + self.cell_bits());
        } else {
            keys.par_sort_unstable();
        }
        if let Some(ids) = ids {
            order_cells_by(&mut keys, shift, ids);
        }
        self.keys = keys;

        self.order.clear();
        self.order
            .par_extend(self.keys.par_iter().map(|&k| (k & mask) as u32));
        self.identity = self
            .order
            .par_iter()
            .enumerate()
            .all(|(i, &o)| i as u32 == o);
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

        for axis in [&mut self.sorted_x, &mut self.sorted_y, &mut self.sorted_z] {
            axis.resize(n, 0.0);
        }
        let sorted = self.sorted_x.par_iter_mut().zip(&mut self.sorted_y);
        sorted
            .zip(&mut self.sorted_z)
            .zip(&self.order)
            .for_each(|(((x, y), z), &o)| {
                let position = &positions[o as usize];
                (*x, *y, *z) = (position.x, position.y, position.z);
            });

        // Runs of equal cell code in the sorted keys are the non-empty cells.
        let keys = &self.keys;
        let starts_cell = |p: usize| p == 0 || keys[p] >> shift != keys[p - 1] >> shift;
        self.cell_start.clear();
        self.cell_start.par_extend(
            (0..n)
                .into_par_iter()
                .filter(|&p| starts_cell(p))
                .map(|p| p as u32),
        );
        self.cell_codes.clear();
        self.cell_codes.par_extend(
            self.cell_start
                .par_iter()
                .map(|&p| keys[p as usize] >> shift),
        );
        let cell_start = &self.cell_start;
        self.cell_of.resize(n, 0);
        self.cell_of
            .par_chunks_mut(CELL_OF_CHUNK)
            .enumerate()
            .for_each(|(c, cells)| {
                let first = c * CELL_OF_CHUNK;
                // The cell of the chunk's first particle, then one more at each cell start.
                let mut cell = cell_start.partition_point(|&s| (s as usize) < first) as u32;
                for (p, out) in (first..).zip(cells) {
                    cell += starts_cell(p) as u32;
                    *out = cell - 1;
                }
            });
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
        let h = h2.sqrt();
        let this = &*self;
        let cell_of = &self.cell_of;
        let cell_rows = &self.cell_rows;
        // The whole stencil, each particle on its own, against its cell's gathered candidates:
        // the 9 rows in ascending order, so the list comes out ascending; p itself is left out.
        lists.fill_chunks(n, |particles, chunk| {
            GATHERED.with_borrow_mut(|gathered| {
                gathered.cell = u32::MAX;
                for p in particles {
                    let cell = cell_of[p];
                    if gathered.cell != cell {
                        let near_face = this.near_face(cell as usize);
                        gathered.load(cell, near_face, h, &cell_rows[cell as usize], sorted);
                    }
                    let candidates = gathered.index.len();
                    chunk.candidates += candidates as u64;
                    let mut slots = std::mem::take(&mut gathered.slots);
                    let written = gathered.push_neighbours(p, sorted, h2, &mut slots);
                    chunk.reserve(written);
                    chunk.indices.extend_from_slice(&slots[..written]);
                    gathered.slots = slots;
                    chunk.close_row();
                }
            })
        });
    }

    /// Whether non-empty cell `cell` is within one cell of the grid's faces.
    fn near_face(&self, cell: usize) -> bool {
        let c = self.coordinates(self.cell_codes[cell]);
        let largest = self.grid.largest();
        (0..3).any(|a| c[a] <= 1 || c[a] + 1 >= largest[a])
    }

    /// The 9 particle ranges of the neighbour cells of the non-empty cells `first..first +
    /// rows.len()`: for each, the rows of cells `(i−1..=i+1, j + dj, k + dk)` in ascending
    /// code, `(dj, dk)` from `(−1, −1)` to `(1, 1)` with `dj` fastest; empty beyond the grid.
    /// A row's first and last codes grow with the cell's, so each row's bounds are found by a
    /// binary search for the first cell of the chunk where the row is in the grid, then by
    /// walking forward.
    fn neighbour_rows(&self, first: usize, rows: &mut [CellRows]) {
        let largest = self.grid.largest();
        let codes = &self.cell_codes;
        // Per row slot: its bounds for the last cell where the row was inside the grid (None
        // until then: a binary search, not a walk from the start of the cell list).
        let mut cursors: [Option<(usize, usize)>; ROWS] = [None; ROWS];
        for (cell, out) in (first..).zip(rows.iter_mut()) {
            let [i, j, k] = self.coordinates(codes[cell]);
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

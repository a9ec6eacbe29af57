//! Fixed-radius neighbour search: for every particle, the particles closer than the support
//! radius `h` (METHOD.md section 2).
//!
//! What it does: four interchangeable methods, chosen by [`NeighbourMethod`], all returning the
//! same [`NeighbourLists`]:
//! - [`NeighbourMethod::CellIndex`] (the paper's method, `cell_index.rs`): 64-bit keys
//!   `n + 2^I i + 2^(I+J) j + 2^(I+J+K) k`, LSD radix sort, particles reordered into cell order;
//! - [`NeighbourMethod::SpatialHash`] (`spatial_hash.rs`): cells addressed through a hash table
//!   (Teschner et al. 2003);
//! - [`NeighbourMethod::UniformGrid`] (`uniform_grid.rs`): a dense array of cells over the domain;
//! - [`NeighbourMethod::AllPairs`] (`all_pairs.rs`): the brute-force O(N²) reference.
//!
//! Cells are cubes of side `h` anchored at the domain's minimum corner, so a particle's
//! neighbours lie in its cell and the 26 around it. Particles outside the domain are counted in
//! the nearest boundary cell (clamping is monotone and moves cell indices by at most what the
//! positions moved, so no neighbour is lost; such cells are just fuller).
//!
//! Determinism: every list is in ascending neighbour index and excludes the particle itself;
//! the lists are built in parallel in fixed chunks of [`CHUNK`] particles, so they are the
//! same whatever the thread count. The pair test is the same expression `|x_i − x_j|² < h²` in
//! every method, so all four give identical sets.
//!
//! What it does not do: reorder the caller's particles. The cell-index method sorts its own copy
//! of the positions and reports the order ([`NeighbourSearch::order`]); its lists index that
//! sorted order, and the solver permutes the particles accordingly.

mod all_pairs;
mod cell_index;
pub mod radix_sort;
mod spatial_hash;
mod uniform_grid;

use crate::cli::{Classify, ExitKind};
use crate::geometry::Vec3;
use crate::particles::ParticleId;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Particles per chunk of the neighbour lists (a power of two: the chunk of particle `i` is
/// `i >> CHUNK_SHIFT`).
pub const CHUNK: usize = 1 << CHUNK_SHIFT;
const CHUNK_SHIFT: usize = 8;

/// Cells in a dense uniform grid above which [`NeighbourMethod::UniformGrid`] refuses the domain
/// (2²⁷ cells are 512 MiB of u32 cell starts; a city at a fine `h` needs another method).
pub const MAX_GRID_CELLS: u64 = 1 << 27;

/// Which neighbour search the solver uses (scene names in parentheses).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum NeighbourMethod {
    /// Sorted 64-bit cell keys (`"cell-index"`), the default.
    #[serde(rename = "cell-index")]
    CellIndex,
    /// Hashed cells (`"hash"`).
    #[serde(rename = "hash")]
    SpatialHash,
    /// Dense grid of cells (`"grid"`).
    #[serde(rename = "grid")]
    UniformGrid,
    /// Brute force (`"all-pairs"`), O(N²): a reference for small cases.
    #[serde(rename = "all-pairs")]
    AllPairs,
}

impl NeighbourMethod {
    pub const ALL: [NeighbourMethod; 4] = [
        NeighbourMethod::CellIndex,
        NeighbourMethod::SpatialHash,
        NeighbourMethod::UniformGrid,
        NeighbourMethod::AllPairs,
    ];

    /// The scene name.
    pub fn name(self) -> &'static str {
        match self {
            NeighbourMethod::CellIndex => "cell-index",
            NeighbourMethod::SpatialHash => "hash",
            NeighbourMethod::UniformGrid => "grid",
            NeighbourMethod::AllPairs => "all-pairs",
        }
    }
}

/// Why a neighbour search cannot be set up.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum NeighbourError {
    #[error(
        "cell-index keys do not fit in 64 bits: domain {size_x} × {size_y} × {size_z} m at support \
         radius {support_radius} m needs {cell_bits} bits of cell coordinates and {particles} \
         particles need {particle_bits}; use a smaller domain, a larger support radius or fewer \
         particles"
    )]
    KeyBudget {
        size_x: f64,
        size_y: f64,
        size_z: f64,
        support_radius: f64,
        particles: usize,
        cell_bits: u32,
        particle_bits: u32,
    },
    #[error(
        "uniform grid too large: domain {size_x} × {size_y} × {size_z} m at support radius \
         {support_radius} m needs {cells} cells, more than {max}; use method \"cell-index\" or \
         \"hash\""
    )]
    GridTooLarge {
        size_x: f64,
        size_y: f64,
        size_z: f64,
        support_radius: f64,
        cells: u64,
        max: u64,
    },
    #[error("{particles} particles exceed the 2^32 − 1 that neighbour indices (u32) can address")]
    TooManyParticles { particles: usize },
    #[error("support radius: expected a positive finite length in m, got {0}")]
    BadSupportRadius(f64),
    #[error("domain: expected min < max on every axis, got min {min:?} max {max:?}")]
    BadDomain { min: [f64; 3], max: [f64; 3] },
}

impl Classify for NeighbourError {
    fn exit_kind(&self) -> ExitKind {
        ExitKind::BadInput
    }
}

/// One chunk of the lists: compressed rows for [`CHUNK`] consecutive particles.
#[derive(Clone, Debug, Default)]
pub struct ListChunk {
    /// `offsets[l]..offsets[l + 1]` indexes `indices` for the chunk's `l`-th particle.
    offsets: Vec<u32>,
    indices: Vec<u32>,
    /// Pair tests made for this chunk (candidates), for the pair ratio of the benchmark.
    candidates: u64,
}

impl ListChunk {
    fn clear(&mut self) {
        self.offsets.clear();
        self.offsets.push(0);
        self.indices.clear();
        self.candidates = 0;
    }
    /// Room for `additional` more indices, grown by an eighth of the capacity rather than
    /// doubled: the lists are reused from step to step, so whatever capacity a chunk reaches is
    /// held for the whole run, and doubling left up to half of it (a third of the lists' bytes
    /// on average) unused.
    fn reserve(&mut self, additional: usize) {
        if self.indices.len() + additional > self.indices.capacity() {
            let slack = self.indices.capacity() / 8;
            self.indices.reserve_exact(additional + slack);
        }
    }
    fn close_row(&mut self) {
        self.offsets.push(self.indices.len() as u32);
    }
}

/// Neighbour lists of every particle: chunked compressed rows (CSR per chunk of [`CHUNK`]
/// particles, so chunks are filled in parallel without a copy). Buffers are reused.
#[derive(Clone, Debug, Default)]
pub struct NeighbourLists {
    len: usize,
    chunks: Vec<ListChunk>,
}

impl NeighbourLists {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The neighbours of particle `i`, ascending, without `i` itself.
    #[inline]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        let chunk = &self.chunks[i >> CHUNK_SHIFT];
        let l = i & (CHUNK - 1);
        &chunk.indices[chunk.offsets[l] as usize..chunk.offsets[l + 1] as usize]
    }

    /// Where particle `i`'s row sits: its chunk (particles `chunk · CHUNK ..`), and the range
    /// of the chunk's pairs it spans (for values kept per pair beside the lists).
    #[inline]
    pub fn row_range(&self, i: usize) -> (usize, std::ops::Range<usize>) {
        let c = i >> CHUNK_SHIFT;
        let chunk = &self.chunks[c];
        let l = i & (CHUNK - 1);
        (c, chunk.offsets[l] as usize..chunk.offsets[l + 1] as usize)
    }

    /// Ordered pairs (i, j), i ≠ j, closer than `h`: twice the unordered pairs.
    pub fn pair_count(&self) -> usize {
        self.chunks[..self.len.div_ceil(CHUNK)]
            .iter()
            .map(|c| c.indices.len())
            .sum()
    }

    /// Ordered pairs the method tested (its candidates, including `i` itself).
    pub fn candidate_count(&self) -> u64 {
        self.chunks[..self.len.div_ceil(CHUNK)]
            .iter()
            .map(|c| c.candidates)
            .sum()
    }

    /// Fills the lists in parallel, chunk by chunk: `row(i, chunk)` pushes the neighbours of
    /// particle `i` onto `chunk.indices` (ascending) and adds its pair tests to
    /// `chunk.candidates`.
    fn fill(&mut self, n: usize, row: impl Fn(usize, &mut ListChunk) + Sync) {
        self.fill_chunks(n, |particles, chunk| {
            for i in particles {
                row(i, chunk);
                chunk.close_row();
            }
        });
    }

    /// [`fill`](Self::fill) a chunk at a time: `rows(particles, chunk)` pushes the neighbours
    /// of each particle of the range in turn, closing its row ([`ListChunk::close_row`]), so
    /// it can keep what consecutive particles share (the cell-index method's gathered
    /// candidates of a cell).
    fn fill_chunks(&mut self, n: usize, rows: impl Fn(Range<usize>, &mut ListChunk) + Sync) {
        self.len = n;
        let chunks = n.div_ceil(CHUNK);
        if self.chunks.len() < chunks {
            self.chunks.resize_with(chunks, ListChunk::default);
        }
        self.chunks[..chunks]
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, chunk)| {
                chunk.clear();
                rows(c * CHUNK..((c + 1) * CHUNK).min(n), chunk);
            });
    }
}

/// Stable counting sort of particles by bucket (a grid cell or a hash bucket): `start` gets the
/// `buckets + 1` offsets into `order`, `order` the particle indices bucket by bucket (ascending
/// within a bucket, so neighbour lists come out in a defined order), and `sorted_positions` the
/// positions in that order (contiguous memory for the neighbour loop). Buffers are reused.
pub(crate) fn counting_sort(
    bucket_of: &[u32],
    buckets: usize,
    positions: &[Vec3],
    start: &mut Vec<u32>,
    order: &mut Vec<u32>,
    sorted_positions: &mut Vec<Vec3>,
) {
    start.clear();
    start.resize(buckets + 1, 0);
    for &b in bucket_of {
        start[b as usize + 1] += 1;
    }
    for b in 0..buckets {
        start[b + 1] += start[b];
    }
    order.resize(bucket_of.len(), 0);
    // Scatter with a moving cursor per bucket, then restore the starts.
    for (p, &b) in bucket_of.iter().enumerate() {
        let slot = &mut start[b as usize];
        order[*slot as usize] = p as u32;
        *slot += 1;
    }
    for b in (1..=buckets).rev() {
        start[b] = start[b - 1];
    }
    start[0] = 0;
    sorted_positions.clear();
    sorted_positions.extend(order.iter().map(|&p| positions[p as usize]));
}

/// Appends to `out` the `ids[q]` of the `candidates[q]` closer than `h` to `x`, except
/// `exclude` (in candidate order: the caller sorts). Branch-free: only one in six candidates
/// of a cell search is a neighbour, so a branch would mispredict often.
#[inline(always)]
pub(crate) fn push_within_mapped(
    x: &Vec3,
    candidates: &[Vec3],
    ids: &[u32],
    exclude: u32,
    h2: f64,
    out: &mut Vec<u32>,
) {
    let base = out.len();
    out.resize(base + candidates.len(), 0);
    let slots = &mut out[base..];
    let mut written = 0;
    for (y, &id) in candidates.iter().zip(ids) {
        slots[written] = id;
        written += ((x - y).norm_squared() < h2 && id != exclude) as usize;
    }
    out.truncate(base + written);
}

/// Cubic cells of side `h` over the domain, anchored at its minimum corner.
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct CellGrid {
    pub origin: Vec3,
    pub inverse_cell: f64,
    /// Cells per axis, `⌊B/h⌋ + 1` (B the domain's extent).
    pub dims: [u32; 3],
    pub support_radius_sq: f64,
}

impl CellGrid {
    fn new(support_radius: f64, min: Vec3, max: Vec3) -> Result<Self, NeighbourError> {
        if !(support_radius > 0.0 && support_radius.is_finite()) {
            return Err(NeighbourError::BadSupportRadius(support_radius));
        }
        let extent = max - min;
        if !(0..3).all(|a| extent[a] > 0.0 && extent[a].is_finite()) {
            return Err(NeighbourError::BadDomain {
                min: min.into(),
                max: max.into(),
            });
        }
        let dim = |a: usize| {
            (extent[a] / support_radius)
                .floor()
                .min(u32::MAX as f64 - 1.0)
        };
        Ok(CellGrid {
            origin: min,
            inverse_cell: 1.0 / support_radius,
            dims: [dim(0) as u32 + 1, dim(1) as u32 + 1, dim(2) as u32 + 1],
            support_radius_sq: support_radius * support_radius,
        })
    }

    /// The cell of a position, clamped into the grid.
    #[inline]
    pub fn cell(&self, x: &Vec3) -> [u32; 3] {
        let mut c = [0u32; 3];
        for a in 0..3 {
            let f = ((x[a] - self.origin[a]) * self.inverse_cell).floor();
            // NaN and negatives go to 0 (the `as` cast saturates); beyond the last cell, clamp.
            c[a] = (f as u32).min(self.dims[a] - 1);
        }
        c
    }

    /// `⌊B/h⌋` on each axis: the largest cell coordinate.
    pub fn largest(&self) -> [u32; 3] {
        [self.dims[0] - 1, self.dims[1] - 1, self.dims[2] - 1]
    }
}

/// Bits needed so that `2^bits > value`.
pub(crate) fn bits_above(value: u64) -> u32 {
    64 - value.leading_zeros()
}

enum Method {
    CellIndex(Box<cell_index::CellIndex>),
    SpatialHash(spatial_hash::SpatialHash),
    UniformGrid(uniform_grid::UniformGrid),
    AllPairs,
}

/// A neighbour search with its reused buffers.
pub struct NeighbourSearch {
    method: Method,
    grid: CellGrid,
    domain_size: Vec3,
    lists: NeighbourLists,
}

impl NeighbourSearch {
    /// A search for support radius `h` over the domain box; checks what depends only on them
    /// (the dense grid's size; the cell-index bits of the cell coordinates).
    pub fn new(
        method: NeighbourMethod,
        support_radius: f64,
        domain_min: Vec3,
        domain_max: Vec3,
    ) -> Result<Self, NeighbourError> {
        let grid = CellGrid::new(support_radius, domain_min, domain_max)?;
        let domain_size = domain_max - domain_min;
        let too_large = |cells: u64| NeighbourError::GridTooLarge {
            size_x: domain_size.x,
            size_y: domain_size.y,
            size_z: domain_size.z,
            support_radius,
            cells,
            max: MAX_GRID_CELLS,
        };
        let method = match method {
            NeighbourMethod::CellIndex => {
                let search = cell_index::CellIndex::new(grid);
                // Even one particle needs one bit.
                search.check_budget(1, support_radius, domain_size)?;
                Method::CellIndex(Box::new(search))
            }
            NeighbourMethod::SpatialHash => {
                Method::SpatialHash(spatial_hash::SpatialHash::new(grid))
            }
            NeighbourMethod::UniformGrid => {
                let cells = grid.dims.iter().map(|&d| d as u64).product::<u64>();
                if cells > MAX_GRID_CELLS {
                    return Err(too_large(cells));
                }
                Method::UniformGrid(uniform_grid::UniformGrid::new(grid))
            }
            NeighbourMethod::AllPairs => Method::AllPairs,
        };
        Ok(NeighbourSearch {
            method,
            grid,
            domain_size,
            lists: NeighbourLists::default(),
        })
    }

    pub fn method(&self) -> NeighbourMethod {
        match self.method {
            Method::CellIndex(_) => NeighbourMethod::CellIndex,
            Method::SpatialHash(_) => NeighbourMethod::SpatialHash,
            Method::UniformGrid(_) => NeighbourMethod::UniformGrid,
            Method::AllPairs => NeighbourMethod::AllPairs,
        }
    }

    /// Fixes the capacity for up to `particles` particles (the cell-index key's `I` bits) and
    /// checks it fits.
    pub fn reserve(&mut self, particles: usize) -> Result<(), NeighbourError> {
        if particles > u32::MAX as usize {
            return Err(NeighbourError::TooManyParticles { particles });
        }
        if let Method::CellIndex(search) = &mut self.method {
            let h = 1.0 / self.grid.inverse_cell;
            search.check_budget(particles, h, self.domain_size)?;
            search.set_capacity(particles);
        }
        Ok(())
    }

    /// Builds the lists for `positions`. For the cell-index method the lists index the sorted
    /// order given by [`order`](Self::order). Fails only if the particle count exceeds what
    /// [`reserve`](Self::reserve) allowed (the cell-index key budget).
    pub fn build(&mut self, positions: &[Vec3]) -> Result<&NeighbourLists, NeighbourError> {
        self.build_ordered(positions, None)
    }

    /// [`build`](Self::build), with the cell-index method ordering the particles of a cell by
    /// their `ids` rather than by index: the order, and so the sums over the lists, then
    /// depend only on the particles present, not on the order they were given in (what a
    /// distributed run needs to give one process's bits). The other methods do not reorder.
    pub fn build_ordered(
        &mut self,
        positions: &[Vec3],
        ids: Option<&[ParticleId]>,
    ) -> Result<&NeighbourLists, NeighbourError> {
        if positions.len() > u32::MAX as usize {
            return Err(NeighbourError::TooManyParticles {
                particles: positions.len(),
            });
        }
        match &mut self.method {
            Method::CellIndex(search) => {
                if !search.fits(positions.len()) {
                    let h = 1.0 / self.grid.inverse_cell;
                    search.check_budget(positions.len(), h, self.domain_size)?;
                    search.set_capacity(positions.len());
                }
                search.build(positions, ids, &mut self.lists)
            }
            Method::SpatialHash(search) => search.build(positions, &mut self.lists),
            Method::UniformGrid(search) => search.build(positions, &mut self.lists),
            Method::AllPairs => {
                all_pairs::build(self.grid.support_radius_sq, positions, &mut self.lists)
            }
        }
        Ok(&self.lists)
    }

    /// After [`build`](Self::build): `Some(order)` if the lists index a reordering of the
    /// positions (new index `i` is old index `order[i]`), `None` if they index the positions as
    /// given. Only the cell-index method reorders, and only when the input was not already in
    /// cell order.
    pub fn order(&self) -> Option<&[u32]> {
        match &self.method {
            Method::CellIndex(search) => search.order(),
            _ => None,
        }
    }

    /// The order [`build_ordered`](Self::build_ordered) would give `positions` (new index
    /// `i` is old index `order[i]`; `None`: already in order), without building lists: how
    /// particles gathered from several processes are put back in one process's order. The
    /// cell-index method only (the others keep the given order: `None`).
    pub fn cell_order(
        &mut self,
        positions: &[Vec3],
        ids: &[ParticleId],
    ) -> Result<Option<&[u32]>, NeighbourError> {
        if let Method::CellIndex(search) = &mut self.method {
            if !search.fits(positions.len()) {
                let h = 1.0 / self.grid.inverse_cell;
                search.check_budget(positions.len(), h, self.domain_size)?;
                search.set_capacity(positions.len());
            }
            search.sort(positions, Some(ids));
        }
        Ok(self.order())
    }

    /// The lists of the last build.
    pub fn lists(&self) -> &NeighbourLists {
        &self.lists
    }
}

//! Spatial hashing neighbour search (METHOD.md section 2; Teschner et al. 2003).
//!
//! What it does: cells of side `h` are addressed through a hash table of `T` buckets instead of
//! a dense grid, `hash(i, j, k) = (i·73856093 xor j·19349663 xor k·83492791) mod T`, `T` a prime
//! ≥ 2N. A counting sort groups the particles by bucket (ascending within a bucket). A query
//! scans the buckets of its 27 neighbour cells (each bucket once: two cells may share one) and
//! keeps the particles closer than `h`, which also discards particles of other cells that
//! collided into the same bucket; each list is then sorted ascending.
//!
//! What it does not do: depend on the domain's size (memory is O(N)); cell coordinates are
//! still clamped to the domain box like the other methods, so the sets agree exactly.

use super::{push_within_mapped, CellGrid, NeighbourLists};
use crate::geometry::Vec3;
use rayon::prelude::*;

pub(crate) struct SpatialHash {
    grid: CellGrid,
    table_size: u64,
    bucket_of: Vec<u32>,
    bucket_start: Vec<u32>,
    by_bucket: Vec<u32>,
    by_bucket_positions: Vec<Vec3>,
}

/// The smallest prime ≥ `n` (trial division: called only when the particle count changes).
fn prime_at_least(n: u64) -> u64 {
    let is_prime = |m: u64| m >= 2 && (2..).take_while(|d| d * d <= m).all(|d| m % d != 0);
    (n.max(2)..).find(|&m| is_prime(m)).unwrap_or(n)
}

impl SpatialHash {
    pub fn new(grid: CellGrid) -> Self {
        SpatialHash {
            grid,
            table_size: 0,
            bucket_of: Vec::new(),
            bucket_start: Vec::new(),
            by_bucket: Vec::new(),
            by_bucket_positions: Vec::new(),
        }
    }

    #[inline]
    fn hash(&self, c: [u32; 3]) -> u32 {
        let h = (c[0] as u64).wrapping_mul(73_856_093)
            ^ (c[1] as u64).wrapping_mul(19_349_663)
            ^ (c[2] as u64).wrapping_mul(83_492_791);
        (h % self.table_size) as u32
    }

    pub fn build(&mut self, positions: &[Vec3], lists: &mut NeighbourLists) {
        let n = positions.len();
        let wanted = prime_at_least(2 * n as u64);
        if wanted != self.table_size {
            self.table_size = wanted;
        }
        let buckets = self.table_size as usize;
        let mut bucket_of = std::mem::take(&mut self.bucket_of);
        bucket_of.resize(n, 0);
        let this = &*self;
        bucket_of
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(b, x)| *b = this.hash(this.grid.cell(x)));
        self.bucket_of = bucket_of;

        super::counting_sort(
            &self.bucket_of,
            buckets,
            positions,
            &mut self.bucket_start,
            &mut self.by_bucket,
            &mut self.by_bucket_positions,
        );

        let this = &*self;
        let h2 = this.grid.support_radius_sq;
        let largest = this.grid.largest();
        lists.fill(n, |p, chunk| {
            let x = positions[p];
            let [i, j, k] = this.grid.cell(&x);
            let mut seen = [0u32; 27];
            let mut seen_count = 0;
            let first = chunk.indices.len();
            for nk in k.saturating_sub(1)..=(k + 1).min(largest[2]) {
                for nj in j.saturating_sub(1)..=(j + 1).min(largest[1]) {
                    for ni in i.saturating_sub(1)..=(i + 1).min(largest[0]) {
                        let bucket = this.hash([ni, nj, nk]);
                        if seen[..seen_count].contains(&bucket) {
                            continue;
                        }
                        seen[seen_count] = bucket;
                        seen_count += 1;
                        let start = this.bucket_start[bucket as usize] as usize;
                        let end = this.bucket_start[bucket as usize + 1] as usize;
                        chunk.candidates += (end - start) as u64;
                        push_within_mapped(
                            &x,
                            &this.by_bucket_positions[start..end],
                            &this.by_bucket[start..end],
                            p as u32,
                            h2,
                            &mut chunk.indices,
                        );
                    }
                }
            }
            chunk.indices[first..].sort_unstable();
        });
    }
}

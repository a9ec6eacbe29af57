//! The decomposition of a distributed run: the domain cut into slabs along one axis, one per
//! rank, with as many particles in each as the cut allows; which rank owns a position, and
//! which other ranks need a copy of a particle there (its halo).
//!
//! Rank `r` owns the positions with `bounds[r] ≤ x[axis] < bounds[r + 1]`, the first bound
//! `−∞` and the last `+∞`. A particle is a ghost of rank `r` when it lies within `width` of
//! `r`'s slab (outside it): the solver's halo needs two support radii (see `Halo`).
//! The cuts are placed on the particles' histogram along the axis, [`BINS`] bins over the
//! domain, so that every rank computes the same cuts from the same summed histogram (a
//! particle counts `weight`: one today, see `Domain::rebalance`).
//!
//! What it does not do: recursive bisection (a slab of a city-scale domain is long and its
//! halo large: the cost model of the issue measures whether boxes would pay), or cut finer
//! than a bin.

use crate::geometry::Vec3;

/// Bins of the histogram the cuts are placed on.
pub const BINS: usize = 4096;

/// Which positions one rank owns: `lo ≤ x[axis] < hi`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Slab {
    pub axis: usize,
    pub lo: f64,
    pub hi: f64,
}

impl Slab {
    /// The whole domain (a single process).
    pub fn everything() -> Self {
        Slab {
            axis: 0,
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        }
    }

    pub fn owns(&self, position: &Vec3) -> bool {
        let x = position[self.axis];
        self.lo <= x && x < self.hi
    }
}

/// The slabs of all ranks.
#[derive(Clone, Debug, PartialEq)]
pub struct Slabs {
    pub axis: usize,
    /// `ranks + 1` cuts, ascending, the first `−∞` and the last `+∞`.
    pub bounds: Vec<f64>,
}

impl Slabs {
    /// `ranks` slabs along `axis` of the domain `[min, max]`, cut so that each holds about
    /// the same number of the particles whose histogram along the axis is `counts` (any
    /// number of equal bins over `[min[axis], max[axis]]`).
    pub fn balanced(ranks: usize, axis: usize, min: f64, max: f64, counts: &[f64]) -> Self {
        let ranks = ranks.max(1);
        let total: f64 = counts.iter().sum();
        let bin = (max - min) / counts.len().max(1) as f64;
        let mut bounds = Vec::with_capacity(ranks + 1);
        bounds.push(f64::NEG_INFINITY);
        let mut cumulative = 0.0;
        let mut edge = 0;
        for r in 1..ranks {
            let target = total * r as f64 / ranks as f64;
            while edge < counts.len() && cumulative + counts[edge] <= target {
                cumulative += counts[edge];
                edge += 1;
            }
            // The cut at the bin edge nearer the target (a bin's particles stay together).
            if edge < counts.len() && target - cumulative > 0.5 * counts[edge] {
                cumulative += counts[edge];
                edge += 1;
            }
            bounds.push(min + bin * edge as f64);
        }
        bounds.push(f64::INFINITY);
        Slabs { axis, bounds }
    }

    /// The histogram [`balanced`](Self::balanced) takes, of `positions` along `axis`, each
    /// counting `weight`, added to `counts`.
    pub fn histogram<'a>(
        positions: impl IntoIterator<Item = &'a Vec3>,
        (axis, min, max): (usize, f64, f64),
        weight: f64,
        counts: &mut [f64],
    ) {
        let scale = counts.len() as f64 / (max - min);
        let last = counts.len() - 1;
        for x in positions {
            let bin = ((x[axis] - min) * scale).floor();
            counts[(bin.max(0.0) as usize).min(last)] += weight;
        }
    }

    pub fn ranks(&self) -> usize {
        self.bounds.len() - 1
    }

    pub fn slab(&self, rank: usize) -> Slab {
        Slab {
            axis: self.axis,
            lo: self.bounds[rank],
            hi: self.bounds[rank + 1],
        }
    }

    /// The rank owning a position.
    pub fn owner(&self, position: &Vec3) -> usize {
        self.rank_of(position[self.axis])
    }

    /// The rank whose slab holds the coordinate `x` along the axis.
    fn rank_of(&self, x: f64) -> usize {
        // The first cut above x, less one: bounds[0] = −∞ ≤ x always.
        self.bounds[1..]
            .partition_point(|&b| b <= x)
            .min(self.ranks() - 1)
    }

    /// The ranks other than the owner that need a copy of a particle at `position`: those
    /// whose slab lies within `width` of it, as the range of ranks `first..=last`.
    pub fn halo_ranks(&self, position: &Vec3, width: f64) -> std::ops::RangeInclusive<usize> {
        let x = position[self.axis];
        self.rank_of(x - width)..=self.rank_of(x + width)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_counts_cut_in_the_middle_and_owners_follow_the_cuts() {
        let counts = vec![10.0; 8];
        let slabs = Slabs::balanced(2, 0, 0.0, 8.0, &counts);
        assert_eq!(slabs.bounds[1], 4.0);
        assert_eq!(slabs.owner(&Vec3::new(3.999, 0.0, 0.0)), 0);
        assert_eq!(slabs.owner(&Vec3::new(4.0, 0.0, 0.0)), 1);
        assert_eq!(slabs.owner(&Vec3::new(-50.0, 0.0, 0.0)), 0);
        assert_eq!(slabs.owner(&Vec3::new(50.0, 0.0, 0.0)), 1);
        assert!(slabs.slab(0).owns(&Vec3::new(3.9, 9.0, 9.0)));
        assert!(!slabs.slab(0).owns(&Vec3::new(4.0, 9.0, 9.0)));
    }

    #[test]
    fn a_lopsided_histogram_gives_each_rank_its_share() {
        // 90 % of the particles in the first quarter: three ranks cut inside it.
        let mut counts = vec![1.0; 100];
        counts[..25].fill(36.0);
        let slabs = Slabs::balanced(3, 2, 0.0, 1.0, &counts);
        let total: f64 = counts.iter().sum();
        for r in 0..3 {
            let s = slabs.slab(r);
            let share: f64 = (0..100)
                .filter(|&b| s.owns(&Vec3::new(0.0, 0.0, (b as f64 + 0.5) / 100.0)))
                .map(|b| counts[b])
                .sum();
            // Within one bin (36 particles) of a third.
            assert!((share - total / 3.0).abs() <= 36.0, "rank {r}: {share}");
        }
    }

    #[test]
    fn halo_ranks_reach_every_slab_within_the_width() {
        let slabs = Slabs {
            axis: 0,
            bounds: vec![f64::NEG_INFINITY, 1.0, 1.5, 3.0, f64::INFINITY],
        };
        let at = |x: f64| Vec3::new(x, 0.0, 0.0);
        assert_eq!(slabs.halo_ranks(&at(0.5), 0.4), 0..=0);
        assert_eq!(slabs.halo_ranks(&at(0.7), 0.4), 0..=1);
        // A slab thinner than the width: both neighbours and the one beyond.
        assert_eq!(slabs.halo_ranks(&at(1.2), 2.0), 0..=3);
        let mut counts = vec![0.0; 4];
        let positions = [at(-1.0), at(0.1), at(0.9), at(5.0)];
        Slabs::histogram(&positions, (0, 0.0, 1.0), 1.0, &mut counts);
        assert_eq!(counts, vec![2.0, 0.0, 0.0, 2.0]);
    }
}

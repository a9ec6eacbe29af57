//! The paper's Fig 2 measurement (METHOD.md section 5), shared by `benches/neighbours.rs` and
//! the report's `neighbour_search` case: [`PARTICLES`] uniformly random particles, h = 1, in a
//! cube of side 2 to 15; the time of one neighbour search (build + lists) by each method, and
//! the pair ratios.
//!
//! The paper's pair ratio (0.9999 at side 2, 0.0069 at side 15) counts the pairs in adjacent
//! cells (the full 27-cell stencil, which the dense grid scans; cell indexing scans half of it)
//! over N²: [`Fig2Point::candidate_ratio`]. The pairs closer than h over N² are
//! [`Fig2Point::neighbour_ratio`].

use floodsph::geometry::Vec3;
use floodsph::neighbours::{NeighbourMethod, NeighbourSearch};
use std::time::Instant;

/// The paper's particle count.
pub const PARTICLES: usize = 15_000;

/// SplitMix64: the same points on every machine.
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    }
}

/// The random particles of cube side `side` (seeded by the side).
pub fn points(side: u32) -> Vec<Vec3> {
    random_points(PARTICLES, side as f64, side as u64)
}

/// `count` uniformly random particles in the cube `[0, side]³`, from the stream `seed`.
pub fn random_points(count: usize, side: f64, seed: u64) -> Vec<Vec3> {
    let mut random = Random(seed);
    (0..count)
        .map(|_| Vec3::new(random.next(), random.next(), random.next()) * side)
        .collect()
}

/// One cube side of Fig 2.
pub struct Fig2Point {
    pub side: u32,
    /// Pairs in adjacent cells / N² (the paper's pair ratio).
    pub candidate_ratio: f64,
    /// Pairs closer than h / N².
    pub neighbour_ratio: f64,
    /// Per method of [`NeighbourMethod::ALL`]: the median and the minimum time of a search, ms.
    pub median_ms: [f64; 4],
    pub min_ms: [f64; 4],
    /// Searches timed per method.
    pub runs: [usize; 4],
}

/// Times every method on the cube of side `side`; `runs(method)` says how many searches to time
/// (the median is reported: the machine may be shared).
pub fn measure(side: u32, runs: impl Fn(NeighbourMethod) -> usize) -> Result<Fig2Point, String> {
    let points = points(side);
    let n = points.len();
    let (min, max) = (Vec3::zeros(), Vec3::repeat(side as f64));
    let mut point = Fig2Point {
        side,
        candidate_ratio: 0.0,
        neighbour_ratio: 0.0,
        median_ms: [0.0; 4],
        min_ms: [0.0; 4],
        runs: [0; 4],
    };
    for (m, method) in NeighbourMethod::ALL.into_iter().enumerate() {
        let error = |e: floodsph::neighbours::NeighbourError| {
            format!("{} search, side {side}: {e}", method.name())
        };
        let mut search = NeighbourSearch::new(method, 1.0, min, max).map_err(error)?;
        search.reserve(n).map_err(error)?;
        let mut samples = Vec::new();
        for _ in 0..runs(method).max(1) {
            let start = Instant::now();
            let lists = search.build(&points).map_err(error)?;
            std::hint::black_box(lists.pair_count());
            samples.push(start.elapsed().as_secs_f64() * 1e3);
        }
        if method == NeighbourMethod::UniformGrid {
            let lists = search.lists();
            let n2 = (n * n) as f64;
            point.candidate_ratio = lists.candidate_count() as f64 / n2;
            point.neighbour_ratio = lists.pair_count() as f64 / n2;
        }
        samples.sort_by(f64::total_cmp);
        point.median_ms[m] = samples[samples.len() / 2];
        point.min_ms[m] = samples[0];
        point.runs[m] = samples.len();
    }
    Ok(point)
}

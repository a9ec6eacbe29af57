//! Benchmarks of the SPH core; prints figures, asserts nothing about time.
//!
//! 1. The paper's Fig 2 (METHOD.md section 5): 15 000 uniformly random particles, h = 1, in a
//!    cube of side 2 to 15; the time of each neighbour search (build + lists, median of several
//!    runs) and the pair ratio (candidate pairs in the 27 cells around each particle / N², as
//!    in the paper, and the neighbour pairs / N²).
//! 2. The cell-index search alone on a solver's particles: a million random particles at 8 per
//!    cell (33 neighbours), put in the search's cell order once and then moved by up to
//!    0.01 h, as a step finds them; median time of a search and particles per second.
//! 3. Throughput of the whole solver step on a dam break (cell indexing): particle-steps per
//!    second at 10 k and 100 k particles (1 M with `FLOODSPH_BENCH_MILLION=1`), with the mean
//!    neighbour count.
//!
//! Run: `cargo bench --bench neighbours` (set `RAYON_NUM_THREADS` to pin the thread count;
//! `FLOODSPH_BENCH_ONLY=fig2`, `search` or `dam-break` runs that section alone).

use floodsph::collision::{Collider, CollisionStats};
use floodsph::geometry::Vec3;
use floodsph::neighbours::NeighbourMethod;
use floodsph::particles::Particles;
use floodsph::solver::{lattice_block, FluidParameters, Solver, TimeStepping};
use std::time::Instant;

#[path = "common/fig2.rs"]
mod fig2;

/// CPU seconds used by this process so far (user + system, all threads), from
/// /proc/self/stat at its 10 ms tick; 0 where that file does not exist. On a shared machine the
/// CPU time per step divided by the thread count estimates the wall time an idle machine gives.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let after = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |k: usize| {
        fields
            .get(k)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn figure_2(smoke: bool) {
    println!(
        "Fig 2: {} random particles, h = 1, median time of build + lists (ms)",
        fig2::PARTICLES
    );
    println!(
        "{:>5} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11}",
        "side", "pair ratio", "nbr ratio", "cell-index", "hash", "grid", "all-pairs"
    );
    // A smoke run (`cargo test --all-targets`, i.e. `make test`) exercises the same code on two
    // sides, once each; `cargo bench` measures them all.
    let sides: Vec<u32> = if smoke {
        vec![8, 15]
    } else {
        (2..=15).collect()
    };
    for side in sides {
        let runs = |method| match (smoke, method) {
            (true, _) => 1,
            (false, NeighbourMethod::AllPairs) => 3,
            (false, _) => 21,
        };
        let p = fig2::measure(side, runs).unwrap();
        println!(
            "{:>5} {:>11.4} {:>11.4} {:>11.3} {:>11.3} {:>11.3} {:>11.3}",
            p.side,
            p.candidate_ratio,
            p.neighbour_ratio,
            p.median_ms[0],
            p.median_ms[1],
            p.median_ms[2],
            p.median_ms[3]
        );
    }
}

/// The tank's walls: Monaghan's (1994) repulsive boundary within r0 = s/2, as in
/// tests/sph_physics.rs.
struct Tank {
    min: Vec3,
    max: Vec3,
    range: f64,
    strength: f64,
}

impl Tank {
    fn repulsion(&self, r: f64) -> f64 {
        if r >= self.range {
            return 0.0;
        }
        let r = r.max(0.05 * self.range);
        let q = self.range / r;
        self.strength * (q.powi(12) - q.powi(4)) / r
    }
}

impl Collider for Tank {
    fn resolve(&self, _: &[Vec3], x: &mut [Vec3], v: &mut [Vec3], dt: f64) -> CollisionStats {
        use rayon::prelude::*;
        let corrected = x
            .par_iter_mut()
            .zip(v.par_iter_mut())
            .map(|(x, v)| {
                let mut hit = false;
                for a in 0..3 {
                    if x[a] < self.min[a] {
                        x[a] = self.min[a];
                        v[a] = v[a].max(0.0);
                    }
                    if x[a] > self.max[a] {
                        x[a] = self.max[a];
                        v[a] = v[a].min(0.0);
                    }
                    let push =
                        self.repulsion(x[a] - self.min[a]) - self.repulsion(self.max[a] - x[a]);
                    if push != 0.0 {
                        v[a] += push * dt;
                        hit = true;
                    }
                }
                hit as usize
            })
            .sum();
        CollisionStats {
            corrected,
            ..Default::default()
        }
    }
}

fn dam_break(target: usize) {
    // A water column 0.5 wide, 0.5 deep and 1 high at one end of a 2 × 0.5 × 1.2 m tank.
    let column = Vec3::new(0.5, 0.5, 1.0);
    let s = (column.x * column.y * column.z / target as f64).cbrt();
    let points = lattice_block(Vec3::zeros(), column, s);
    let mut particles = Particles::at_rest(points, 1000.0);
    let params = FluidParameters::water(s, 30.0);
    let tank = Tank {
        min: Vec3::zeros(),
        max: Vec3::new(2.0, 0.5, 1.2),
        range: 0.5 * s,
        strength: 5.0 * 9.81 * column.z,
    };
    let mut solver = Solver::new(
        params,
        NeighbourMethod::CellIndex,
        Vec3::repeat(-0.1),
        Vec3::new(2.1, 0.6, 1.3),
    )
    .unwrap();
    solver.initialise(&mut particles).unwrap();
    let stepping = TimeStepping::adaptive(1e-3);
    let warm_up = 10;
    let steps = if target >= 1_000_000 { 20 } else { 100 };
    let mut pairs = 0.0;
    let mut time = 0.0;
    let mut start = Instant::now();
    let mut cpu_start = 0.0;
    for step in 0..warm_up + steps {
        if step == warm_up {
            start = Instant::now();
            cpu_start = cpu_seconds();
        }
        let dt = solver.next_dt(&stepping);
        let stats = solver.step(&mut particles, dt, &tank);
        time += dt;
        if step >= warm_up {
            pairs += stats.mean_neighbours();
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu_start;
    let threads = rayon::current_num_threads() as f64;
    println!(
        "{:>9} {:>9.4} {:>9} {:>12.2} {:>14.3} {:>12.2} {:>16.3} {:>10.1} {:>9.3}",
        particles.len(),
        s,
        steps,
        elapsed / steps as f64 * 1e3,
        particles.len() as f64 * steps as f64 / elapsed / 1e6,
        cpu / steps as f64 * 1e3,
        particles.len() as f64 * steps as f64 / (cpu / threads) / 1e6,
        pairs / steps as f64,
        time
    );
}

/// Section 2 of the module doc; a smoke run searches 20 000 particles once.
fn search_in_cell_order(smoke: bool) {
    use floodsph::neighbours::NeighbourSearch;
    let (count, runs) = if smoke { (20_000, 1) } else { (1_000_000, 21) };
    // 8 particles per unit cell (h = 1): (4/3)π·8 ≈ 33.5 neighbours, as at h = 2 s.
    let side = (count as f64 / 8.0).cbrt();
    let mut points = fig2::random_points(count, side, 50);
    let (min, max) = (Vec3::zeros(), Vec3::repeat(side));
    let mut search = NeighbourSearch::new(NeighbourMethod::CellIndex, 1.0, min, max)
        .expect("the bench's domain fits the key budget");
    search.reserve(count).expect("the bench's particles fit");
    search.build(&points).expect("a search");
    if let Some(order) = search.order() {
        points = order.iter().map(|&i| points[i as usize]).collect();
    }
    let nudges = fig2::random_points(count, 0.02, 51);
    for (point, nudge) in points.iter_mut().zip(&nudges) {
        *point += nudge - Vec3::repeat(0.01);
    }
    let mut samples = Vec::new();
    for _ in 0..runs {
        let start = Instant::now();
        let lists = search.build(&points).expect("a search");
        std::hint::black_box(lists.pair_count());
        samples.push(start.elapsed().as_secs_f64() * 1e3);
    }
    samples.sort_by(f64::total_cmp);
    let median = samples[samples.len() / 2];
    let lists = search.lists();
    println!(
        "Cell-index search, {count} particles in cell order moved by up to 0.01 h: \
         median {median:.1} ms (min {:.1}) of {runs}, {:.2} M particles/s, \
         {:.1} neighbours and {:.1} candidates per particle",
        samples[0],
        count as f64 / median / 1e3,
        lists.pair_count() as f64 / count as f64,
        lists.candidate_count() as f64 / count as f64,
    );
}

fn main() {
    println!("threads: {}", rayon::current_num_threads());
    let smoke = !std::env::args().any(|a| a == "--bench");
    let only = std::env::var("FLOODSPH_BENCH_ONLY").unwrap_or_default();
    let runs = |section: &str| only.is_empty() || only == section;
    if runs("fig2") {
        figure_2(smoke);
        println!();
    }
    if runs("search") {
        search_in_cell_order(smoke);
        println!();
    }
    if !runs("dam-break") {
        return;
    }
    println!("Dam break (cell-index, h = 2 s, Tait c = 30 m/s, adaptive dt), timed after 10 steps");
    println!(
        "{:>9} {:>9} {:>9} {:>12} {:>14} {:>12} {:>16} {:>10} {:>9}",
        "particles",
        "s (m)",
        "steps",
        "ms/step",
        "M part-step/s",
        "CPU ms/step",
        "M p-s/s by CPU",
        "mean nbrs",
        "t (s)"
    );
    dam_break(10_000);
    if smoke {
        return;
    }
    dam_break(100_000);
    if std::env::var_os("FLOODSPH_BENCH_MILLION").is_some() {
        dam_break(1_000_000);
    }
}

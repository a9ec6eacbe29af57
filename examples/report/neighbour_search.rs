//! The paper's Fig 2 (METHOD.md sections 2 and 5): the time of one fixed-radius neighbour search
//! (build + lists) by the four methods of `src/neighbours/` (cell indexing, the paper's; spatial
//! hashing; a dense uniform grid; all pairs) for 15 000 uniformly random particles, h = 1, in
//! cubes of side 2 to 15, against the pair ratio (pairs in adjacent cells / N², the paper's:
//! 0.9999 at side 2, 0.0069 at side 15). The measurement is `benches/neighbours.rs`'s, shared
//! through `benches/common/fig2.rs`.
//!
//! Compared: the shape of the paper's curves (all-pairs flat at N², the cell methods falling
//! with the pair ratio; cell sorting about twice as fast as hashing at low ratios) and the
//! side-15 time against the README's aim of about 1 ms.
//!
//! What it does not do: the search inside a solver step (the particles are then already in cell
//! order; `scaling` times whole steps), or any thread count but the pool's.

use crate::fig2;
use crate::page::{sig, Context, Figure, Section, Series, Style};
use floodsph::neighbours::NeighbourMethod;

pub fn run(ctx: &Context) -> Result<Section, String> {
    let sides: Vec<u32> = ctx.pick(vec![4, 8, 15], (2..=15).collect());
    // Medians of several searches (the machine may be shared); all-pairs costs N² whatever the
    // side, so fewer of it.
    let runs = |method| match (ctx.quick, method) {
        (true, _) => 3,
        (false, NeighbourMethod::AllPairs) => 3,
        (false, _) => 11,
    };
    let mut rows = Vec::new();
    let mut points = Vec::new();
    for &side in &sides {
        let p = fig2::measure(side, runs)?;
        let mut row = vec![side as f64, p.candidate_ratio, p.neighbour_ratio];
        row.extend(p.median_ms);
        row.extend(p.min_ms);
        row.push(p.median_ms[1] / p.median_ms[0]);
        row.push(p.median_ms[2] / p.median_ms[0]);
        row.push(p.runs[0] as f64);
        rows.push(row);
        points.push(p);
    }
    let csv = ctx.csv(
        "neighbour_search.csv",
        &format!(
            "The paper's Fig 2: {} uniformly random particles (SplitMix64 seeded by the side), \
             h = 1, in a cube of side `side` (h units).\npair_ratio: pairs in adjacent cells \
             (27-cell stencil) / N², the paper's pair ratio (0.9999 at side 2, 0.0069 at side 15); \
             neighbour_ratio: pairs closer than h / N².\n*_ms: time of one search (build + \
             lists), median and minimum of `runs` searches (all-pairs: 3), ms. speedup_hash: \
             hash / cell-index median; speedup_grid: grid / cell-index (the paper: cell sorting \
             almost 2x faster than hashing at low ratios).\nSource: floodsph::neighbours in \
             process (benches/common/fig2.rs).",
            fig2::PARTICLES
        ),
        &[
            "side",
            "pair_ratio",
            "neighbour_ratio",
            "cell_index_ms",
            "hash_ms",
            "grid_ms",
            "all_pairs_ms",
            "cell_index_min_ms",
            "hash_min_ms",
            "grid_min_ms",
            "all_pairs_min_ms",
            "speedup_hash",
            "speedup_grid",
            "runs",
        ],
        &rows,
    )?;
    let mut section = Section::new("Neighbour search: the paper's Fig 2");
    section.text(format!(
        "{} uniformly random particles, h = 1, in cubes of side {} to {} ({} sides); one search \
         = building the method's structure and every particle's list of neighbours closer than \
         h (the same lists from all four methods). The x axis is the paper's pair ratio, the \
         pairs in adjacent cells over N²; the time is the median of {} searches (all-pairs: 3). \
         Both axes are logarithmic: the ratio spans 0.007 to 1.",
        fig2::PARTICLES,
        sides[0],
        sides[sides.len() - 1],
        sides.len(),
        runs(NeighbourMethod::CellIndex)
    ));
    let mut figure = Figure::new(
        "neighbour_search.png",
        "Neighbour search: time per search against the pair ratio (15 000 particles)",
        "pair ratio (pairs in adjacent cells / N²)",
        "time per search (ms)",
    )
    .log_log();
    let columns = ["cell_index_ms", "hash_ms", "grid_ms", "all_pairs_ms"];
    for (method, column) in NeighbourMethod::ALL.iter().zip(columns) {
        figure = figure.series(Series::new(
            &csv,
            "pair_ratio",
            column,
            method.name(),
            Style::LinePoints,
        ));
    }
    section.figure(figure.caption(
        "Median time of one search (build + lists) per method; the paper's Fig 2 (left) plots \
         cell sorting, spatial hashing and all pairs the same way.",
    ));
    let mut speedup = Figure::new(
        "neighbour_search_speedup.png",
        "Speed-up of cell indexing over hashing and the dense grid",
        "pair ratio (pairs in adjacent cells / N²)",
        "time ratio to cell-index",
    );
    speedup.log_x = true;
    speedup = speedup
        .series(Series::new(
            &csv,
            "pair_ratio",
            "speedup_hash",
            "hash / cell-index",
            Style::LinePoints,
        ))
        .series(Series::new(
            &csv,
            "pair_ratio",
            "speedup_grid",
            "grid / cell-index",
            Style::LinePoints,
        ));
    section.figure(speedup.caption(
        "The paper's Fig 2 (right): cell sorting is almost twice as fast as spatial hashing at \
         low pair ratios.",
    ));
    let last = points.last().ok_or("no cube side measured")?;
    let table: Vec<Vec<String>> = NeighbourMethod::ALL
        .iter()
        .enumerate()
        .map(|(m, method)| {
            vec![
                method.name().to_string(),
                sig(last.median_ms[m], 3),
                sig(last.min_ms[m], 3),
                format!("{}x", sig(last.median_ms[m] / 1.0, 2)),
                format!("{}x", sig(last.median_ms[m] / last.median_ms[0], 2)),
            ]
        })
        .collect();
    section.text(format!(
        "Side {}: pair ratio {} (the paper's 0.0069), {} neighbours per particle on average \
         (neighbour ratio {}).",
        last.side,
        sig(last.candidate_ratio, 3),
        sig(last.neighbour_ratio * fig2::PARTICLES as f64, 3),
        sig(last.neighbour_ratio, 3)
    ));
    section.table(
        &[
            "method",
            "median ms",
            "min ms",
            "against the ~1 ms aim",
            "against cell-index",
        ],
        table,
    );
    section.text(
        "The README's aim for this cube, about 1 ms per search, is not reached: a search builds \
         the lists from scratch (keys, radix sort, the cells' rows of neighbour cells, the pair \
         tests). Cell indexing tests the pairs of the 27 cells from both sides, four candidates \
         at a time in SIMD lanes over the sorted positions; the hash and grid methods test them \
         one at a time, so at high pair ratios, where almost every pair is a candidate, they cost \
         about as much as all pairs. The minimum is the least disturbed figure on a shared \
         machine.",
    );
    section.headline(
        "Fig 2, side 15 (15 000 particles): cell-index search, median (aim ~1 ms)",
        format!(
            "{} ms; hash {} ms ({}x cell-index, paper ~2x); all-pairs {} ms",
            sig(last.median_ms[0], 3),
            sig(last.median_ms[1], 3),
            sig(last.median_ms[1] / last.median_ms[0], 2),
            sig(last.median_ms[3], 3)
        ),
    );
    Ok(section)
}

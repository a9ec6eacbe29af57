//! The four neighbour searches agree, pair for pair, with the all-pairs reference, and the
//! cell-index key budget is checked (METHOD.md section 2).

use floodsph::geometry::Vec3;
use floodsph::neighbours::{NeighbourError, NeighbourMethod, NeighbourSearch};
use floodsph::particles::ParticleId;

/// SplitMix64: a deterministic stream of uniform numbers for test clouds.
struct Random(u64);
impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    }
    fn point(&mut self, min: Vec3, max: Vec3) -> Vec3 {
        Vec3::new(
            min.x + (max.x - min.x) * self.next(),
            min.y + (max.y - min.y) * self.next(),
            min.z + (max.z - min.z) * self.next(),
        )
    }
}

/// The sorted list of ordered pairs (i, j) in the caller's indexing, checking that every list
/// is strictly ascending and excludes i.
fn pairs(
    method: NeighbourMethod,
    h: f64,
    min: Vec3,
    max: Vec3,
    points: &[Vec3],
) -> Vec<(u32, u32)> {
    let mut search = NeighbourSearch::new(method, h, min, max).unwrap();
    search.reserve(points.len()).unwrap();
    search.build(points).unwrap();
    let identity: Vec<u32> = (0..points.len() as u32).collect();
    let order = search.order().unwrap_or(&identity).to_vec();
    let lists = search.lists();
    assert_eq!(lists.len(), points.len());
    let mut out = Vec::new();
    for i in 0..points.len() {
        let row = lists.neighbours(i);
        assert!(
            row.windows(2).all(|w| w[0] < w[1]),
            "{method:?}: row {i} not ascending"
        );
        assert!(
            !row.contains(&(i as u32)),
            "{method:?}: row {i} contains itself"
        );
        out.extend(row.iter().map(|&j| (order[i], order[j as usize])));
    }
    assert_eq!(out.len(), lists.pair_count());
    out.sort_unstable();
    out
}

fn assert_all_agree(h: f64, min: Vec3, max: Vec3, points: &[Vec3]) -> usize {
    let reference = pairs(NeighbourMethod::AllPairs, h, min, max, points);
    for method in NeighbourMethod::ALL {
        let found = pairs(method, h, min, max, points);
        assert_eq!(found.len(), reference.len(), "{method:?}: pair count");
        assert!(found == reference, "{method:?}: pair sets differ");
    }
    // Symmetry: (i, j) present iff (j, i) present.
    let mut swapped: Vec<(u32, u32)> = reference.iter().map(|&(i, j)| (j, i)).collect();
    swapped.sort_unstable();
    assert_eq!(swapped, reference);
    reference.len()
}

/// Pairs a hair either side of `h`: for each relative offset `k` and direction `d`, a point at
/// `at(k, d)` and one `h (1 + relative)` from it along the direction.
fn pairs_near_h(
    h: f64,
    relatives: &[f64],
    directions: &[Vec3],
    at: impl Fn(usize, usize) -> Vec3,
) -> Vec<Vec3> {
    let mut points = Vec::new();
    for (k, relative) in relatives.iter().enumerate() {
        for (d, direction) in directions.iter().enumerate() {
            points.push(at(k, d));
            points.push(at(k, d) + direction * (h * (1.0 + relative)));
        }
    }
    points
}

#[test]
fn all_methods_agree_on_random_points() {
    let mut random = Random(1);
    let (min, max) = (Vec3::new(-1.0, 0.0, 2.0), Vec3::new(3.0, 2.5, 4.0));
    let points: Vec<Vec3> = (0..3000).map(|_| random.point(min, max)).collect();
    let pairs = assert_all_agree(0.3, min, max, &points);
    assert!(
        pairs > 10 * points.len(),
        "too few pairs to mean anything: {pairs}"
    );
}

#[test]
fn all_methods_agree_on_clustered_points() {
    // Dense clumps (many particles per cell) in a mostly empty domain, some points outside the
    // domain (clamped into boundary cells) and some exactly on cell faces.
    let mut random = Random(7);
    let (min, max) = (Vec3::zeros(), Vec3::new(10.0, 6.0, 8.0));
    let h = 0.5;
    let mut points = Vec::new();
    for centre in [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(8.7, 5.1, 7.9),
        Vec3::new(5.0, 0.2, 4.0),
    ] {
        for _ in 0..700 {
            points.push(random.point(centre - Vec3::repeat(0.4), centre + Vec3::repeat(0.4)));
        }
    }
    for _ in 0..50 {
        points.push(random.point(Vec3::repeat(-1.0), Vec3::new(11.0, 7.0, 9.0)));
    }
    for k in 0..20 {
        points.push(Vec3::new(0.5 * k as f64, 3.0, 0.5));
    }
    let pairs = assert_all_agree(h, min, max, &points);
    assert!(pairs > 100 * 2100, "clumps should be dense: {pairs}");
}

#[test]
fn all_methods_agree_on_pairs_at_the_support_radius() {
    // Pairs a hair inside and outside h (relative 1e-12 to 1e-5, along axes and diagonals),
    // far from the origin, where an f32 coordinate would be off by up to 6e-3 h: the cell-index method
    // tests in f32 from a cell's own particle and decides pairs within 1e-4 of h² exactly,
    // so it must keep exactly the pairs the f64 reference keeps.
    let h = 0.02;
    let far = Vec3::new(1.0e3, 2.0e3, 3.0e2);
    let directions = [
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 1.0, 1.0).normalize(),
        Vec3::new(1.0, -2.0, 0.5).normalize(),
    ];
    let relatives = [-1e-5, -1e-7, -1e-9, -1e-12, 0.0, 1e-12, 1e-9, 1e-7, 1e-5];
    let points = pairs_near_h(h, &relatives, &directions, |k, d| {
        far + Vec3::new(5.0 * h * k as f64, 5.0 * h * d as f64, 0.37 * h)
    });
    let (min, max) = (far - Vec3::repeat(h), far + Vec3::repeat(60.0 * h));
    let pairs = assert_all_agree(h, min, max, &points);
    // The four shortest offsets of each direction are within h for certain, the rest decided
    // by rounding: most, not all, of the 45 pairs are kept.
    assert!(pairs >= 2 * 20, "too few pairs kept: {pairs}");
}

#[test]
fn all_methods_agree_on_a_lattice_at_half_the_support_radius() {
    // The bundled dam break's start: a lattice of spacing h/2 from the origin, in a domain whose
    // cell faces fall on lattice planes. Pairs two spacings apart along an axis are at h up to
    // rounding, and f64 puts some of them a hair inside (|x − y|² = h²(1 − 4e-16)): every method
    // must keep exactly those. (A former cell-index search skipped a row of cells whose face it
    // computed to be h away and lost them.)
    let (h, spacing) = (0.04, 0.02);
    let mut points = Vec::new();
    for k in 0..10 {
        for j in 0..8 {
            for i in 0..8 {
                let at = |n: usize| (n as f64 + 0.5) * spacing;
                points.push(Vec3::new(at(i), at(j), at(k)));
            }
        }
    }
    let (min, max) = (Vec3::repeat(-0.05), Vec3::new(0.35, 0.35, 0.45));
    let pairs = assert_all_agree(h, min, max, &points);
    // Without the ties each interior particle has 6 + 12 + 8 = 26 neighbours closer than h
    // (offsets of one spacing, √2 and √3 spacings): more than 20 per particle on average.
    assert!(pairs > 20 * points.len(), "too few pairs: {pairs}");
}

#[test]
fn all_methods_agree_on_pairs_far_outside_the_domain() {
    // Particles outside the domain are clamped into its boundary cells, so a cell's candidates
    // may lie far from each other there (here 1 000-7 000 h out, where an f32 coordinate
    // measured from the cell's first particle is off by up to 4e-4 h): pairs a hair either side of h must
    // still be decided as the f64 reference decides them.
    let h = 0.02;
    let (min, max) = (Vec3::zeros(), Vec3::repeat(1.0));
    let directions = [
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 1.0, 1.0).normalize(),
        Vec3::new(1.0, -2.0, 0.5).normalize(),
    ];
    let relatives = [-1e-5, -1e-7, -1e-9, 0.0, 1e-9, 1e-7, 1e-5];
    let mut points = pairs_near_h(h, &relatives, &directions, |k, d| {
        Vec3::new(20.0 + 20.0 * k as f64, 0.5 + 0.1 * d as f64, -20.0)
    });
    // And some inside, near the clamped cells.
    for k in 0..10 {
        points.push(Vec3::new(0.995, 0.01 * k as f64, 0.005));
    }
    let pairs = assert_all_agree(h, min, max, &points);
    assert!(pairs >= 2 * 3 * 4, "too few pairs kept: {pairs}");
}

#[test]
fn cell_index_order_sorts_by_cell() {
    let mut random = Random(3);
    let (min, max) = (Vec3::zeros(), Vec3::repeat(4.0));
    let points: Vec<Vec3> = (0..500).map(|_| random.point(min, max)).collect();
    let mut search = NeighbourSearch::new(NeighbourMethod::CellIndex, 1.0, min, max).unwrap();
    search.reserve(points.len()).unwrap();
    search.build(&points).unwrap();
    let order = search
        .order()
        .expect("random points are not in cell order")
        .to_vec();
    let cell = |x: &Vec3| (x.z.floor() as u32, x.y.floor() as u32, x.x.floor() as u32);
    let sorted: Vec<Vec3> = order.iter().map(|&o| points[o as usize]).collect();
    assert!(sorted.windows(2).all(|w| cell(&w[0]) <= cell(&w[1])));
    // Rebuilding on the sorted positions needs no further reordering.
    search.build(&sorted).unwrap();
    assert!(search.order().is_none());
}

#[test]
fn ordered_by_id_the_lists_do_not_depend_on_the_input_order() {
    // What a distributed run rests on: the same particles given in another order (and with
    // others beside them, as a rank's halo) give each particle the same neighbours in the
    // same order, so its sums are the same bits.
    let mut random = Random(5);
    let (min, max) = (Vec3::zeros(), Vec3::repeat(4.0));
    let points: Vec<Vec3> = (0..800).map(|_| random.point(min, max)).collect();
    let ids: Vec<ParticleId> = (0..points.len() as u32).map(ParticleId).collect();
    // Each particle's neighbours as ids, in list order.
    let lists_by_id = |points: &[Vec3], ids: &[ParticleId]| {
        let mut search = NeighbourSearch::new(NeighbourMethod::CellIndex, 1.0, min, max).unwrap();
        search.reserve(points.len()).unwrap();
        let lists = search.build_ordered(points, Some(ids)).unwrap().clone();
        let order: Vec<u32> = search
            .order()
            .map_or_else(|| (0..points.len() as u32).collect(), <[u32]>::to_vec);
        let mut by_id = std::collections::BTreeMap::new();
        for (i, &o) in order.iter().enumerate() {
            let neighbours: Vec<ParticleId> = lists
                .neighbours(i)
                .iter()
                .map(|&j| ids[order[j as usize] as usize])
                .collect();
            by_id.insert(ids[o as usize], neighbours);
        }
        by_id
    };
    let all = lists_by_id(&points, &ids);
    // A shuffled subset: the particles with x < 2.5 (the owned slab x < 1.5 and a halo of
    // one support radius), given in reverse order.
    let (sub_points, sub_ids): (Vec<Vec3>, Vec<ParticleId>) = points
        .iter()
        .zip(&ids)
        .filter(|(x, _)| x.x < 2.5)
        .rev()
        .map(|(x, id)| (*x, *id))
        .unzip();
    let part = lists_by_id(&sub_points, &sub_ids);
    let mut checked = 0;
    for (id, x) in ids.iter().zip(&points) {
        if x.x < 1.5 {
            assert_eq!(part[id], all[id], "particle {id:?}");
            checked += 1;
        }
    }
    assert!(checked > 200, "{checked}");
}

#[test]
fn key_budget_error_names_domain_radius_and_count() {
    // 1 km × 1 km × 100 m at h = 1 mm: 2^20 × 2^20 × 2^17 cells, 57 bits, leaving 7 bits for n.
    let min = Vec3::zeros();
    let max = Vec3::new(1000.0, 1000.0, 100.0);
    let mut search = NeighbourSearch::new(NeighbourMethod::CellIndex, 1e-3, min, max).unwrap();
    assert!(search.reserve(127).is_ok());
    let error = search.reserve(128).unwrap_err();
    assert!(matches!(
        error,
        NeighbourError::KeyBudget {
            particle_bits: 8,
            cell_bits: 57,
            ..
        }
    ));
    let message = error.to_string();
    for needle in ["1000 × 1000 × 100 m", "0.001 m", "128 particles"] {
        assert!(message.contains(needle), "{message}");
    }
    // A domain whose cells alone need more than 63 bits is refused at once.
    let error = NeighbourSearch::new(NeighbourMethod::CellIndex, 1e-6, min, max)
        .err()
        .unwrap();
    assert!(matches!(error, NeighbourError::KeyBudget { .. }), "{error}");
    // The dense grid refuses huge domains; hashing does not care.
    let error = NeighbourSearch::new(NeighbourMethod::UniformGrid, 0.1, min, max)
        .err()
        .unwrap();
    assert!(
        matches!(error, NeighbourError::GridTooLarge { .. }),
        "{error}"
    );
    assert!(NeighbourSearch::new(NeighbourMethod::SpatialHash, 0.1, min, max).is_ok());
}

#[test]
fn scene_names() {
    for method in NeighbourMethod::ALL {
        let json = serde_json::to_string(&method).unwrap();
        assert_eq!(json, format!("\"{}\"", method.name()));
        assert_eq!(
            serde_json::from_str::<NeighbourMethod>(&json).unwrap(),
            method
        );
    }
}

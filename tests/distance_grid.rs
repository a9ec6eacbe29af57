//! The nearest-face grid against brute force: distance, sign, normal and nearest face on random
//! points in and around the band, for a box, a city-like open mesh, closed curved meshes and the
//! bundled city; the file format's round trip and refusals; determinism across thread counts.

use floodsph::distance_grid::{BuildOptions, DistanceGrid, GridParams};
use floodsph::geometry::{FaceId, SurfaceQuery, Vec3};
use floodsph::mesh::generate::{box_mesh, city, torus, uv_sphere, CitySpec};
use floodsph::mesh::{load_obj, ObjOptions, TriMesh, UpAxis};
use proptest::prelude::*;
use std::sync::OnceLock;

fn build(mesh: TriMesh, cell_size: f64, band: f64) -> DistanceGrid {
    DistanceGrid::build(
        mesh,
        &GridParams { cell_size, band },
        &BuildOptions::default(),
    )
    .expect("grid builds")
    .0
}

fn small_city() -> TriMesh {
    city(&CitySpec {
        blocks: 3,
        building: 6.0,
        street: 4.0,
        min_height: 3.0,
        max_height: 12.0,
        ground_split: 8,
        wall_split: 3,
        seed: 11,
    })
}

fn box_grid() -> &'static DistanceGrid {
    static GRID: OnceLock<DistanceGrid> = OnceLock::new();
    GRID.get_or_init(|| {
        build(
            box_mesh(Vec3::zeros(), Vec3::new(1.2, 0.6, 0.3), 2),
            0.02,
            0.04,
        )
    })
}

fn city_grid() -> &'static DistanceGrid {
    static GRID: OnceLock<DistanceGrid> = OnceLock::new();
    GRID.get_or_init(|| build(small_city(), 0.5, 1.0))
}

fn torus_grid() -> &'static DistanceGrid {
    static GRID: OnceLock<DistanceGrid> = OnceLock::new();
    GRID.get_or_init(|| {
        build(
            torus(Vec3::new(0.1, -0.2, 0.3), 2.0, 0.6, 48, 24),
            0.1,
            0.25,
        )
    })
}

fn sphere_grid() -> &'static DistanceGrid {
    static GRID: OnceLock<DistanceGrid> = OnceLock::new();
    // Cell size larger than the band: the rule must hold at any ratio.
    GRID.get_or_init(|| build(uv_sphere(Vec3::zeros(), 1.0, 24, 48), 0.3, 0.2))
}

/// Distance from `p` to triangle `t` computed independently of the library: the projection onto
/// the plane if it falls inside (barycentric test), else the nearest of the three segments.
fn independent_distance(p: &Vec3, t: &[Vec3; 3]) -> f64 {
    let [a, b, c] = *t;
    let n = (b - a).cross(&(c - a));
    let q = p - n * (p - a).dot(&n) / n.norm_squared();
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|(u, v)| (v - u).cross(&(q - u)).dot(&n) >= 0.0);
    if inside {
        return (p - q).norm();
    }
    [(a, b), (b, c), (c, a)]
        .iter()
        .map(|(u, v)| {
            let e = v - u;
            let s = ((p - u).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
            (p - (u + e * s)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Generalised winding number (sum of solid angles / 4π, Van Oosterom–Strackee): ≈1 inside a
/// closed outward mesh, ≈0 outside. Independent of the grid's pseudonormals.
fn winding_number(mesh: &TriMesh, p: &Vec3) -> f64 {
    let mut total = 0.0;
    for f in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle(FaceId(f as u32)).map(|v| v - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let numerator = a.dot(&b.cross(&c));
        let denominator = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
        total += 2.0 * numerator.atan2(denominator);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// A point near the surface: a point of face `face` (barycentric from `u`, `v`), moved by
/// `offset` (components in [-1, 1]) times `reach`.
fn near_surface(
    grid: &DistanceGrid,
    face: usize,
    u: f64,
    v: f64,
    offset: [f64; 3],
    reach: f64,
) -> Vec3 {
    let f = face % grid.triangles().len();
    let [a, b, c] = grid.mesh().triangle(FaceId(f as u32));
    let (u, v) = if u + v > 1.0 {
        (1.0 - u, 1.0 - v)
    } else {
        (u, v)
    };
    a + (b - a) * u + (c - a) * v + Vec3::from(offset) * reach
}

/// The grid's answer equals brute force's bit for bit; the distance matches an independent
/// computation (tolerance: 1e-12 of the mesh's size, rounding of two different formulas); the
/// sign agrees with the normal; the normal is a unit vector.
fn check_point(grid: &DistanceGrid, p: &Vec3) {
    let fast = grid.query(p);
    let slow = grid.query_exhaustive(p);
    assert_eq!(fast, slow, "grid and brute force disagree at {p:?}");
    let independent = (0..grid.triangles().len())
        .map(|f| independent_distance(p, &grid.mesh().triangle(FaceId(f as u32))))
        .fold(f64::INFINITY, f64::min);
    let scale = 1e-12 * (1.0 + p.norm());
    match fast {
        Some(SurfaceQuery {
            distance,
            signed_distance,
            normal,
            closest_point,
            face,
        }) => {
            assert!(
                (distance - independent).abs() <= scale,
                "{distance} vs {independent}"
            );
            assert!(distance <= grid.params().band);
            assert!((normal.norm() - 1.0).abs() < 1e-12);
            assert_eq!(signed_distance.abs(), distance);
            assert!(((closest_point - p).norm() - distance).abs() <= scale);
            let on_face = independent_distance(&closest_point, &grid.mesh().triangle(face));
            assert!(on_face <= scale, "closest point not on its face");
            if distance > 0.0 {
                assert_eq!(
                    signed_distance > 0.0,
                    (p - closest_point).dot(&normal) >= 0.0
                );
            }
        }
        None => assert!(
            independent > grid.params().band - scale,
            "no answer at {p:?}, {independent} m from the surface"
        ),
    }
}

fn point_strategy() -> impl Strategy<Value = (usize, f64, f64, [f64; 3])> {
    (
        0usize..1_000_000,
        0.0..1.0f64,
        0.0..1.0f64,
        [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64],
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, .. ProptestConfig::default() })]

    #[test]
    fn box_grid_is_exact((f, u, v, o) in point_strategy()) {
        let grid = box_grid();
        // Reach 1.3·band: some points fall outside the band, where both must say None.
        check_point(grid, &near_surface(grid, f, u, v, o, 1.3 * grid.params().band));
    }

    #[test]
    fn city_grid_is_exact((f, u, v, o) in point_strategy()) {
        let grid = city_grid();
        check_point(grid, &near_surface(grid, f, u, v, o, 1.3 * grid.params().band));
    }

    #[test]
    fn torus_grid_is_exact((f, u, v, o) in point_strategy()) {
        let grid = torus_grid();
        check_point(grid, &near_surface(grid, f, u, v, o, 1.3 * grid.params().band));
    }

    #[test]
    fn sphere_grid_is_exact((f, u, v, o) in point_strategy()) {
        let grid = sphere_grid();
        check_point(grid, &near_surface(grid, f, u, v, o, 1.3 * grid.params().band));
    }
}

/// The rule is exact at every point of a cell, not only at random ones: a dense lattice of points
/// (including cell corners and faces, where rounding puts a point in either cell) over part of
/// the box grid's band.
#[test]
fn dense_lattice_matches_brute_force() {
    let grid = box_grid();
    let s = grid.params().cell_size;
    let o = grid.origin();
    for i in 0..40 {
        for j in 0..12 {
            for k in 0..12 {
                let p = o + Vec3::new(i as f64, j as f64, k as f64) * (s / 4.0);
                check_point(grid, &p);
            }
        }
    }
}

#[test]
fn closed_meshes_have_the_right_sign() {
    for grid in [box_grid(), torus_grid(), sphere_grid()] {
        let mut checked = 0;
        for n in 0..4000usize {
            let face = n.wrapping_mul(2_654_435_761) % grid.triangles().len();
            let t = n as f64 * 0.618_033_988_75;
            let (u, v, w) = (t.fract(), (t * 1.7).fract(), (t * 2.3).fract());
            let o = [(t * 3.1).fract() - 0.5, (t * 5.3).fract() - 0.5, w - 0.5];
            let p = near_surface(grid, face, u * 0.5, v * 0.5, o, 2.0 * grid.params().band);
            if let Some(q) = grid.query(&p) {
                let winding = winding_number(grid.mesh(), &p);
                // Clearly inside (winding ≈ 1) or outside (≈ 0); points on the surface skipped.
                if q.distance > 1e-9 {
                    assert!((winding - winding.round()).abs() < 1e-6);
                    assert_eq!(q.signed_distance < 0.0, winding.round() == 1.0, "at {p:?}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 1000);
    }
    // The box's centre is far inside (beyond the band): no answer; just inside a wall: negative.
    let grid = box_grid();
    assert!(grid.query(&Vec3::new(0.6, 0.3, 0.15)).is_none());
    let q = grid.query(&Vec3::new(0.6, 0.3, 0.01)).unwrap();
    assert!((q.signed_distance + 0.01).abs() < 1e-12);
    assert!((q.normal - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    let q = grid.query(&Vec3::new(0.6, 0.3, -0.01)).unwrap();
    assert!((q.signed_distance - 0.01).abs() < 1e-12);
}

#[test]
fn city_sign_is_positive_above_the_ground_between_buildings() {
    let grid = city_grid();
    // Streets are at x, y in [0, 4] + k·10: the middle of a street, 0.5 m up and down.
    for k in 0..4 {
        let x = 2.0 + 10.0 * k as f64;
        let up = grid.query(&Vec3::new(x, 17.0, 0.5)).unwrap();
        assert!((up.signed_distance - 0.5).abs() < 1e-12);
        assert!((up.normal - Vec3::z()).norm() < 1e-12);
        let down = grid.query(&Vec3::new(x, 17.0, -0.5)).unwrap();
        assert!((down.signed_distance + 0.5).abs() < 1e-12);
    }
    // 0.3 m inside a building wall, 2 m up: behind the wall's outward normal.
    let inside = grid.query(&Vec3::new(4.3, 7.0, 2.0)).unwrap();
    assert!((inside.signed_distance + 0.3).abs() < 1e-12);
    assert!((inside.normal - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn points_on_edges_and_vertices_have_distance_zero_and_a_finite_normal() {
    let grid = box_grid();
    let mesh = grid.mesh();
    for (f, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = mesh.triangle(FaceId(f as u32));
        for p in [a, b, c, (a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0] {
            let q = grid.query(&p).expect("on the surface");
            assert!(q.distance < 1e-15, "{q:?}");
            assert!(q.normal.iter().all(|x| x.is_finite()));
            assert!((q.normal.norm() - 1.0).abs() < 1e-12);
        }
        let _ = t;
    }
    // A corner of the box: the vertex pseudonormal points diagonally out.
    let q = grid.query(&Vec3::new(1.2, 0.6, 0.3)).unwrap();
    assert!((q.normal - Vec3::repeat(1.0).normalize()).norm() < 1e-12);
    let q = grid.query(&Vec3::new(1.21, 0.61, 0.31)).unwrap();
    assert!(q.signed_distance > 0.0);
    let q = grid.query(&Vec3::new(1.19, 0.59, 0.29)).unwrap();
    assert!(q.signed_distance < 0.0);
}

#[test]
fn outside_the_grid_or_nan_has_no_answer() {
    let grid = box_grid();
    assert!(grid.query(&Vec3::new(-1.0, 0.0, 0.0)).is_none());
    assert!(grid.query(&Vec3::new(f64::NAN, 0.0, 0.0)).is_none());
    assert!(grid.query(&Vec3::new(0.1, 0.1, 1e300)).is_none());
}

#[test]
fn bundled_city_matches_brute_force() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/city/city.obj");
    if !path.exists() {
        return;
    }
    let loaded = load_obj(
        &path,
        &ObjOptions {
            scale: 1.0,
            up_axis: UpAxis::Y,
        },
    )
    .unwrap();
    // The scene's parameters (scenes/city/grid.mk).
    let grid = build(loaded.mesh, 0.65, 1.3);
    for n in 0..1500usize {
        let t = n as f64 * 0.754_877_666;
        let p = near_surface(
            &grid,
            n.wrapping_mul(2_654_435_761),
            t.fract() * 0.5,
            (t * 1.3).fract() * 0.5,
            [
                (t * 2.9).fract() * 2.0 - 1.0,
                (t * 4.1).fract() * 2.0 - 1.0,
                (t * 6.7).fract() * 2.0 - 1.0,
            ],
            1.3 * 1.3,
        );
        check_point(&grid, &p);
    }
}

#[test]
fn file_round_trip_and_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("city.grid");
    let grid = city_grid();
    grid.save(&path).unwrap();
    let loaded = DistanceGrid::load(&path).unwrap();
    assert_eq!(&loaded, grid);
    // With a volume map (the layer after the cell table), the round trip is exact too.
    let mut mapped = grid.clone();
    mapped
        .build_volume_map(
            1.0,
            None,
            &floodsph::volume_map::build::pseudonormal_winding,
            None,
        )
        .unwrap();
    let mapped_path = dir.path().join("mapped.grid");
    mapped.save(&mapped_path).unwrap();
    assert_eq!(DistanceGrid::load(&mapped_path).unwrap(), mapped);
    // Without the map (reconstruct's load): the same grid less its map, and the map behind a
    // checksum of its own, so that damage there stops `load` but not a load that skips it.
    assert_eq!(
        DistanceGrid::load_without_volume_map(&mapped_path).unwrap(),
        *grid
    );
    let mut damaged_map = std::fs::read(&mapped_path).unwrap();
    let last = damaged_map.len() - 1;
    damaged_map[last] ^= 0x10;
    std::fs::write(&mapped_path, &damaged_map).unwrap();
    let e = DistanceGrid::load(&mapped_path).unwrap_err().to_string();
    assert!(e.contains("volume map checksum mismatch"), "{e}");
    assert_eq!(
        DistanceGrid::load_without_volume_map(&mapped_path).unwrap(),
        *grid
    );
    // A crafted layer with both checksums valid: flags no build writes, refused, no panic.
    let mut crafted = std::fs::read(&mapped_path).unwrap();
    crafted[last] ^= 0x10;
    let layer = u64::from_le_bytes(crafted[208..216].try_into().unwrap()) as usize;
    let start = crafted.len() - layer;
    let slots = u64::from_le_bytes(crafted[start + 16..start + 24].try_into().unwrap()) as usize;
    let flags = start + 40 + 4 * slots + 12;
    crafted[flags..flags + 4].copy_from_slice(&0xffffu32.to_le_bytes());
    let map_checksum = *blake3::hash(&crafted[start..]).as_bytes();
    crafted[216..248].copy_from_slice(&map_checksum);
    let checksum = *blake3::hash(&crafted[48..start]).as_bytes();
    crafted[16..48].copy_from_slice(&checksum);
    let crafted_path = dir.path().join("crafted_map.grid");
    std::fs::write(&crafted_path, &crafted).unwrap();
    let e = DistanceGrid::load(&crafted_path).unwrap_err().to_string();
    assert!(e.contains("inconsistent grid file (volume map)"), "{e}");
    damaged_map[300] ^= 0x10;
    std::fs::write(&mapped_path, &damaged_map).unwrap();
    let e = DistanceGrid::load_without_volume_map(&mapped_path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("corrupted (checksum mismatch)"), "{e}");
    loaded
        .check_built_from(&small_city(), grid.params())
        .unwrap();
    let other_mesh = box_mesh(Vec3::zeros(), Vec3::repeat(1.0), 1);
    let e = loaded
        .check_built_from(&other_mesh, grid.params())
        .unwrap_err();
    assert!(
        e.to_string().contains("another mesh")
            && e.to_string().contains("rebuild it with `preprocess")
    );
    let other = GridParams {
        cell_size: 0.25,
        band: 1.0,
    };
    let e = loaded.check_built_from(&small_city(), &other).unwrap_err();
    assert!(e.to_string().contains("cell size 0.5 m"), "{e}");

    let bytes = std::fs::read(&path).unwrap();
    let damaged = |name: &str, data: &[u8], needle: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, data).unwrap();
        let e = DistanceGrid::load(&p).unwrap_err().to_string();
        assert!(e.contains(needle), "{name}: {e}");
        // The same refusal from the load that skips the volume map.
        let skipping = DistanceGrid::load_without_volume_map(&p).unwrap_err();
        assert_eq!(skipping.to_string(), e);
        assert!(e.contains("rebuild it with `preprocess MESH -o"), "{e}");
        assert!(e.contains(name), "{e}");
    };
    damaged("truncated.grid", &bytes[..bytes.len() - 100], "truncated");
    damaged("header.grid", &bytes[..100], "truncated");
    for at in [60, 130, 300, bytes.len() / 2, bytes.len() - 1] {
        let mut flipped = bytes.clone();
        flipped[at] ^= 0x10;
        damaged("flipped.grid", &flipped, "corrupted");
    }
    let mut magic = bytes.clone();
    magic[0] = b'X';
    damaged("foreign.grid", &magic, "bad magic");
    let mut version = bytes.clone();
    version[8..12].copy_from_slice(&2u32.to_le_bytes());
    damaged(
        "version.grid",
        &version,
        "grid format version 4 expected, found 2",
    );
    let mut longer = bytes.clone();
    longer.extend_from_slice(b"junk");
    damaged("longer.grid", &longer, "trailing");
    damaged("empty.grid", b"", "truncated");
    // Crafted files with a valid checksum: absurd counts, an out-of-range index. Refused, no panic.
    let resealed = |mut data: Vec<u8>| {
        let checksum = *blake3::hash(&data[48..]).as_bytes();
        data[16..48].copy_from_slice(&checksum);
        data
    };
    let mut counts = bytes.clone();
    counts[176..184].copy_from_slice(&(1u64 << 62).to_le_bytes());
    damaged(
        "counts.grid",
        &resealed(counts),
        "inconsistent grid file (array sizes)",
    );
    let mut index = bytes.clone();
    let vertices = u64::from_le_bytes(bytes[176..184].try_into().unwrap()) as usize;
    let first_index = floodsph::distance_grid::file::HEADER_LEN + 24 * vertices;
    index[first_index..first_index + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    damaged(
        "index.grid",
        &resealed(index),
        "inconsistent grid file (triangle index)",
    );
}

#[test]
fn same_grid_at_any_thread_count() {
    let mesh = torus(Vec3::zeros(), 2.0, 0.6, 40, 20);
    let params = GridParams {
        cell_size: 0.1,
        band: 0.25,
    };
    let with_threads = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| {
                DistanceGrid::build(mesh.clone(), &params, &BuildOptions::default())
                    .unwrap()
                    .0
            })
    };
    assert_eq!(with_threads(1), with_threads(3));
}

#[test]
fn a_huge_sparse_extent_is_refused_cleanly() {
    // Two small triangles a thousand kilometres apart with millimetre cells: the band is tiny,
    // but the grid's box would have ~10^27 cells, more than brick keys can number.
    let v = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.01, 0.0, 0.0),
        Vec3::new(0.0, 0.01, 0.0),
        Vec3::new(1e6, 1e6, 1e6),
        Vec3::new(1e6 + 0.01, 1e6, 1e6),
        Vec3::new(1e6, 1e6 + 0.01, 1e6),
    ];
    let (mesh, _) = TriMesh::from_triangles(&v, &[[0, 1, 2], [3, 4, 5]]).unwrap();
    let params = GridParams {
        cell_size: 0.001,
        band: 0.002,
    };
    let e = DistanceGrid::build(mesh, &params, &BuildOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("cell size 0.001 m is too small"), "{e}");
}

#[test]
fn over_the_memory_limit_is_refused() {
    let mesh = small_city();
    let params = GridParams {
        cell_size: 0.05,
        band: 1.0,
    };
    let options = BuildOptions {
        max_memory: 64 << 20,
        progress: None,
    };
    let e = DistanceGrid::build(mesh, &params, &options)
        .unwrap_err()
        .to_string();
    assert!(e.contains("over --max-memory 64.0 MiB"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, .. ProptestConfig::default() })]

    /// The two facts the exactness proof (docs/formats.md) rests on, checked on random triangles
    /// and cells: the maximum over a cell of the distance to a triangle is at a corner
    /// (convexity), and `dist(c, f) − r` is a lower bound over the cell.
    #[test]
    fn distance_over_a_cell_is_bounded_by_corners_and_centre(
        t in proptest::array::uniform3([-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64]),
        centre in [-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64],
        s in 0.05..2.0f64,
        samples in proptest::collection::vec([0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64], 64),
    ) {
        use floodsph::geometry::distance_squared_to_triangle as d2;
        let t = t.map(Vec3::from);
        let c = Vec3::from(centre);
        let r = 0.5 * 3f64.sqrt() * s;
        let corner_max = (0..8)
            .map(|k| {
                let o = Vec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64);
                d2(&(c + (o - Vec3::repeat(0.5)) * s), &t).sqrt()
            })
            .fold(0.0, f64::max);
        let lower = d2(&c, &t).sqrt() - r;
        for u in samples {
            let p = c + (Vec3::from(u) - Vec3::repeat(0.5)) * s;
            let d = d2(&p, &t).sqrt();
            // 1e-12: rounding of the two evaluations.
            prop_assert!(d <= corner_max + 1e-12);
            prop_assert!(d >= lower - 1e-12);
        }
    }
}

/// Each of the three refusals: from the band volume, and during the build when the volume
/// estimate passed but the candidates do not fit (limits just under the real size).
#[test]
fn memory_limit_is_enforced_whatever_the_estimate() {
    let params = GridParams {
        cell_size: 0.25,
        band: 1.0,
    };
    let full = DistanceGrid::build(small_city(), &params, &BuildOptions::default())
        .unwrap()
        .0;
    let needed = full.memory_bytes();
    for fraction in [0.1, 0.5, 0.9, 0.99] {
        let limit = (needed as f64 * fraction) as u64;
        let options = BuildOptions {
            max_memory: limit,
            progress: None,
        };
        let e = DistanceGrid::build(small_city(), &params, &options)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("the grid would need") && e.contains("over --max-memory"),
            "{e}"
        );
    }
    let options = BuildOptions {
        max_memory: 2 * needed,
        progress: None,
    };
    assert!(DistanceGrid::build(small_city(), &params, &options).is_ok());
}

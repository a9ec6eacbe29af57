//! The volume map against the exact surface integrals: at random points of the band of a box
//! tank and a torus (closed meshes, where the inside test of the grid is exact), the map's
//! fields (proxy planes + interpolated residual) against `fields_from_faces` over all faces; and
//! a ground sheet tiled with T-junctions, exact along its seams.

use floodsph::distance_grid::{BuildOptions, DistanceGrid, GridParams};
use floodsph::geometry::Vec3;
use floodsph::mesh::generate::{box_mesh, torus};
use floodsph::mesh::TriMesh;
use floodsph::volume_map::build::{build, pseudonormal_winding};
use floodsph::volume_map::surface::fields_from_faces;
use floodsph::volume_map::VolumeMap;

fn grid_and_map(mesh: TriMesh, cell_size: f64, h: f64) -> (DistanceGrid, VolumeMap) {
    let grid = DistanceGrid::build(
        mesh,
        &GridParams { cell_size, band: h },
        &BuildOptions::default(),
    )
    .expect("grid builds")
    .0;
    let started = std::time::Instant::now();
    let (map, stats) = build(&grid, h, None, &pseudonormal_winding, None).expect("map builds");
    eprintln!(
        "map: {} cells, {} linear, {} quadratic, {} evaluations, {:.3} s, {:.1} MiB",
        stats.cells,
        stats.linear_cells,
        stats.quadratic_cells,
        stats.evaluations,
        started.elapsed().as_secs_f64(),
        map.memory_bytes() as f64 / 1048576.0
    );
    (grid, map)
}

struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Errors of the map at `n` random points within the band, per field (max, rms), scaled by
/// each field's full-ball scale (1, 1.5/h, 1, 15/h²).
fn errors(grid: &DistanceGrid, map: &VolumeMap, n: usize, seed: u64) -> [(f64, f64); 4] {
    let h = map.support_radius();
    let faces: Vec<[Vec3; 3]> = (0..grid.triangles().len())
        .map(|f| grid.mesh().triangle(floodsph::geometry::FaceId(f as u32)))
        .collect();
    let bounds = grid.mesh().bounds().unwrap().expanded(h);
    let mut rng = SplitMix(seed);
    let mut max = [0.0f64; 4];
    let mut sum = [0.0f64; 4];
    let mut count = 0;
    while count < n {
        let p = bounds.min
            + (bounds.max - bounds.min).component_mul(&Vec3::new(
                rng.next(),
                rng.next(),
                rng.next(),
            ));
        let Some(q) = grid.query(&p) else { continue };
        if q.distance > h {
            continue;
        }
        let Some(got) = map.fields(grid, &p) else {
            panic!("{p:?} within the band has no map");
        };
        let w = if q.signed_distance < 0.0 { 1.0 } else { 0.0 };
        let exact = fields_from_faces(&p, w, &faces, h);
        let e = (got - exact).to_array();
        let parts = [
            e[0].abs(),
            (e[1] * e[1] + e[2] * e[2] + e[3] * e[3]).sqrt() / (1.5 / h),
            e[4..10].iter().map(|v| v * v).sum::<f64>().sqrt(),
            e[10].abs() / (15.0 / (h * h)),
        ];
        for k in 0..4 {
            max[k] = max[k].max(parts[k]);
            sum[k] += parts[k] * parts[k];
        }
        count += 1;
    }
    std::array::from_fn(|k| (max[k], (sum[k] / n as f64).sqrt()))
}

/// Prints the errors and checks them against `(max, rms)` bounds per field.
fn check(name: &str, e: &[(f64, f64); 4], bounds: [(f64, f64); 4]) {
    let names = ["volume", "gradient", "moment", "viscous"];
    for k in 0..4 {
        eprintln!(
            "{name}: {}: max {:.2e} rms {:.2e}",
            names[k], e[k].0, e[k].1
        );
        assert!(
            e[k].0 <= bounds[k].0 && e[k].1 <= bounds[k].1,
            "{name} {}: max {:.2e} rms {:.2e}, bounds {:?}",
            names[k],
            e[k].0,
            e[k].1,
            bounds[k]
        );
    }
}

#[test]
fn box_tank_map_matches_the_exact_integrals() {
    let h = 0.04;
    let (grid, map) = grid_and_map(
        box_mesh(Vec3::zeros(), Vec3::new(1.2, 0.6, 0.3), 2),
        0.02,
        h,
    );
    let e = errors(&grid, &map, 4000, 1);
    // Measured (4 000 points): volume max 4.6e-3 rms 5.3e-4, gradient 3.7e-2 / 3.7e-3, moment
    // 1.7e-2 / 2.0e-3, viscous 3.3e-3 / 4.1e-4 of the whole-ball scale. The largest errors sit
    // within a few hundredths of h of the surface, where the spiky gradient's field has its
    // kink and no particle rests; bounds twice the measurement, so that another seed passes.
    check(
        "box",
        &e,
        [(1e-2, 1.2e-3), (8e-2, 8e-3), (4e-2, 4e-3), (7e-3, 1e-3)],
    );
}

#[test]
fn torus_map_matches_the_exact_integrals() {
    let (grid, map) = grid_and_map(torus(Vec3::new(0.1, -0.2, 0.3), 2.0, 0.6, 48, 24), 0.1, 0.2);
    let e = errors(&grid, &map, 4000, 3);
    // Curved: every cell near the surface has many planes and keeps the 3 nearest in its
    // proxy, so the residual is larger. Measured: volume 8.0e-3 / 9.7e-4, gradient
    // 6.6e-2 / 6.1e-3, moment 3.0e-2 / 3.4e-3, viscous 4.5e-3 / 6.8e-4; bounds twice that.
    check(
        "torus",
        &e,
        [
            (1.6e-2, 2e-3),
            (1.4e-1, 1.3e-2),
            (6e-2, 7e-3),
            (9e-3, 1.4e-3),
        ],
    );
}

/// A ground sheet `[0, 4] × [0, 2]` at z = 0, facing up: the left half two triangles, the right
/// half a 2 × 2 grid of quads, so that with `t_junctions` the seam x = 2 carries a vertex (y = 1)
/// on the left half's edge (the city's ground is tiled so); without, the left half is a 2 × 2
/// grid too.
fn ground(t_junctions: bool) -> TriMesh {
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    let mut quad = |x0: f64, y0: f64, x1: f64, y1: f64| {
        let base = vertices.len() as u32;
        for (x, y) in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)] {
            vertices.push(Vec3::new(x, y, 0.0));
        }
        triangles.push([base, base + 1, base + 2]);
        triangles.push([base, base + 2, base + 3]);
    };
    if t_junctions {
        quad(0.0, 0.0, 2.0, 2.0);
    } else {
        for (x, y) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            quad(x, y, x + 1.0, y + 1.0);
        }
    }
    for (x, y) in [(2.0, 0.0), (3.0, 0.0), (2.0, 1.0), (3.0, 1.0)] {
        quad(x, y, x + 1.0, y + 1.0);
    }
    TriMesh::from_triangles(&vertices, &triangles)
        .expect("valid sheet")
        .0
}

#[test]
fn a_ground_tiled_with_t_junctions_is_exact_along_its_seams() {
    let h = 0.2;
    let (grid, map) = grid_and_map(ground(true), 0.1, h);
    let (_, plain) = grid_and_map(ground(false), 0.1, h);
    // The seam adds no residual cell (only the sheet's border has them, the same in both
    // tilings): the build sees the left half's edge covered by the right half's reversed
    // collinear edges.
    assert_eq!(map.counts(), plain.counts(), "(cells, linear, quadratic)");
    // Over the seam, away from the border, the map is the plane's closed form: exact up to
    // rounding (1e-12 of the scale; an interpolated residual would leave its 1e-3 tolerance).
    let n = Vec3::new(0.0, 0.0, 1.0);
    for k in 0..200 {
        let t = k as f64 / 200.0;
        let p = Vec3::new(2.0 + 0.3 * (t - 0.5), 0.5 + t, 0.95 * h * t);
        let got = map.fields(&grid, &p).expect("mapped");
        // As the proxy evaluates a plane: the signed distance along the outward normal.
        let exact = floodsph::volume_map::half_space(n.dot(&p), &n, h);
        let e = (got - exact).to_array();
        assert!(
            e.iter().all(|v| v.abs() <= 1e-12 * (1.0 + 15.0 / (h * h))),
            "{p:?}: {e:?}"
        );
    }
}

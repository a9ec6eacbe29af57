//! The volume map against the exact surface integrals: at random points of the band of a box
//! tank and a torus (closed meshes, where the inside test of the grid is exact), the map's
//! fields (proxy planes + interpolated residual) against `fields_from_faces` over all faces.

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

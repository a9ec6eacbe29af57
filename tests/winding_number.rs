//! The generalised winding number (issue 16): the fast tree against brute force on closed
//! shapes and on the bundled city closed by its bounding box, the city's inside and outside, and
//! (ignored, `--ignored --nocapture`) the cost at every cell centre of the city's grid band.

use floodsph::distance_grid::{BuildOptions, DistanceGrid, GridParams};
use floodsph::geometry::Vec3;
use floodsph::mesh::generate::{box_mesh, torus, uv_sphere};
use floodsph::mesh::report::analyse;
use floodsph::mesh::winding::{
    Evaluation, WindingTree, ACCURATE_BETA, ACCURATE_MARGIN, FAST_MARGIN,
};
use floodsph::mesh::{load_mesh, LoadedMesh, ObjOptions, TriMesh, UpAxis};
use std::path::PathBuf;

struct SplitMix64(u64);

impl SplitMix64 {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn city() -> LoadedMesh {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/city/city.obj");
    load_mesh(
        path,
        &ObjOptions {
            scale: 1.0,
            up_axis: UpAxis::Y,
        },
    )
    .expect("the bundled city loads")
}

/// The repaired city closed by its bounding box, and its grid (cell 0.6 m, band 1.2 m: the
/// bundled scene's).
fn city_model() -> (LoadedMesh, WindingTree, DistanceGrid) {
    let loaded = city();
    let analysis = analyse(&loaded);
    let tree = WindingTree::of_model(
        &loaded.mesh,
        &analysis.topology.flipped,
        Some(&analysis.closure),
    );
    let params = GridParams {
        cell_size: 0.6,
        band: 1.2,
    };
    let (grid, _) = DistanceGrid::build(loaded.mesh.clone(), &params, &BuildOptions::default())
        .expect("the city's grid builds");
    (loaded, tree, grid)
}

/// Largest |fast − brute force| at β = 2 and at β = ACCURATE_BETA over `points`.
fn errors(tree: &WindingTree, points: &[Vec3]) -> (f64, f64) {
    let mut fast: f64 = 0.0;
    let mut accurate: f64 = 0.0;
    for p in points {
        let exact = tree.brute_force(p);
        fast = fast.max((tree.winding_number(p) - exact).abs());
        accurate = accurate.max((tree.winding_number_with(p, ACCURATE_BETA) - exact).abs());
    }
    (fast, accurate)
}

fn tree_of(mesh: &TriMesh) -> WindingTree {
    WindingTree::of_model(mesh, &[], None)
}

/// Points in the box `[lo, hi]`.
fn random_points(lo: Vec3, hi: Vec3, count: usize, seed: u64) -> Vec<Vec3> {
    let mut rng = SplitMix64(seed);
    (0..count)
        .map(|_| lo + (hi - lo).component_mul(&Vec3::new(rng.unit(), rng.unit(), rng.unit())))
        .collect()
}

#[test]
fn fast_matches_brute_force_on_closed_shapes() {
    // The margins of the inside test are justified by these errors: the largest error
    // measured (on all shapes here and on the city below) must stay below half of FAST_MARGIN
    // at β = 2 and below half of ACCURATE_MARGIN at β = ACCURATE_BETA.
    let shapes = [
        ("box", box_mesh(Vec3::zeros(), Vec3::new(3.0, 2.0, 1.0), 6)),
        ("sphere", uv_sphere(Vec3::zeros(), 1.5, 48, 96)),
        ("torus", torus(Vec3::zeros(), 2.0, 0.6, 96, 48)),
    ];
    for (name, mesh) in &shapes {
        let tree = tree_of(mesh);
        let b = mesh.bounds().unwrap().expanded(1.0);
        let points = random_points(b.min, b.max, 2000, 7);
        let (fast, accurate) = errors(&tree, &points);
        eprintln!(
            "{name} ({} faces): max error {fast:.2e} at β = 2, {accurate:.2e} at β = {ACCURATE_BETA}",
            mesh.face_count()
        );
        assert!(fast < FAST_MARGIN / 2.0, "{name}: {fast}");
        assert!(accurate < ACCURATE_MARGIN / 2.0, "{name}: {accurate}");
        let mut disagreements = 0;
        for p in &points {
            if tree.inside(p) != (tree.brute_force(p) >= 0.5) {
                disagreements += 1;
            }
        }
        assert_eq!(disagreements, 0, "{name}");
    }
    // Inside and outside of the torus: its hole is outside.
    let tree = tree_of(&shapes[2].1);
    assert!(tree.inside(&Vec3::new(2.0, 0.0, 0.0)));
    assert!(!tree.inside(&Vec3::new(0.0, 0.0, 0.0)));
}

#[test]
fn city_closed_by_its_box_inside_and_outside() {
    let (loaded, tree, grid) = city_model();
    // Random points of the grid's band (within 1.2 m of the model): the fast inside test
    // agrees with brute force at every one, and the fast values are within the margin.
    let b = loaded.mesh.bounds().unwrap().expanded(1.2);
    let mut rng = SplitMix64(2016);
    let mut points = Vec::new();
    while points.len() < 3000 {
        let p =
            b.min + (b.max - b.min).component_mul(&Vec3::new(rng.unit(), rng.unit(), rng.unit()));
        if grid.query(&p).is_some() {
            points.push(p);
        }
    }
    let (fast, accurate) = errors(&tree, &points);
    eprintln!("city band, 3000 points: max error {fast:.2e} at β = 2, {accurate:.2e} at β = {ACCURATE_BETA}");
    assert!(fast < FAST_MARGIN / 2.0, "{fast}");
    assert!(accurate < ACCURATE_MARGIN / 2.0, "{accurate}");
    let mut disagreements = 0;
    let mut decided = [0usize; 3];
    for p in &points {
        let (inside, how) = tree.classify(p);
        decided[how as usize] += 1;
        if inside != (tree.brute_force(p) >= 0.5) {
            disagreements += 1;
        }
    }
    eprintln!(
        "decided by the fast value {}, at β = {ACCURATE_BETA} {}, exactly {}",
        decided[0], decided[1], decided[2]
    );
    assert_eq!(disagreements, 0);
    assert_eq!(Evaluation::Fast as usize, 0);

    // The ground slab below z = 0 is inside (w = 1 but for the open building bottoms above it,
    // which add their footprints' solid angles), the streets outside (w ≈ 0), building
    // interiors inside (w > ½: their open bottoms make it 1 − (solid angle of the footprint)/4π).
    for p in [
        Vec3::new(45.0, 5.0, -0.5),
        Vec3::new(100.0, 60.0, -1.0),
        Vec3::new(169.5, 119.5, -0.3),
    ] {
        let w = tree.brute_force(&p);
        assert!((w - 1.0).abs() < 0.05 && tree.inside(&p), "slab {p:?}: {w}");
    }
    for p in [
        Vec3::new(45.0, 5.0, 0.5),
        Vec3::new(45.0, 60.0, 1.0),
        Vec3::new(169.5, 0.5, 0.3),
    ] {
        let w = tree.brute_force(&p);
        assert!(w.abs() < 0.05 && !tree.inside(&p), "street {p:?}: {w}");
    }
    let mut buildings = 0;
    for (object, name) in loaded.objects.iter().enumerate() {
        if !name.starts_with("building_") {
            continue;
        }
        let corners: Vec<Vec3> = (0..loaded.mesh.face_count())
            .filter(|&f| loaded.face_object[f] == object as u32)
            .flat_map(|f| loaded.mesh.triangles[f].map(|i| loaded.mesh.vertices[i as usize]))
            .collect();
        let box_ = floodsph::geometry::Aabb::around(&corners).unwrap();
        let centre = (box_.min + box_.max) * 0.5;
        let low = Vec3::new(centre.x, centre.y, 0.3);
        for p in [centre, low] {
            let w = tree.brute_force(&p);
            assert!(w > 0.5 && tree.inside(&p), "{name} at {p:?}: {w}");
        }
        buildings += 1;
    }
    assert_eq!(buildings, 56);
}

/// The cost the grid build would pay: repair, report and an inside test at every cell centre of
/// the city's band. Run with `cargo test --release --test winding_number -- --ignored
/// --nocapture`.
#[test]
#[ignore]
fn city_band_cost() {
    let started = std::time::Instant::now();
    let loaded = city();
    let analysis = analyse(&loaded);
    let repair_and_report = started.elapsed().as_secs_f64();
    let started = std::time::Instant::now();
    let tree = WindingTree::of_model(
        &loaded.mesh,
        &analysis.topology.flipped,
        Some(&analysis.closure),
    );
    let tree_build = started.elapsed().as_secs_f64();
    let params = GridParams {
        cell_size: 0.6,
        band: 1.2,
    };
    let (grid, _) = DistanceGrid::build(loaded.mesh.clone(), &params, &BuildOptions::default())
        .expect("the city's grid builds");
    let [nx, ny, nz] = grid.dims();
    let origin = grid.origin();
    let mut centres = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = origin + Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * 0.6;
                if grid.query(&p).is_some() {
                    centres.push(p);
                }
            }
        }
    }
    let started = std::time::Instant::now();
    let inside = tree.inside_all(&centres);
    let all = started.elapsed().as_secs_f64();
    // Every n-th centre: a sample of the whole band, not of its lowest layers.
    let stride = (centres.len() / 100_000).max(1);
    let sample: Vec<Vec3> = centres.iter().step_by(stride).copied().collect();
    let started = std::time::Instant::now();
    let mut decided = [0usize; 3];
    for p in &sample {
        decided[tree.classify(p).1 as usize] += 1;
    }
    let one_thread = started.elapsed().as_secs_f64();
    eprintln!(
        "city: repair + report {repair_and_report:.3} s, winding tree ({} triangles with the closure) {tree_build:.3} s",
        tree.triangle_count()
    );
    eprintln!(
        "{} band cell centres: inside test of all in {all:.2} s on {} threads ({:.0} calls/s); one thread {:.0} calls/s; {} inside",
        centres.len(),
        rayon::current_num_threads(),
        centres.len() as f64 / all,
        sample.len() as f64 / one_thread,
        inside.iter().filter(|&&i| i).count()
    );
    eprintln!(
        "of {} points: decided by the fast value {}, at β = {ACCURATE_BETA} {}, exactly {}",
        sample.len(),
        decided[0],
        decided[1],
        decided[2]
    );
}

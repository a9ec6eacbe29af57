//! The grid's inside/outside on models with the defects real city meshes have (issue 16):
//! overlapping and touching closed shells, a building with a face missing, duplicated faces,
//! and the bundled city with 5 % of its faces flipped. At thousands of random points within the
//! band, the grid's sign (pseudonormal, and the winding number in the cells near unreliable
//! faces) against an independent inside test of the union: the generalised winding number
//! summed over every triangle (brute force), `w ≥ ½` inside. The grid's distances, closest
//! points and faces stay the exact nearest ones (tests/distance_grid.rs).

mod common;

use common::{boxes, SplitMix64};
use floodsph::distance_grid::{BuildOptions, DistanceGrid, GridParams};
use floodsph::geometry::{distance_squared_to_triangle, FaceId, Vec3};
use floodsph::mesh::generate::box_mesh;
use floodsph::mesh::report::analyse;
use floodsph::mesh::winding::WindingTree;
use floodsph::mesh::{load_mesh, LoadedMesh, ObjOptions, TriMesh, UpAxis};

/// The grid of `loaded` as `preprocess` builds it (windings repaired, winding-number sign near
/// unreliable faces, or without it for comparison), and the brute-force winding number of the
/// repaired model with its closure.
fn grid_and_truth(loaded: &LoadedMesh, band: f64, winding: bool) -> (DistanceGrid, WindingTree) {
    let analysis = analyse(loaded);
    let mesh = analysis.topology.repaired(&loaded.mesh);
    let mut grid = DistanceGrid::build(
        mesh.clone(),
        &GridParams {
            cell_size: band / 2.0,
            band,
        },
        &BuildOptions::default(),
    )
    .unwrap()
    .0;
    if winding {
        grid.set_winding_sign(&analysis);
    }
    let tree = WindingTree::of_model(&mesh, &[], Some(&analysis.closure));
    (grid, tree)
}

/// Points of the grid's band where the grid's sign differs from the union's, of `count`
/// random points within `band` of the surface; points within `tie` of w = ½ (the hole's
/// patch, where the union's inside is itself a matter of rounding) are left out.
fn wrong_signs(grid: &DistanceGrid, tree: &WindingTree, count: usize, tie: f64) -> usize {
    let mesh = grid.mesh();
    let band = grid.params().band;
    let bounds = mesh.bounds().unwrap().expanded(band);
    let corners: Vec<[Vec3; 3]> = (0..mesh.face_count())
        .map(|f| mesh.triangle(FaceId(f as u32)))
        .collect();
    let mut rng = SplitMix64(2026);
    let (mut checked, mut wrong) = (0, 0);
    while checked < count {
        let p = bounds.min
            + (bounds.max - bounds.min).component_mul(&Vec3::new(
                rng.unit(),
                rng.unit(),
                rng.unit(),
            ));
        let near = corners
            .iter()
            .any(|t| distance_squared_to_triangle(&p, t) <= band * band);
        if !near {
            continue;
        }
        let w = tree.brute_force(&p);
        if (w - 0.5).abs() < tie {
            continue;
        }
        checked += 1;
        let q = grid.query(&p).expect("within the band");
        if (q.signed_distance < 0.0) != (w >= 0.5) {
            wrong += 1;
        }
    }
    wrong
}

/// The case, with and without the winding-number cells: prints both counts and requires 0.
fn check(name: &str, loaded: &LoadedMesh, band: f64, count: usize, tie: f64) {
    let (plain, tree) = grid_and_truth(loaded, band, false);
    let before = wrong_signs(&plain, &tree, count, tie);
    let (grid, tree) = grid_and_truth(loaded, band, true);
    let cells = grid.winding_sign().map_or(0, |s| s.count());
    let after = wrong_signs(&grid, &tree, count, tie);
    eprintln!(
        "{name}: {before} of {count} points with the wrong sign by the pseudonormal alone, \
         {after} with the winding number in {cells} cells"
    );
    assert_eq!(
        after, 0,
        "{name}: {after} of {count} points with the wrong sign"
    );
}

#[test]
fn overlapping_closed_boxes() {
    let a = box_mesh(Vec3::zeros(), Vec3::new(2.0, 2.0, 2.0), 3);
    let b = box_mesh(Vec3::new(1.0, 0.5, 0.5), Vec3::new(3.0, 1.5, 1.5), 2);
    check("overlapping boxes", &boxes(&[a, b]), 0.4, 4000, 0.0);
}

#[test]
fn touching_closed_boxes() {
    // Two buildings sharing a wall plane, as separate closed shells.
    let a = box_mesh(Vec3::zeros(), Vec3::new(2.0, 2.0, 2.0), 2);
    let b = box_mesh(Vec3::new(2.0, 0.0, 0.0), Vec3::new(4.0, 2.0, 3.0), 2);
    check("touching boxes", &boxes(&[a, b]), 0.4, 4000, 0.0);
}

#[test]
fn box_with_a_missing_face() {
    let mut mesh = box_mesh(Vec3::zeros(), Vec3::new(2.0, 2.0, 2.0), 2);
    // Remove the two triangles of one of the top face's quads: a hole of 1 m².
    let top: Vec<usize> = (0..mesh.triangles.len())
        .filter(|&f| {
            let t = mesh.triangle(FaceId(f as u32));
            t.iter().all(|v| v.z == 2.0 && v.x <= 1.0 && v.y <= 1.0)
        })
        .collect();
    assert_eq!(top.len(), 2);
    for &f in top.iter().rev() {
        mesh.triangles.remove(f);
    }
    // Near the hole the union's inside is the winding number's fractional field: points
    // within 1e-3 of w = ½ are left out.
    check(
        "box with a missing face",
        &LoadedMesh::from_mesh(mesh, "box"),
        0.4,
        4000,
        1e-3,
    );
}

#[test]
fn box_with_duplicated_faces() {
    let mut mesh = box_mesh(Vec3::zeros(), Vec3::new(2.0, 2.0, 2.0), 2);
    let copies: Vec<[u32; 3]> = mesh.triangles[..4].to_vec();
    mesh.triangles.extend(copies);
    check(
        "box with duplicated faces",
        &LoadedMesh::from_mesh(mesh, "box"),
        0.4,
        4000,
        0.0,
    );
}

/// The grid of the model as `preprocess` builds it, and the number of winding-number cells.
fn preprocessed(loaded: &LoadedMesh, band: f64) -> (DistanceGrid, u64) {
    let analysis = analyse(loaded);
    let mesh = analysis.topology.repaired(&loaded.mesh);
    let params = GridParams {
        cell_size: band / 2.0,
        band,
    };
    let mut grid = DistanceGrid::build(mesh, &params, &BuildOptions::default())
        .unwrap()
        .0;
    let cells = grid.set_winding_sign(&analysis);
    (grid, cells)
}

#[test]
fn building_without_a_floor_on_the_ground() {
    // As city models are made: a box without its bottom standing on a ground sheet. Its open
    // bottom edges rest on the ground, so no cell near it needs the winding number, and outside the
    // building (where water can be) the grid's sign agrees with the union's winding number.
    let ground = box_mesh(Vec3::new(-4.0, -4.0, -1.0), Vec3::new(6.0, 6.0, 0.0), 4);
    let mut building = box_mesh(Vec3::zeros(), Vec3::new(2.0, 2.0, 3.0), 2);
    building
        .triangles
        .retain(|t| !t.iter().all(|&v| building.vertices[v as usize].z == 0.0));
    let ground_top = TriMesh {
        triangles: ground
            .triangles
            .iter()
            .copied()
            .filter(|t| t.iter().all(|&v| ground.vertices[v as usize].z == 0.0))
            .collect(),
        vertices: ground.vertices.clone(),
    };
    let (_, ground_cells) = preprocessed(&boxes(std::slice::from_ref(&ground_top)), 0.4);
    let loaded = boxes(&[ground_top, building]);
    let (grid, cells) = preprocessed(&loaded, 0.4);
    // The ground's rim (closed by the closure) has its cells; the building adds none.
    assert_eq!(
        cells, ground_cells,
        "the building's open bottom rests on the ground"
    );
    let analysis = analyse(&loaded);
    let tree = WindingTree::of_model(
        &analysis.topology.repaired(&loaded.mesh),
        &[],
        Some(&analysis.closure),
    );
    let mut rng = SplitMix64(11);
    let mut checked = 0;
    while checked < 2000 {
        let p = Vec3::new(
            -3.0 + 8.0 * rng.unit(),
            -3.0 + 8.0 * rng.unit(),
            -0.4 + 3.8 * rng.unit(),
        );
        let in_building = (0.0..2.0).contains(&p.x) && (0.0..2.0).contains(&p.y) && p.z < 3.0;
        let Some(q) = grid.query(&p) else { continue };
        if in_building {
            continue;
        }
        checked += 1;
        assert_eq!(
            q.signed_distance < 0.0,
            tree.brute_force(&p) >= 0.5,
            "sign at {p:?}"
        );
    }
}

#[test]
fn city_with_five_percent_flipped() {
    // The repair restores every flipped face of the bundled city, so its grid (distances,
    // faces, signs) is the clean city's; the pseudonormal of the unrepaired mesh is printed
    // for comparison. The clean city's cells near its holes that do not rest on the ground.
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/city/city.obj");
    let options = ObjOptions {
        scale: 1.0,
        up_axis: UpAxis::Y,
    };
    let clean = load_mesh(&path, &options).unwrap();
    let mut flipped = clean.clone();
    let mut rng = SplitMix64(5);
    for f in 0..flipped.mesh.triangles.len() {
        if rng.unit() < 0.05 {
            flipped.mesh.triangles[f].swap(1, 2);
        }
    }
    let band = 1.2;
    let (clean_grid, clean_cells) = preprocessed(&clean, band);
    let (grid, cells) = preprocessed(&flipped, band);
    let raw = DistanceGrid::build(
        flipped.mesh.clone(),
        &GridParams {
            cell_size: band / 2.0,
            band,
        },
        &BuildOptions::default(),
    )
    .unwrap()
    .0;
    let bounds = clean.mesh.bounds().unwrap();
    let (mut checked, mut wrong, mut unrepaired) = (0, 0, 0);
    let mut rng = SplitMix64(2026);
    while checked < 20_000 {
        let p = bounds.min
            + (bounds.max - bounds.min).component_mul(&Vec3::new(
                rng.unit(),
                rng.unit(),
                rng.unit(),
            ));
        let Some(truth) = clean_grid.query(&p) else {
            continue;
        };
        checked += 1;
        let q = grid.query(&p).unwrap();
        if q != truth {
            wrong += 1;
        }
        if (raw.query(&p).unwrap().signed_distance < 0.0) != (truth.signed_distance < 0.0) {
            unrepaired += 1;
        }
    }
    eprintln!(
        "city, 5 % flipped: {unrepaired} of {checked} points with the wrong sign unrepaired, \
         {wrong} repaired; winding-number cells {cells} (clean city {clean_cells})"
    );
    assert_eq!(wrong, 0);
    assert_eq!(cells, clean_cells);
    assert!(
        unrepaired > 0,
        "the flips must matter for the test to mean anything"
    );
}

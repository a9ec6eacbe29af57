//! Orientation repair and the mesh report on the bundled city and on boxes with the defects real
//! models have (issue 16): flipped faces, overlapping and touching closed shells, a hole,
//! duplicated faces. Each box case also checks the fast inside test against brute force.

mod common;

use common::{boxes, SplitMix64};
use floodsph::geometry::{distance_squared_to_triangle, FaceId, Vec3};
use floodsph::mesh::generate::box_mesh;
use floodsph::mesh::report::{analyse, MeshReport, Overlap};
use floodsph::mesh::winding::WindingTree;
use floodsph::mesh::{load_mesh, LoadedMesh, ObjOptions, TriMesh, UpAxis};
use std::path::PathBuf;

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

fn flip(mesh: &mut TriMesh, face: u32) {
    mesh.triangles[face as usize].swap(1, 2);
}

#[test]
fn city_with_five_percent_flipped_is_restored_exactly() {
    let clean = city();
    let analysis = analyse(&clean);
    assert_eq!(analysis.report.flipped.count, 0, "{}", analysis.report);
    // The basin's three walls are one OBJ group and touch face to face where the west wall
    // meets the north and south walls: 24 faces (3 storeys × 1 bay, twice, at each end) are the
    // same rectangles twice, in opposite windings. Either pairing gives the same winding number,
    // so no rule can tell which copy was flipped: the repair keeps what it finds there.
    let undetermined: Vec<u32> = analysis
        .report
        .undetermined
        .examples
        .iter()
        .map(|f| f.face)
        .collect();
    assert_eq!(analysis.report.undetermined.count, 24);
    for &f in &undetermined {
        assert_eq!(clean.object_of(FaceId(f)), "basin");
    }
    let topology = &analysis.topology;
    let mut candidates: Vec<u32> = (0..clean.mesh.face_count() as u32)
        .filter(|&f| topology.shells[topology.face_shell[f as usize] as usize].determined)
        .collect();
    assert_eq!(candidates.len(), 23_898 - 24);
    // 5 % of them, by a partial Fisher-Yates shuffle: 1 194 faces.
    let n = (candidates.len() as f64 * 0.05).round() as usize;
    assert_eq!(n, 1194);
    let mut rng = SplitMix64(16);
    for i in 0..n {
        let j = i + (rng.next_u64() % (candidates.len() - i) as u64) as usize;
        candidates.swap(i, j);
    }
    let mut chosen = candidates[..n].to_vec();
    chosen.sort_unstable();
    let mut perturbed = clean.clone();
    for &f in &chosen {
        flip(&mut perturbed.mesh, f);
    }
    let started = std::time::Instant::now();
    let repaired = analyse(&perturbed);
    eprintln!(
        "city, {n} faces flipped: analysis in {:.3} s; {}",
        started.elapsed().as_secs_f64(),
        repaired.report
    );
    // Exactly the flipped faces are reported, and the repair restores every winding: the same
    // triangles, so the same hash, so the same grid as the clean city's.
    assert_eq!(repaired.report.flipped.count, n);
    let flipped: Vec<u32> = (0..perturbed.mesh.face_count() as u32)
        .filter(|&f| repaired.topology.flipped[f as usize])
        .collect();
    assert_eq!(flipped, chosen);
    let restored = repaired.topology.repaired(&perturbed.mesh);
    assert_eq!(restored.triangles, clean.mesh.triangles);
    assert_eq!(restored.hash(), clean.mesh.hash());
    // The examples name the first flipped faces with their OBJ lines.
    let first = repaired.report.flipped.examples[0];
    assert_eq!(first.face, chosen[0]);
    assert_eq!(first.source, clean.face_source[chosen[0] as usize]);
    assert!(repaired.report.defects()[0].starts_with("1194 flipped faces: face"));
}

#[test]
fn city_report_counts() {
    let analysis = analyse(&city());
    let r = &analysis.report;
    eprintln!("city: {r}");
    for line in r.defects() {
        eprintln!("  {line}");
    }
    // 23 898 faces in 58 objects (ground, basin, 56 buildings).
    assert_eq!((r.faces, r.objects), (23_898, 58));
    // The ground's rim (290 edges of 2 m tiles around 170 m × 120 m) is closed by the box.
    assert_eq!(r.closure_edges, 290);
    // Roofs are single quads on façades split into bays: T-junctions link them.
    assert!(r.t_junction_links > 1000, "{}", r.t_junction_links);
    // The open bottoms of the buildings and of the basin walls are holes (the ground under
    // them is another object), and the touching basin walls make non-manifold edges: the city
    // is not --strict clean, and says so.
    assert_eq!(r.open_edges.count, 1043);
    assert_eq!(r.non_manifold_edges.count, 18);
    assert_eq!(r.duplicated_faces.count, 0);
    assert_eq!(r.degenerate_faces.count, 0);
    assert!(r.overlapping_shells.is_empty());
    assert_eq!(r.defect_count(), 1043 + 18);
    // The report survives its JSON form.
    let back = MeshReport::from_json(&r.to_json()).unwrap();
    assert_eq!(&back, r);
    let mut other = r.to_json();
    other = other.replacen("\"version\":1", "\"version\":9", 1);
    assert!(MeshReport::from_json(&other)
        .unwrap_err()
        .to_string()
        .contains("version 9"));
}

/// Random points within `within` of the surface of `mesh` (brute-force distances), from the
/// mesh's box grown by `within`.
fn points_near(mesh: &TriMesh, within: f64, count: usize, seed: u64) -> Vec<Vec3> {
    let bounds = mesh.bounds().unwrap().expanded(within);
    let mut rng = SplitMix64(seed);
    let corners: Vec<[Vec3; 3]> = (0..mesh.face_count())
        .map(|f| mesh.triangle(FaceId(f as u32)))
        .collect();
    let mut points = Vec::with_capacity(count);
    while points.len() < count {
        let p = bounds.min
            + (bounds.max - bounds.min).component_mul(&Vec3::new(
                rng.unit(),
                rng.unit(),
                rng.unit(),
            ));
        let d2 = corners
            .iter()
            .map(|t| distance_squared_to_triangle(&p, t))
            .fold(f64::INFINITY, f64::min);
        if d2 <= within * within {
            points.push(p);
        }
    }
    points
}

/// Checks the fast inside test of the repaired model against brute force at `count` points
/// within 1 m of the surface; returns the number of points excluded for being within
/// `tie` of w = ½.
fn inside_agrees_with_brute_force(loaded: &LoadedMesh, count: usize, tie: f64) -> usize {
    let analysis = analyse(loaded);
    let tree = WindingTree::of_model(
        &loaded.mesh,
        &analysis.topology.flipped,
        Some(&analysis.closure),
    );
    let mut excluded = 0;
    let mut max_error: f64 = 0.0;
    for p in points_near(&loaded.mesh, 1.0, count, 99) {
        let exact = tree.brute_force(&p);
        max_error = max_error.max((tree.winding_number(&p) - exact).abs());
        if (exact - 0.5).abs() < tie {
            excluded += 1;
            continue;
        }
        assert_eq!(tree.inside(&p), exact >= 0.5, "at {p:?}: w = {exact}");
    }
    eprintln!("{count} points: max |fast − brute force| = {max_error:.2e}, {excluded} excluded");
    excluded
}

#[test]
fn overlapping_boxes_are_two_intersecting_shells() {
    let a = box_mesh(Vec3::zeros(), Vec3::new(2.0, 2.0, 2.0), 3);
    let b = box_mesh(Vec3::new(1.0, 0.5, 0.5), Vec3::new(3.0, 1.5, 1.5), 2);
    let mut loaded = boxes(&[a, b]);
    // One face of each flipped: found and repaired per shell.
    flip(&mut loaded.mesh, 5);
    flip(&mut loaded.mesh, 60);
    let r = analyse(&loaded).report;
    assert_eq!((r.shells, r.closed_shells), (2, 2), "{r}");
    assert_eq!(r.flipped.count, 2);
    assert_eq!(r.overlapping_shells.len(), 1);
    assert_eq!(r.overlapping_shells[0].kind, Overlap::Intersecting);
    assert_eq!(r.open_edges.count + r.non_manifold_edges.count, 0);
    // Where they overlap w = 2: inside.
    assert_eq!(inside_agrees_with_brute_force(&loaded, 3000, 1e-9), 0);
}

#[test]
fn touching_boxes_are_two_touching_shells() {
    // Side by side, sharing the plane x = 1 (and the corner vertices there), split differently
    // so that they share no edge.
    let a = box_mesh(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0), 2);
    let b = box_mesh(Vec3::new(1.0, 0.0, 0.0), Vec3::new(2.0, 1.0, 1.0), 3);
    let loaded = boxes(&[a, b.clone()]);
    let r = analyse(&loaded).report;
    assert_eq!((r.shells, r.closed_shells), (2, 2), "{r}");
    assert_eq!(r.overlapping_shells.len(), 1);
    assert_eq!(r.overlapping_shells[0].kind, Overlap::Touching);
    assert_eq!(r.defect_count(), 1);
    // A box inside another, apart from it: contained.
    let inner = box_mesh(Vec3::repeat(0.25), Vec3::repeat(0.75), 1);
    let outer = box_mesh(Vec3::zeros(), Vec3::repeat(1.0), 2);
    let r = analyse(&boxes(&[outer, inner])).report;
    assert_eq!(r.overlapping_shells.len(), 1, "{r}");
    assert_eq!(r.overlapping_shells[0].kind, Overlap::Contained);
    // The inner box is named first.
    assert!(r.overlapping_shells[0].faces[0].face >= 24);
    assert_eq!(inside_agrees_with_brute_force(&loaded, 3000, 1e-9), 0);
}

#[test]
fn box_with_a_missing_face_is_one_open_shell() {
    let full = box_mesh(Vec3::zeros(), Vec3::new(2.0, 1.0, 1.0), 2);
    // The first 8 triangles are the top (+z) face: drop them.
    let (mesh, _) = TriMesh::from_triangles(&full.vertices, &full.triangles[8..]).unwrap();
    let mut loaded = LoadedMesh::from_mesh(mesh, "open box");
    flip(&mut loaded.mesh, 3);
    let r = analyse(&loaded).report;
    // The hole's rim: 2 edges on each of its 4 sides. It lies on the box's lateral faces, but
    // each rim edge's face is a side wall in that plane: no skirt, the hole stays open.
    assert_eq!((r.shells, r.closed_shells), (1, 0), "{r}");
    assert_eq!(r.open_edges.count, 8);
    assert_eq!(r.closure_edges, 0);
    assert_eq!(r.flipped.count, 1);
    // Across the hole w takes every value between 0 and 1; the inside test agrees with brute
    // force except within 1e-9 of ½, where the tree's exact sum and the brute force (the same
    // terms in another order, which differ by about 1e-15) may round differently.
    let excluded = inside_agrees_with_brute_force(&loaded, 3000, 1e-9);
    assert!(excluded <= 1, "{excluded}");
}

#[test]
fn box_with_duplicated_faces() {
    let full = box_mesh(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0), 2);
    let mut triangles = full.triangles.clone();
    // Three copies: the same, the same rotated, and reversed.
    let [a, b, c] = triangles[0];
    triangles.push([a, b, c]);
    let [a, b, c] = triangles[20];
    triangles.push([b, c, a]);
    let [a, b, c] = triangles[40];
    triangles.push([a, c, b]);
    let (mesh, _) = TriMesh::from_triangles(&full.vertices, &triangles).unwrap();
    let loaded = LoadedMesh::from_mesh(mesh, "box");
    let r = analyse(&loaded).report;
    // The copies are counted and kept out of the adjacency: the box stays one closed shell with
    // no flipped face and no non-manifold edge; each copy is a shell of its own.
    assert_eq!(r.duplicated_faces.count, 3, "{r}");
    let copies: Vec<u32> = r.duplicated_faces.examples.iter().map(|f| f.face).collect();
    assert_eq!(copies, vec![48, 49, 50]);
    assert_eq!((r.shells, r.closed_shells), (4, 1));
    assert_eq!(
        r.flipped.count + r.non_manifold_edges.count + r.open_edges.count,
        0
    );
    assert_eq!(r.defect_count(), 3);
    assert_eq!(inside_agrees_with_brute_force(&loaded, 3000, 1e-9), 0);
}

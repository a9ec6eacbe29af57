//! COLLADA export judged by real tools: the official 1.4.1 schema (xmllint), OpenCOLLADA's
//! DAEValidator, assimp and pycollada (tests/collada/validators.rs says what each checks).
//! Hand-broken files in tests/data/collada/ prove the checks can fail.
//!
//! Needs the Debian packages libxml2-utils, opencollada-tools, assimp-utils and the test venv
//! with pycollada==0.8: `make test` installs them; a missing one fails loudly.

#[path = "common/collada_check.rs"]
mod collada_check;
mod common;
#[path = "collada/validators.rs"]
mod validators;

use collada_check::{assert_all_pass, judge, pycollada_report, u64s, Expected};
use floodsph::collada::{surface_from_model, write_collada, ColladaOptions, Look, UpAxis};
use floodsph::geometry::Vec3;
use floodsph::surface_mesh::SurfaceMesh;
use serde_json::Value;
use std::path::{Path, PathBuf};
use validators::{assimp_info, dae_validator, empty_libraries, xmllint_schema};

const PINNED: &str = "2026-01-31T12:00:00Z";

/// A wavy water sheet over [0, 10] × [0, 8], `cells` × `cells` quads, counter-clockwise from
/// above, with the analytic unit normals of z = 0.5 + 0.1 sin(x) cos(y).
fn water_sheet(cells: u32) -> SurfaceMesh {
    let mut mesh = SurfaceMesh::default();
    for j in 0..=cells {
        for i in 0..=cells {
            let x = 10.0 * i as f64 / cells as f64;
            let y = 8.0 * j as f64 / cells as f64;
            let z = 0.5 + 0.1 * x.sin() * y.cos();
            let normal =
                Vec3::new(-0.1 * x.cos() * y.cos(), 0.1 * x.sin() * y.sin(), 1.0).normalize();
            mesh.positions.push([x as f32, y as f32, z as f32]);
            mesh.normals
                .push([normal.x as f32, normal.y as f32, normal.z as f32]);
        }
    }
    let row = cells + 1;
    for j in 0..cells {
        for i in 0..cells {
            let a = j * row + i;
            mesh.triangles.push([a, a + 1, a + row + 1]);
            mesh.triangles.push([a, a + row + 1, a + row]);
        }
    }
    mesh
}

/// A box-shaped building, [2, 4] × [3, 5] × [0, 3], as the model's OBJ loader gives it (f64
/// vertices, outward counter-clockwise triangles), converted with area-weighted normals.
fn building() -> SurfaceMesh {
    let vertices: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { 2.0 } else { 4.0 },
                if i & 2 == 0 { 3.0 } else { 5.0 },
                if i & 4 == 0 { 0.0 } else { 3.0 },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let triangles: Vec<[u32; 3]> = quads
        .iter()
        .flat_map(|[a, b, c, d]| [[*a, *b, *c], [*a, *c, *d]])
        .collect();
    surface_from_model(&vertices, &triangles).expect("a valid box")
}

fn options(up_axis: UpAxis) -> ColladaOptions {
    let mut options = ColladaOptions::with_timestamp(PINNED);
    options.up_axis = up_axis;
    options
}

fn write(
    path: &Path,
    water: Option<&SurfaceMesh>,
    model: Option<&SurfaceMesh>,
    options: &ColladaOptions,
) {
    let file = std::fs::File::create(path).expect("creating the test file");
    write_collada(file, water, model, options).expect("writing COLLADA");
}

#[test]
fn water_and_model_pass_every_validator() {
    let dir = tempfile::tempdir().unwrap();
    let (water, model) = (water_sheet(20), building());
    for up_axis in [UpAxis::ZUp, UpAxis::YUp] {
        let path = dir.path().join(format!("flood-{up_axis}.dae"));
        write(&path, Some(&water), Some(&model), &options(up_axis));
        let expected = [
            Expected {
                id: "water-mesh",
                mesh: &water,
            },
            Expected {
                id: "model-mesh",
                mesh: &model,
            },
        ];
        assert_all_pass(&judge(&path, &expected, up_axis), &path);
        assert_eq!(empty_libraries(&path), 0);
    }
}

#[test]
fn materials_and_asset_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flood.dae");
    let mut options = options(UpAxis::ZUp);
    options.modified = "2026-02-01T08:30:00Z".into();
    options.water_name = "water_0042".into();
    write(&path, Some(&water_sheet(4)), Some(&building()), &options);
    let report = pycollada_report(&path);
    assert_eq!(report["unit_name"], "meter");
    assert_eq!(report["unit_meter"], 1.0);
    assert_eq!(report["created"], "2026-01-31T12:00:00+00:00");
    assert_eq!(report["modified"], "2026-02-01T08:30:00+00:00");
    let tool = format!("floodsph {}", env!("CARGO_PKG_VERSION"));
    assert_eq!(report["authoring_tools"], serde_json::json!([tool]));
    assert_eq!(report["geometries"][0]["name"], "water_0042");
    let materials = report["materials"].as_array().unwrap();
    let water = &materials[0];
    assert_eq!(water["id"], "water-material");
    assert_eq!(water["shading"], "blinn");
    assert_eq!(water["opaque_mode"], "A_ONE");
    // Opacity under A_ONE is alpha(transparent) × transparency: 1 × 0.6 (the f32 0.6 written
    // shortest as "0.6", read back as the double 0.6).
    assert_eq!(water["transparent"][3], 1.0);
    assert_eq!(
        water["transparency"].as_f64().unwrap() as f32,
        Look::WATER.opacity
    );
    let diffuse: Vec<f32> = water["diffuse"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(diffuse, [0.1, 0.35, 0.75, 1.0]);
    let model = &materials[1];
    assert_eq!(model["id"], "model-material");
    assert_eq!(model["shading"], "lambert");
    assert_eq!(model["diffuse"], serde_json::json!([0.6, 0.6, 0.6, 1.0]));
    assert_eq!(model["transparent"], Value::Null);
}

#[test]
fn y_up_and_z_up_files_hold_the_same_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let (water, model) = (water_sheet(6), building());
    let z_path = dir.path().join("z.dae");
    let y_path = dir.path().join("y.dae");
    write(&z_path, Some(&water), Some(&model), &options(UpAxis::ZUp));
    write(&y_path, Some(&water), Some(&model), &options(UpAxis::YUp));
    let (z, y) = (pycollada_report(&z_path), pycollada_report(&y_path));
    assert_eq!(z["up_axis"], "Z_UP");
    assert_eq!(y["up_axis"], "Y_UP");
    // Undo Y_UP's rotation, (x, y, z) -> (x, z, -y), on what pycollada read: a Y-up (x', y',
    // z') is the world's (x', -z', y'). Negation and swaps are exact in f32, so the values must
    // match bit for bit (including 0.0 vs -0.0: -(-0.0) is 0.0).
    let to_world = |bits: Vec<u64>| -> Vec<u32> {
        bits.chunks(3)
            .flat_map(|c| {
                let [x, y, z] = [c[0], c[1], c[2]].map(|b| f32::from_bits(b as u32));
                [x, -z, y].map(f32::to_bits)
            })
            .collect()
    };
    let raw = |bits: Vec<u64>| -> Vec<u32> { bits.into_iter().map(|b| b as u32).collect() };
    for g in 0..2 {
        for field in ["positions_bits", "normals_bits"] {
            let z_values = raw(u64s(&z["geometries"][g]["primitives"][0][field]));
            let y_values = to_world(u64s(&y["geometries"][g]["primitives"][0][field]));
            assert_eq!(z_values, y_values, "geometry {g} {field}");
        }
    }
    // assimp applies <up_axis> itself (it converts to Y up): both files give the same box.
    let (z_verdict, z_info) = assimp_info(&z_path);
    let (y_verdict, y_info) = assimp_info(&y_path);
    assert!(
        z_verdict.ok && y_verdict.ok,
        "{}\n{}",
        z_verdict.output,
        y_verdict.output
    );
    assert_eq!(z_info.minimum, y_info.minimum);
    assert_eq!(z_info.maximum, y_info.maximum);
    // In Y up the world's height (model top, z = 3) is assimp's +y; world y in [0, 8] is -z.
    assert_eq!(z_info.maximum[1], 3.0);
    assert_eq!(z_info.minimum[2], -8.0);
}

#[test]
fn pinned_dates_give_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (water, model) = (water_sheet(10), building());
    let first = dir.path().join("first.dae");
    let second = dir.path().join("second.dae");
    write(&first, Some(&water), Some(&model), &options(UpAxis::YUp));
    std::thread::sleep(std::time::Duration::from_millis(1100));
    write(&second, Some(&water), Some(&model), &options(UpAxis::YUp));
    assert!(common::same_bytes(&first, &second));
    // And the dates are really in the file: another pin gives other bytes.
    let mut later = options(UpAxis::YUp);
    later.modified = "2026-02-01T00:00:00Z".into();
    write(&second, Some(&water), Some(&model), &later);
    assert!(!common::same_bytes(&first, &second));
}

#[test]
fn empty_water_gives_a_valid_model_only_file() {
    let dir = tempfile::tempdir().unwrap();
    let model = building();
    let empty = SurfaceMesh::default();
    let path = dir.path().join("model-only.dae");
    write(&path, Some(&empty), Some(&model), &options(UpAxis::ZUp));
    let expected = [Expected {
        id: "model-mesh",
        mesh: &model,
    }];
    assert_all_pass(&judge(&path, &expected, UpAxis::ZUp), &path);
    assert_eq!(empty_libraries(&path), 0);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        !text.contains("water"),
        "no trace of the water in a model-only file"
    );

    // No water at all is the same file.
    let none = dir.path().join("model-only-none.dae");
    write(&none, None, Some(&model), &options(UpAxis::ZUp));
    assert!(common::same_bytes(&path, &none));
}

#[test]
fn water_only_file_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    let water = water_sheet(8);
    let path = dir.path().join("water-only.dae");
    write(
        &path,
        Some(&water),
        Some(&SurfaceMesh::default()),
        &options(UpAxis::YUp),
    );
    let expected = [Expected {
        id: "water-mesh",
        mesh: &water,
    }];
    assert_all_pass(&judge(&path, &expected, UpAxis::YUp), &path);
    assert_eq!(empty_libraries(&path), 0);
}

/// The meshes the hand-broken fixtures were made from (see tests/data/collada/README.md).
fn fixture_meshes() -> (SurfaceMesh, SurfaceMesh) {
    (water_sheet(2), building())
}

/// Prints the file the fixtures were edited from:
/// `cargo test --release --test collada -- --ignored print_fixture_base --nocapture`.
#[test]
#[ignore = "regenerates the base of the hand-broken fixtures"]
fn print_fixture_base() {
    let (water, model) = fixture_meshes();
    let mut bytes = Vec::new();
    write_collada(
        &mut bytes,
        Some(&water),
        Some(&model),
        &options(UpAxis::ZUp),
    )
    .unwrap();
    print!("{}", String::from_utf8(bytes).unwrap());
}

fn fixture(name: &str) -> PathBuf {
    common::data(&format!("collada/{name}"))
}

#[test]
fn hand_broken_files_are_caught() {
    let (water, model) = fixture_meshes();
    let expected = [
        Expected {
            id: "water-mesh",
            mesh: &water,
        },
        Expected {
            id: "model-mesh",
            mesh: &model,
        },
    ];
    // Which tool flags which fault (true = passes). Each file fails at least one tool, and the
    // table records every tool's blind spots, so a change in a tool shows up here.
    let table: [(&str, [bool; 4]); 7] = [
        //                                      xmllint DAEValid. assimp pycollada
        // xmllint sees only a well-typed anyURI; assimp loads it, silently dropping the mesh.
        ("broken-dangling-geometry.dae", [true, false, false, false]),
        ("broken-dangling-source.dae", [true, false, false, false]),
        // The schema cannot relate a count to the data; assimp checks <p> and array lengths.
        ("broken-triangle-count.dae", [true, true, false, false]),
        ("broken-array-count.dae", [true, true, false, false]),
        // Only the harness's own count pass over pycollada's parse catches this one.
        ("broken-accessor-count.dae", [true, true, true, false]),
        // assimp and pycollada resolve ids first-come and load the duplicate unharmed.
        ("broken-duplicate-id.dae", [false, false, true, true]),
        // pycollada reads an unknown up axis as Y_UP; the harness flags the axis it expected.
        ("broken-up-axis.dae", [false, false, true, false]),
    ];
    let mut report = String::new();
    let mut wrong = false;
    for (name, wanted) in table {
        let path = fixture(name);
        assert!(path.exists(), "missing fixture {}", path.display());
        assert!(
            wanted.contains(&false),
            "{name}: a fixture must fail some tool"
        );
        let verdicts = judge(&path, &expected, UpAxis::ZUp);
        let got: Vec<bool> = verdicts.iter().map(|v| v.ok).collect();
        report.push_str(&format!("{name}: {got:?} (expected {wanted:?})\n"));
        if got != wanted {
            wrong = true;
            for v in &verdicts {
                report.push_str(&format!(
                    "  {} ok={}: {}\n",
                    v.tool,
                    v.ok,
                    v.output.lines().take(6).collect::<Vec<_>>().join(" | ")
                ));
            }
        }
    }
    assert!(
        !wrong,
        "validators judged the broken fixtures otherwise:\n{report}"
    );
    // The same harness passes the unbroken original of the fixtures.
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.dae");
    write(&good, Some(&water), Some(&model), &options(UpAxis::ZUp));
    assert_all_pass(&judge(&good, &expected, UpAxis::ZUp), &good);
}

#[test]
fn large_mesh_passes_the_schema_and_assimp() {
    // 650 × 650 cells: 423 801 vertices, 845 000 triangles, a 44 MB file whose text nodes pass
    // libxml2's 10 MB default limit: without --huge xmllint stops half-way ("Extra content at
    // the end of the document"), which is why every xmllint call here and in docs/collada.md
    // passes --huge. DAEValidator lifts the limit itself.
    let dir = tempfile::tempdir().unwrap();
    let water = water_sheet(650);
    let path = dir.path().join("large.dae");
    write(
        &path,
        Some(&water),
        Some(&building()),
        &options(UpAxis::ZUp),
    );
    let xmllint = xmllint_schema(&path);
    assert!(xmllint.ok, "{}", xmllint.output);
    let limited = validators::xmllint_schema_with(&path, false);
    assert!(
        !limited.ok,
        "xmllint without --huge accepted a 44 MB file: {}",
        limited.output
    );
    let dae = dae_validator(&path);
    assert!(dae.ok, "{}", dae.output);
    let (verdict, info) = assimp_info(&path);
    assert!(verdict.ok, "{}", verdict.output);
    assert_eq!(info.meshes[0].vertices, water.positions.len());
    assert_eq!(info.meshes[0].faces, water.triangles.len());
}

/// Blender's own COLLADA importer (what artists use). Ignored by default: it needs Debian's
/// `blender` package (3.4, ~200 packages), which `make test` does not install. Run it with
/// `apt-get install blender` and
/// `cargo test --release --test collada -- --ignored blender_imports_both_up_axes`.
#[test]
#[ignore = "needs Debian's blender package; see the doc comment"]
fn blender_imports_both_up_axes() {
    let blender = PathBuf::from("/usr/bin/blender");
    assert!(
        blender.exists(),
        "/usr/bin/blender is missing: `apt-get install blender` (Debian bookworm: 3.4.1)"
    );
    let dir = tempfile::tempdir().unwrap();
    let (water, model) = (water_sheet(20), building());
    for up_axis in [UpAxis::ZUp, UpAxis::YUp] {
        let path = dir.path().join(format!("blender-{up_axis}.dae"));
        write(&path, Some(&water), Some(&model), &options(up_axis));
        let output = std::process::Command::new(&blender)
            .args(["-b", "--factory-startup", "--python"])
            .arg(common::repo().join("tests/collada/blender_import.py"))
            .arg("--")
            .arg(&path)
            .output()
            .expect("running blender");
        let stdout = String::from_utf8_lossy(&output.stdout);
        let line = stdout
            .lines()
            .find_map(|l| l.strip_prefix("FLOODSPH-REPORT "))
            .unwrap_or_else(|| panic!("no report from blender:\n{stdout}"));
        let report: Value = serde_json::from_str(line).unwrap();
        assert_eq!(
            report["result"],
            serde_json::json!(["FINISHED"]),
            "{up_axis}"
        );
        let objects = report["objects"].as_array().unwrap();
        let names: Vec<&str> = objects
            .iter()
            .map(|o| o["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["model", "water"], "{up_axis}");
        for (object, mesh, alpha) in [(&objects[0], &model, 1.0f32), (&objects[1], &water, 0.6)] {
            assert_eq!(object["vertices"], mesh.positions.len(), "{up_axis}");
            assert_eq!(object["faces"], mesh.triangles.len(), "{up_axis}");
            assert_eq!(object["material"], object["name"], "{up_axis}");
            assert_eq!(object["alpha"].as_f64().unwrap() as f32, alpha, "{up_axis}");
            assert_eq!(object["custom_normals"], true, "{up_axis}");
            common::assert_blender_world(object, mesh, &up_axis.to_string());
        }
    }
}

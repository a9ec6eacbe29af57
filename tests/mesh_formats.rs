//! STL and glTF meshes through `load_mesh` (issue 16): a box written as binary STL, ASCII STL,
//! glTF with a data-URI buffer, glTF with an external buffer and GLB loads as the same
//! triangles as the OBJ box; node transforms and mirroring; object names; and malformed files
//! refused with a one-line message naming the position, never a panic.

use base64::Engine as _;
use floodsph::geometry::Vec3;
use floodsph::mesh::generate::box_mesh;
use floodsph::mesh::report::analyse;
use floodsph::mesh::{load_mesh, LoadedMesh, MeshError, ObjOptions, SourceUnit, TriMesh, UpAxis};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const Z_UP: ObjOptions = ObjOptions {
    scale: 1.0,
    up_axis: UpAxis::Z,
};

fn the_box() -> TriMesh {
    box_mesh(Vec3::new(-1.0, 0.0, 0.5), Vec3::new(1.0, 2.0, 3.5), 1)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn obj_text(mesh: &TriMesh) -> String {
    let mut text = String::from("o box\n");
    for v in &mesh.vertices {
        writeln!(text, "v {} {} {}", v.x, v.y, v.z).unwrap();
    }
    for t in &mesh.triangles {
        writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    text
}

fn stl_binary(mesh: &TriMesh) -> Vec<u8> {
    let triangles: Vec<stl_io::Triangle> = mesh
        .triangles
        .iter()
        .map(|t| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0; 3]),
            vertices: t.map(|i| {
                let v = mesh.vertices[i as usize];
                stl_io::Vertex::new([v.x as f32, v.y as f32, v.z as f32])
            }),
        })
        .collect();
    let mut bytes = Vec::new();
    stl_io::write_stl(&mut bytes, triangles.iter()).unwrap();
    bytes
}

fn stl_ascii(mesh: &TriMesh) -> String {
    let mut text = String::from("solid crate\n");
    for t in &mesh.triangles {
        text.push_str("  facet normal 0 0 0\n    outer loop\n");
        for &i in t {
            let v = mesh.vertices[i as usize];
            writeln!(text, "      vertex {} {} {}", v.x, v.y, v.z).unwrap();
        }
        text.push_str("    endloop\n  endfacet\n");
    }
    text.push_str("endsolid crate\n");
    text
}

/// Positions (f32) then u16 indices, little-endian: the one buffer of the glTF files.
fn gltf_buffer(mesh: &TriMesh) -> Vec<u8> {
    let mut bytes = Vec::new();
    for v in &mesh.vertices {
        for c in v.iter() {
            bytes.extend_from_slice(&(*c as f32).to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        for &i in t {
            bytes.extend_from_slice(&(i as u16).to_le_bytes());
        }
    }
    bytes
}

/// A glTF document for `mesh` with `buffer` as the buffer object's JSON and the given nodes
/// (JSON) all in the default scene.
fn gltf_json(mesh: &TriMesh, buffer: &str, nodes: &str, scene_nodes: &str) -> String {
    let positions = 12 * mesh.vertices.len();
    let indices = 6 * mesh.triangles.len();
    let b = mesh.bounds().unwrap();
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":{scene_nodes}}}],
"nodes":{nodes},
"meshes":[{{"name":"crate mesh","primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"mode":4}}]}}],
"buffers":[{buffer}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{positions}}},{{"buffer":0,"byteOffset":{positions},"byteLength":{indices}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]}},
{{"bufferView":1,"componentType":5123,"count":{},"type":"SCALAR"}}]}}"#,
        mesh.vertices.len(),
        b.min.x,
        b.min.y,
        b.min.z,
        b.max.x,
        b.max.y,
        b.max.z,
        3 * mesh.triangles.len()
    )
}

fn data_uri_gltf(mesh: &TriMesh) -> String {
    let data = gltf_buffer(mesh);
    let uri = base64::engine::general_purpose::STANDARD.encode(&data);
    gltf_json(
        mesh,
        &format!(
            r#"{{"byteLength":{},"uri":"data:application/octet-stream;base64,{uri}"}}"#,
            data.len()
        ),
        r#"[{"mesh":0,"name":"crate"}]"#,
        "[0]",
    )
}

fn glb(mesh: &TriMesh) -> Vec<u8> {
    let data = gltf_buffer(mesh);
    let mut json = gltf_json(
        mesh,
        &format!(r#"{{"byteLength":{}}}"#, data.len()),
        r#"[{"mesh":0}]"#,
        "[0]",
    )
    .into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut bin = data;
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[test]
fn box_in_every_format_is_the_obj_box() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = the_box();
    let obj = load_mesh(
        write(dir.path(), "box.obj", obj_text(&mesh).as_bytes()),
        &Z_UP,
    )
    .unwrap();
    assert_eq!(obj.mesh, mesh);
    let data = gltf_buffer(&mesh);
    write(dir.path(), "box data.bin", &data);
    let external = gltf_json(
        &mesh,
        &format!(r#"{{"byteLength":{},"uri":"box%20data.bin"}}"#, data.len()),
        r#"[{"mesh":0}]"#,
        "[0]",
    );
    let files: Vec<(&str, Vec<u8>)> = vec![
        ("box.stl", stl_binary(&mesh)),
        ("box_ascii.STL", stl_ascii(&mesh).into_bytes()),
        ("box.gltf", data_uri_gltf(&mesh).into_bytes()),
        ("box_external.gltf", external.into_bytes()),
        ("box.glb", glb(&mesh)),
    ];
    for (name, bytes) in &files {
        let loaded = load_mesh(write(dir.path(), name, bytes), &Z_UP)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // Same triangles after welding, in the same order: the same hash as the OBJ box.
        assert_eq!(loaded.mesh, obj.mesh, "{name}");
        assert_eq!(loaded.mesh.hash(), obj.mesh.hash(), "{name}");
        assert_eq!(loaded.face_object.len(), 12);
    }
    // Object names and face sources.
    let ascii = load_mesh(dir.path().join("box_ascii.STL"), &Z_UP).unwrap();
    assert_eq!(ascii.objects, vec!["crate".to_string()]);
    assert_eq!(ascii.source_unit, SourceUnit::Line);
    assert_eq!(&ascii.face_source[..3], &[2, 9, 16]);
    let binary = load_mesh(dir.path().join("box.stl"), &Z_UP).unwrap();
    assert_eq!(binary.objects, vec!["box".to_string()]);
    assert_eq!(binary.face_source, (0..12).collect::<Vec<u32>>());
    let gltf = load_mesh(dir.path().join("box.gltf"), &Z_UP).unwrap();
    assert_eq!(gltf.objects, vec!["crate".to_string()]);
    // The node has no name: the mesh's.
    let glb = load_mesh(dir.path().join("box.glb"), &Z_UP).unwrap();
    assert_eq!(glb.objects, vec!["crate mesh".to_string()]);
    // glTF is Y-up by specification: with the default options it is rotated like an OBJ.
    let y_up = load_mesh(dir.path().join("box.gltf"), &ObjOptions::default()).unwrap();
    let obj_y_up = load_mesh(dir.path().join("box.obj"), &ObjOptions::default()).unwrap();
    assert_eq!(y_up.mesh, obj_y_up.mesh);
}

#[test]
fn gltf_node_transforms_and_mirroring() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = the_box();
    let data = gltf_buffer(&mesh);
    let uri = base64::engine::general_purpose::STANDARD.encode(&data);
    // A parent translated by 10 m along x with two children: the box as is, and the box
    // mirrored in x (negative determinant), whose windings must be reversed to stay outward.
    let text = gltf_json(
        &mesh,
        &format!(
            r#"{{"byteLength":{},"uri":"data:application/octet-stream;base64,{uri}"}}"#,
            data.len()
        ),
        r#"[{"name":"parent","translation":[10,0,0],"children":[1,2]},
            {"name":"plain","mesh":0},
            {"name":"mirror","mesh":0,"scale":[-1,1,1],"translation":[-5,0,0]}]"#,
        "[0]",
    );
    let loaded = load_mesh(write(dir.path(), "two.gltf", text.as_bytes()), &Z_UP).unwrap();
    assert_eq!(
        loaded.objects,
        vec!["plain".to_string(), "mirror".to_string()]
    );
    assert_eq!(loaded.mesh.face_count(), 24);
    let b = loaded.mesh.bounds().unwrap();
    // plain: x ∈ [9, 11]; mirror: −5 + 10 − [−1, 1] = x ∈ [4, 6].
    assert_eq!((b.min.x, b.max.x), (4.0, 11.0));
    let r = analyse(&loaded).report;
    assert_eq!((r.closed_shells, r.flipped.count), (2, 0), "{r}");
    assert_eq!(
        loaded.source_of(floodsph::geometry::FaceId(13)).to_string(),
        "triangle 13 of the file"
    );
}

fn error(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let path = write(dir, name, bytes);
    let e: MeshError = load_mesh(&path, &Z_UP).expect_err(name);
    let text = floodsph::cli::chain(&e);
    assert!(!text.contains('\n'), "{text}");
    assert!(text.contains(name), "{text}");
    text
}

#[test]
fn malformed_files_name_the_position() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mesh = the_box();
    let stl = stl_binary(&mesh);
    let e = error(d, "short.stl", &stl[..stl.len() - 10]);
    assert!(
        e.contains("84 + 50 × 12 = 684 bytes") && e.contains("has 674"),
        "{e}"
    );
    let e = error(d, "hello.stl", b"hello");
    assert!(e.contains("not an STL file"), "{e}");
    let mut nan = stl.clone();
    nan[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = error(d, "nan.stl", &nan);
    assert!(
        e.contains("byte 96 (facet 0)") && e.contains("not finite"),
        "{e}"
    );
    let ascii = stl_ascii(&mesh).replacen("vertex 1 0 0.5", "vertex 1 0 half", 1);
    let e = error(d, "bad_ascii.stl", ascii.as_bytes());
    assert!(
        e.contains("line ") && e.contains("expected `vertex X Y Z`"),
        "{e}"
    );

    let e = error(d, "garbage.gltf", b"{ this is not json");
    assert!(e.contains("document: not a glTF 2.0 document"), "{e}");
    let good = data_uri_gltf(&mesh);
    let e = error(
        d,
        "count.gltf",
        good.replacen("\"count\":8", "\"count\":80", 1).as_bytes(),
    );
    assert!(
        e.contains("mesh 0 primitive 0: accessor 0 (POSITION)") && e.contains("do not fit"),
        "{e}"
    );
    let e = error(
        d,
        "types.gltf",
        good.replacen("\"componentType\":5126", "\"componentType\":5121", 1)
            .as_bytes(),
    );
    assert!(e.contains("expected VEC3 of FLOAT"), "{e}");
    // An index beyond the vertices: the first index (u16 at byte 96) set to 9.
    let mut data = gltf_buffer(&mesh);
    data[96..98].copy_from_slice(&9u16.to_le_bytes());
    let uri = base64::engine::general_purpose::STANDARD.encode(&data);
    let bad_index = gltf_json(
        &mesh,
        &format!(
            r#"{{"byteLength":{},"uri":"data:application/octet-stream;base64,{uri}"}}"#,
            data.len()
        ),
        r#"[{"mesh":0}]"#,
        "[0]",
    );
    let e = error(d, "index.gltf", bad_index.as_bytes());
    assert!(
        e.contains("accessor 1 (indices): element 0 is vertex 9, but POSITION has 8"),
        "{e}"
    );
    let e = error(
        d,
        "missing.gltf",
        good.replacen("data:application/octet-stream;base64,", "nothere.bin#", 1)
            .as_bytes(),
    );
    assert!(e.contains("buffer 0: cannot read"), "{e}");
    let e = error(
        d,
        "cycle.gltf",
        good.replacen(
            r#"[{"mesh":0,"name":"crate"}]"#,
            r#"[{"mesh":0,"children":[1]},{"children":[0]}]"#,
            1,
        )
        .as_bytes(),
    );
    assert!(e.contains("node 1: the node hierarchy has a cycle"), "{e}");
    let glb = glb(&mesh);
    let e = error(d, "short.glb", &glb[..glb.len() - 7]);
    assert!(e.contains("byte 8") && e.contains("truncated"), "{e}");

    let e = error(d, "model.ply", b"ply\n");
    assert!(
        e.contains("unsupported mesh format (expected a file ending in .obj, .stl, .gltf or .glb)"),
        "{e}"
    );
}

#[test]
fn truncated_and_garbage_files_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = the_box();
    let samples: Vec<(&str, Vec<u8>)> = vec![
        ("t.stl", stl_binary(&mesh)),
        ("a.stl", stl_ascii(&mesh).into_bytes()),
        ("t.glb", glb(&mesh)),
        ("t.gltf", data_uri_gltf(&mesh).into_bytes()),
        ("t.obj", obj_text(&mesh).into_bytes()),
    ];
    let mut state = 0x5eed_u64;
    let mut loaded = 0;
    for (name, bytes) in &samples {
        // Every truncation (in steps, to keep it quick) and 40 random corruptions each.
        let step = (bytes.len() / 97).max(1);
        let mut variants: Vec<Vec<u8>> = (0..bytes.len())
            .step_by(step)
            .map(|n| bytes[..n].to_vec())
            .collect();
        for _ in 0..40 {
            let mut corrupt = bytes.clone();
            for _ in 0..4 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let at = (state >> 33) as usize % corrupt.len();
                corrupt[at] = (state >> 13) as u8;
            }
            variants.push(corrupt);
        }
        for variant in variants {
            let path = write(dir.path(), name, &variant);
            let result: Result<LoadedMesh, MeshError> = load_mesh(&path, &Z_UP);
            match result {
                Ok(_) => loaded += 1,
                Err(e) => assert!(!e.to_string().is_empty()),
            }
        }
    }
    // Some corruptions only change a coordinate: those still load.
    assert!(loaded > 0);
}

//! PLY surfaces: our binary files round-trip, the common variants read, bad files fail with one
//! clear line, and an independent reader (trimesh) agrees with what we write.
mod common;

use floodsph::cli::{Classify, ExitKind};
use floodsph::geometry::Vec3;
use floodsph::ply::{read_ply, read_ply_from, write_ply, write_ply_to, PlyError};
use floodsph::reconstruct::{reconstruct_surface, ReconstructionParameters};
use floodsph::surface_mesh::SurfaceMesh;
use std::io::Cursor;
use std::process::Command;

fn tetrahedron() -> SurfaceMesh {
    SurfaceMesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        normals: vec![
            [-0.577, -0.577, -0.577],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    }
}

fn read_str(text: &str) -> Result<SurfaceMesh, PlyError> {
    read_ply_from(Cursor::new(text.as_bytes().to_vec()), "test.ply")
}

#[test]
fn binary_round_trip_is_exact_and_header_is_documented() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("surface.ply");
    let mesh = tetrahedron();
    write_ply(&path, &mesh).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let header_end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let header = std::str::from_utf8(&bytes[..header_end]).unwrap();
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\ncomment floodsph "));
    assert!(header.contains("element vertex 4\n") && header.contains("element face 4\n"));
    assert!(header.contains("property list uchar int vertex_indices\n"));
    // 24 bytes per vertex (6 floats), 13 per triangle (uchar + 3 ints): nothing else.
    assert_eq!(bytes.len() - header_end, 4 * 24 + 4 * 13);
    assert_eq!(read_ply(&path).unwrap(), mesh);
    // Only the committed file is left in the directory.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // Writing to any writer gives the same bytes.
    let mut buffer = Vec::new();
    write_ply_to(&mut buffer, &mesh).unwrap();
    assert_eq!(buffer, bytes);
}

#[test]
fn ascii_with_reordered_and_extra_properties_and_polygons_reads() {
    // Normals absent: computed from the faces. An extra colour property, an extra element, a quad.
    let text = "ply\nformat ascii 1.0\ncomment made by hand\n\
        element vertex 5\nproperty uchar red\nproperty double z\nproperty float y\nproperty float x\n\
        element face 2\nproperty uchar flags\nproperty list ushort uint vertex_index\n\
        element edge 1\nproperty int vertex1\nproperty int vertex2\n\
        end_header\n\
        255 0 0 0\n1 0 0 1\n2 0 1 1\n3 0 1 0\n4 1 0 0\n\
        0 4 0 1 2 3\n7 3 0 3 4\n0 1\n";
    let mesh = read_str(text).unwrap();
    assert_eq!(
        mesh.positions,
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0]
        ]
    );
    // The quad is fanned into two triangles from its first vertex.
    assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    // Vertex 1 lies only on the quad in the z = 0 plane, wound counter-clockwise seen from +z.
    assert_eq!(mesh.normals[1], [0.0, 0.0, 1.0]);
}

#[test]
fn big_endian_binary_reads() {
    let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for p in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for x in p {
            bytes.extend_from_slice(&x.to_be_bytes());
        }
    }
    bytes.push(3);
    for v in [0i32, 1, 2] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    let mesh = read_ply_from(Cursor::new(bytes), "be.ply").unwrap();
    assert_eq!(mesh.positions[1], [1.0, 0.0, 0.0]);
    assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
}

fn error_of(result: Result<SurfaceMesh, PlyError>) -> String {
    let error = result.unwrap_err();
    assert_eq!(error.exit_kind(), ExitKind::BadInput);
    let line = floodsph::cli::chain(&error);
    assert!(!line.contains('\n'));
    line
}

#[test]
fn bad_files_fail_with_one_line_naming_the_place() {
    let e = error_of(read_str("solid cube\n"));
    assert_eq!(
        e,
        "test.ply: header line 1: expected `ply` (not a PLY file)"
    );

    let e = error_of(read_str("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n"));
    assert!(e.contains("header line 6") && e.contains("`z`"), "{e}");

    let e = error_of(read_str("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n0 zero 0\n"));
    assert_eq!(
        e,
        "test.ply: line 9 (vertex 1): `y`: expected a number, found `zero`"
    );

    let e = error_of(read_str("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"));
    assert_eq!(
        e,
        "test.ply: line 13 (face 0): vertex index 7 out of range (expected 0 to 2)"
    );

    // A binary file cut short.
    let mut buffer = Vec::new();
    write_ply_to(&mut buffer, &tetrahedron()).unwrap();
    buffer.truncate(buffer.len() - 20);
    let e = error_of(read_ply_from(Cursor::new(buffer), "cut.ply"));
    assert!(
        e.starts_with("cut.ply: face 2 of 4: unexpected end of file"),
        "{e}"
    );

    let missing = std::path::Path::new("/nonexistent/water.ply");
    let e = error_of(read_ply(missing));
    assert!(e.starts_with("/nonexistent/water.ply: "), "{e}");
}

#[test]
fn trimesh_reads_our_sphere_as_watertight() {
    let python = common::repo().join(".venv").join("bin").join("python");
    if !python.exists() {
        eprintln!("SKIPPED: {} missing (make venv)", python.display());
        return;
    }
    let python = common::python();
    let (s, h, radius) = (0.1, 0.2, 0.7);
    let mut particles = Vec::new();
    for k in -8..8 {
        for j in -8..8 {
            for i in -8..8 {
                let p = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * s;
                if p.norm() < radius {
                    particles.push(p);
                }
            }
        }
    }
    let (mesh, _) =
        reconstruct_surface(&particles, &ReconstructionParameters::new(s, h), None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sphere.ply");
    write_ply(&path, &mesh).unwrap();
    let script = "import sys, trimesh\n\
        m = trimesh.load(sys.argv[1], process=False)\n\
        print(len(m.vertices), len(m.faces), m.is_watertight, m.is_winding_consistent, m.volume > 0)\n";
    let output = Command::new(python)
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    let expected = format!(
        "{} {} True True True",
        mesh.positions.len(),
        mesh.triangles.len()
    );
    assert_eq!(stdout.trim(), expected);
}

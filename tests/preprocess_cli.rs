//! `preprocess` through the real binary: building, probing, determinism across thread counts,
//! and every bad input refused with exit code 2, a one-line message and no file left behind.

mod common;

use common::{same_bytes, Sandbox};

const EXE: &str = env!("CARGO_BIN_EXE_preprocess");

/// The unit cube [0, 1]³ in a Z-up OBJ, outward faces as quads, with a missing material library.
const CUBE: &str = "mtllib not_there.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
usemtl concrete
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
";

fn build_cube(sandbox: &Sandbox) -> String {
    sandbox.write("cube.obj", CUBE);
    let run = sandbox.run(
        EXE,
        &[
            "cube.obj",
            "-o",
            "cube.grid",
            "--up-axis",
            "z",
            "--support-radius",
            "0.2",
        ],
        None,
    );
    run.ok();
    run.stderr()
}

#[test]
fn builds_and_summarises() {
    let sandbox = Sandbox::new();
    let stderr = build_cube(&sandbox);
    assert!(
        stderr.contains("band 0.2 m (default: h), cell size 0.1 m (default: h/2)"),
        "{stderr}"
    );
    let summary = stderr.lines().last().unwrap();
    for needle in [
        "12 faces",
        "0 degenerate skipped",
        "cells stored",
        "candidates per cell mean",
        "file ",
        "memory ",
        " s",
    ] {
        assert!(summary.contains(needle), "`{needle}` not in `{summary}`");
    }
    assert_eq!(sandbox.files(), ["cube.grid", "cube.obj"]);
    let quiet = sandbox.run(
        EXE,
        &[
            "cube.obj",
            "-o",
            "q.grid",
            "--up-axis",
            "z",
            "--support-radius",
            "0.2",
            "-q",
        ],
        None,
    );
    quiet.ok();
    assert_eq!(quiet.stderr(), "");
    assert!(same_bytes(
        &sandbox.path("cube.grid"),
        &sandbox.path("q.grid")
    ));
}

/// The parameters line holds what the build used and where each value came from; a support
/// radius only when one was given (it used to print `support radius h = 1 m`, a fallback
/// that no value came from).
#[test]
fn the_parameters_line_names_only_what_was_used() {
    let sandbox = Sandbox::new();
    sandbox.write("cube.obj", CUBE);
    let line = |args: &[&str]| {
        let mut all = vec!["cube.obj", "-o", "g.grid", "--up-axis", "z"];
        all.extend_from_slice(args);
        let run = sandbox.run(EXE, &all, None);
        run.ok();
        run.stderr().lines().next().unwrap().to_string()
    };
    let given = line(&["--cell-size", "0.6", "--band", "1.2"]);
    assert_eq!(
        given,
        "preprocess: band 1.2 m (--band), cell size 0.6 m (--cell-size)"
    );
    assert_eq!(
        line(&["--cell-size", "0.6"]),
        "preprocess: band 1 m (default), cell size 0.6 m (--cell-size)"
    );
    assert_eq!(
        line(&["--support-radius", "0.2", "--band", "0.3"]),
        "preprocess: band 0.3 m (--band), cell size 0.1 m (default: h/2), volume map for \
         support radius h = 0.2 m (--support-radius)"
    );
}

#[test]
fn probe_answers_exactly_and_leaves_points_beyond_the_band_empty() {
    let sandbox = Sandbox::new();
    build_cube(&sandbox);
    sandbox.write(
        "points.csv",
        "x,y,z\n0.5,0.5,1.1\n0.5,0.5,0.95\n0.5,0.5,0.5\n1.1,1.1,1.1\n",
    );
    let out = sandbox
        .run(EXE, &["probe", "cube.grid", "points.csv"], None)
        .ok();
    let rows: Vec<Vec<&str>> = out.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        out.lines().next().unwrap(),
        "x,y,z,distance,signed_distance,nx,ny,nz,face"
    );
    let num = |r: usize, c: usize| rows[r][c].parse::<f64>().unwrap();
    // Above the lid: 0.1 m out, normal +z. Tolerances: rounding of 0.1 and 0.95 in binary.
    assert!((num(1, 3) - 0.1).abs() < 1e-12 && (num(1, 4) - 0.1).abs() < 1e-12);
    assert_eq!((num(1, 5), num(1, 6), num(1, 7)), (0.0, 0.0, 1.0));
    // Just under the lid, inside: negative.
    assert!((num(2, 4) + 0.05).abs() < 1e-12);
    // The centre is 0.5 m from every wall: beyond the 0.2 m band, empty fields.
    assert_eq!(rows[3][3..], ["", "", "", "", "", ""]);
    // Off the corner (1,1,1): distance √0.03 to the vertex, normal along the diagonal.
    assert!((num(4, 3) - 0.03f64.sqrt()).abs() < 1e-12);
    assert!((num(4, 5) - 1.0 / 3f64.sqrt()).abs() < 1e-12);
    // The same through standard input, without a header.
    let piped = sandbox.run(EXE, &["probe", "cube.grid", "-"], Some(b"0.5,0.5,1.1\n"));
    assert_eq!(piped.ok().lines().nth(1), out.lines().nth(1));
}

#[test]
fn probe_refuses_bad_rows_and_bad_grids() {
    let sandbox = Sandbox::new();
    build_cube(&sandbox);
    sandbox.write("bad.csv", "x,y,z\n0,0,0\n0,zero,0\n");
    sandbox
        .run(EXE, &["probe", "cube.grid", "bad.csv"], None)
        .bad_input(&["bad.csv: line 3", "expected `x,y,z`"]);
    sandbox
        .run(EXE, &["probe", "cube.grid", "-"], Some(b"1,2,3,4\n"))
        .bad_input(&["standard input: line 1"]);
    sandbox
        .run(EXE, &["probe", "cube.grid", "-"], Some(b"1,2,abc\n"))
        .bad_input(&["standard input: line 1", "found `1,2,abc`"]);
    sandbox
        .run(EXE, &["probe", "missing.grid", "-"], Some(b""))
        .bad_input(&["missing.grid: cannot read"]);
    sandbox.write("points.csv", "0,0,0\n");
    let mut bytes = std::fs::read(sandbox.path("cube.grid")).unwrap();
    bytes.truncate(bytes.len() / 2);
    sandbox.write("half.grid", &bytes);
    sandbox
        .run(EXE, &["probe", "half.grid", "points.csv"], None)
        .bad_input(&[
            "half.grid: truncated",
            "rebuild it with `preprocess MESH -o half.grid`",
        ]);
    sandbox
        .run(EXE, &["probe", "cube.grid", "nothere.csv"], None)
        .bad_input(&["nothere.csv: cannot read"]);
}

#[test]
fn byte_identical_with_one_and_two_threads() {
    let sandbox = Sandbox::new();
    let city = common::repo().join("scenes/city/city.obj");
    let mesh = if city.exists() {
        city.to_string_lossy().into_owned()
    } else {
        sandbox.write("cube.obj", CUBE);
        "cube.obj".to_string()
    };
    for (threads, out) in [("1", "one.grid"), ("2", "two.grid")] {
        let mut command = sandbox.bin(EXE);
        command
            .args([
                &mesh,
                "-o",
                out,
                "--cell-size",
                "0.65",
                "--band",
                "1.3",
                "-q",
            ])
            .env("RAYON_NUM_THREADS", threads);
        common::run_command(command, None).ok();
    }
    assert!(same_bytes(
        &sandbox.path("one.grid"),
        &sandbox.path("two.grid")
    ));
}

/// Runs a build that must fail with exit 2 and `needles`, leaving only the inputs behind.
fn refused(files: &[(&str, &[u8])], args: &[&str], needles: &[&str]) {
    let sandbox = Sandbox::new();
    for (name, contents) in files {
        sandbox.write(name, contents);
    }
    let line = sandbox.run(EXE, args, None).bad_input(needles);
    let mut expected: Vec<String> = files.iter().map(|(n, _)| n.to_string()).collect();
    expected.sort();
    assert_eq!(sandbox.files(), expected, "after `{line}`");
}

#[test]
fn bad_meshes_are_refused_without_output() {
    let cube: &[u8] = CUBE.as_bytes();
    refused(
        &[],
        &["missing.obj", "-o", "g.grid"],
        &["missing.obj: cannot read"],
    );
    refused(
        &[(
            "mesh.ply",
            b"ply\nformat binary_little_endian 1.0\n\xff\xfe\x00\x01",
        )],
        &["mesh.ply", "-o", "g.grid"],
        &["mesh.ply: unsupported mesh format (expected a file ending in .obj, .stl, .gltf or .glb)"],
    );
    refused(
        &[("notes.obj", b"hello, this is not a mesh\n")],
        &["notes.obj", "-o", "g.grid"],
        &["notes.obj: no triangles"],
    );
    refused(
        &[("nan.obj", b"v 0 0 0\nv 1 0 0\nv 0 NaN 0\nf 1 2 3\n")],
        &["nan.obj", "-o", "g.grid"],
        &["nan.obj: line 3: vertex coordinate is not finite"],
    );
    refused(
        &[("inf.obj", b"v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n")],
        &["inf.obj", "-o", "g.grid"],
        &["inf.obj: line 2"],
    );
    refused(
        &[(
            "index.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n",
        )],
        &["index.obj", "-o", "g.grid"],
        &["index.obj: line 5", "vertex that does not exist"],
    );
    refused(
        &[("flat.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")],
        &["flat.obj", "-o", "g.grid"],
        &["flat.obj: no triangles"],
    );
    refused(
        &[("cube.obj", cube)],
        &["cube.obj", "-o", "g.grid", "--cell-size", "-0.1"],
        &["--cell-size -0.1", "positive"],
    );
    refused(
        &[("cube.obj", cube)],
        &["cube.obj", "-o", "g.grid", "--band", "0"],
        &["--band 0", "positive"],
    );
    refused(
        &[("cube.obj", cube)],
        &["cube.obj", "-o", "g.grid", "--support-radius", "-1"],
        &["--support-radius -1"],
    );
    refused(
        &[("cube.obj", cube)],
        &["cube.obj", "-o", "g.grid", "--scale", "0"],
        &["--scale 0"],
    );
    refused(
        &[("cube.obj", cube)],
        &["cube.obj", "-o", "g.grid", "--up-axis", "x"],
        &["--up-axis", "expected `y` or `z`"],
    );
    refused(
        &[("cube.obj", cube)],
        &["cube.obj", "-o", "g.grid", "--max-memory", "lots"],
        &["--max-memory", "4GiB"],
    );
    refused(
        &[("cube.obj", cube)],
        &["cube.obj", "-o", "g.grid", "--cell-size", "abc"],
        &["--cell-size"],
    );
    refused(
        &[("cube.obj", cube)],
        &[
            "cube.obj",
            "-o",
            "g.grid",
            "--cell-size",
            "0.001",
            "--max-memory",
            "16MiB",
        ],
        &["the grid would need", "over --max-memory 16.0 MiB"],
    );
}

//! `preprocess` prints the mesh report, and `--strict` refuses a mesh with defects (exit code 2),
//! naming the first defective faces by index and OBJ line, before building anything (issue 16).

mod common;

use common::{repo, Sandbox};

const EXE: &str = env!("CARGO_BIN_EXE_preprocess");

/// The unit cube, Z up, outward quads.
const CUBE: &str = "v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
";

fn build(sandbox: &Sandbox, mesh: &str, strict: bool) -> common::Run {
    let mut args = vec![
        mesh,
        "-o",
        "out.grid",
        "--up-axis",
        "z",
        "--support-radius",
        "0.2",
    ];
    if strict {
        args.push("--strict");
    }
    sandbox.run(EXE, &args, None)
}

#[test]
fn clean_cube_passes_strict() {
    let sandbox = Sandbox::new();
    sandbox.write("cube.obj", CUBE);
    let run = build(&sandbox, "cube.obj", true);
    run.ok();
    let stderr = run.stderr();
    assert!(
        stderr.contains("preprocess: mesh: 12 faces, 1 objects, 1 shells (1 closed); no defects"),
        "{stderr}"
    );
    assert!(sandbox.path("out.grid").exists());
}

#[test]
fn flipped_quad_is_reported_and_refused_by_strict() {
    let sandbox = Sandbox::new();
    // The top quad (line 10) wound inward: its two triangles are faces 2 and 3.
    sandbox.write("cube.obj", CUBE.replace("f 5 6 7 8", "f 5 8 7 6"));
    let run = build(&sandbox, "cube.obj", false);
    run.ok();
    let stderr = run.stderr();
    assert!(stderr.contains("; 2 flipped faces"), "{stderr}");
    std::fs::remove_file(sandbox.path("out.grid")).unwrap();
    let run = build(&sandbox, "cube.obj", true);
    run.bad_input(&[
        "cube.obj: --strict: 2 defects (2 flipped faces: face 2 (line 10), face 3 (line 10))",
    ]);
    assert!(!sandbox.path("out.grid").exists());
}

#[test]
fn bundled_city_is_not_strict_clean() {
    let sandbox = Sandbox::new();
    let city = repo().join("scenes/city/city.obj");
    let run = sandbox.run(
        EXE,
        &[
            city.to_str().unwrap(),
            "-o",
            "city.grid",
            "--support-radius",
            "1.2",
            "--strict",
        ],
        None,
    );
    run.bad_input(&[
        "--strict: 1061 defects (1043 open boundary edges: face 10200 (line 15460)",
        "18 non-manifold edges: face 10200 (line 15460)",
    ]);
}

//! The nearest-face grid is the cached precomputation: through `pipelines/scene.mk`, Make must
//! rebuild it when the mesh or the grid parameters change, and never when only a simulation
//! parameter (in the scene file) changes.

mod common;

use common::{repo, run_command, Sandbox};
use std::path::Path;
use std::process::Command;

fn make(sandbox: &Sandbox, args: &[&str]) -> common::Run {
    let bin = Path::new(env!("CARGO_BIN_EXE_preprocess"))
        .parent()
        .unwrap();
    let mut command = Command::new("make");
    command
        .current_dir(sandbox.dir.path())
        .arg("-f")
        .arg(repo().join("pipelines/scene.mk"))
        .arg(format!("BIN={}", bin.display()))
        .args([
            "SCENE=scene.toml",
            "MESH=box.obj",
            "GRID_PARAMS=grid.mk",
            "OUT=out",
        ])
        .args(args);
    run_command(command, None)
}

fn grid_params(cell_size: f64) -> String {
    format!(
        "GRID_CELL_SIZE := {cell_size}\nGRID_BAND := 0.04\nMESH_UP_AXIS := y\nMESH_SCALE := 1\n"
    )
}

/// `make -q` exits 0 when the target is up to date and 1 when it would rebuild it.
fn up_to_date(sandbox: &Sandbox) -> bool {
    make(sandbox, &["-q", "grid"]).code() == 0
}

#[test]
fn grid_rebuilds_for_mesh_and_grid_parameters_only() {
    let sandbox = Sandbox::new();
    let mesh = std::fs::read_to_string(repo().join("scenes/box/box.obj")).unwrap();
    sandbox.write("box.obj", &mesh);
    sandbox.write("grid.mk", grid_params(0.02));
    sandbox.write("scene.toml", "# viscosity = 0.001\n");
    let pause = || std::thread::sleep(std::time::Duration::from_millis(20));

    make(&sandbox, &["grid"]).ok();
    let grid = sandbox.path("out/model.grid");
    let first = std::fs::read(&grid).unwrap();
    assert!(up_to_date(&sandbox));

    // A simulation parameter changes: the grid stays.
    pause();
    sandbox.write("scene.toml", "# viscosity = 0.002\n");
    assert!(
        up_to_date(&sandbox),
        "changing the scene file must not rebuild the grid"
    );
    let run = make(&sandbox, &["grid"]);
    assert!(!run.ok().contains("preprocess"), "preprocess ran again");

    // The cell size changes: the grid is rebuilt, and differs.
    pause();
    sandbox.write("grid.mk", grid_params(0.01));
    assert!(
        !up_to_date(&sandbox),
        "a new cell size must rebuild the grid"
    );
    assert!(make(&sandbox, &["grid"]).ok().contains("preprocess"));
    let second = std::fs::read(&grid).unwrap();
    assert_ne!(first, second);

    // The mesh changes: rebuilt again.
    pause();
    sandbox.write("box.obj", mesh.replace("v 1.2 0.6 0.0", "v 1.2 0.6 0.01"));
    assert!(!up_to_date(&sandbox), "a new mesh must rebuild the grid");
    make(&sandbox, &["grid"]).ok();
    assert_ne!(std::fs::read(&grid).unwrap(), second);
    assert!(up_to_date(&sandbox));
}

/// `pipelines/grid-format` names the grid format this build writes: a grid is rebuilt when the
/// format changes (the file is a prerequisite of every grid), so it must follow the code.
#[test]
fn the_pipelines_grid_format_is_the_code_s() {
    let text = std::fs::read_to_string(repo().join("pipelines/grid-format")).unwrap();
    let version: u32 = text
        .lines()
        .find(|l| !l.starts_with('#') && !l.trim().is_empty())
        .expect("a version line")
        .trim()
        .parse()
        .expect("a number");
    assert_eq!(version, floodsph::distance_grid::file::VERSION);
}

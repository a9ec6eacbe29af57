//! A real `simulate` run on the small closed tank (tests/data/scenes/validation/small_dam.toml:
//! 250 particles in [0, 0.4] × [0, 0.1] × [0, 0.3] m), shortened to 0.2 s at 20 fps (frames
//! 0..=4), for the `reconstruct`, `export` and pipeline tests. Takes a fraction of a second.
//!
//! Include with `#[path = "common/tank.rs"] mod tank;` beside `mod common;`.
#![allow(dead_code)]

use crate::common::{data, Sandbox};
use std::path::{Path, PathBuf};

pub const PREPROCESS: &str = env!("CARGO_BIN_EXE_preprocess");
pub const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");

/// The tank's inner box, m (small_tank.obj, Z up).
pub const TANK_MAX: [f64; 3] = [0.4, 0.1, 0.3];
/// The scene's support radius h, m: the default fitting distance d_s.
pub const SUPPORT_RADIUS: f64 = 0.04;
/// Frames the shortened scene writes.
pub const FRAMES: [u32; 5] = [0, 1, 2, 3, 4];

/// What a tank run left in the sandbox.
pub struct TankRun {
    pub mesh: PathBuf,
    pub scene: PathBuf,
    pub grid: PathBuf,
    pub frames: PathBuf,
}

/// The validation scene shortened to 0.2 s at 20 fps.
pub fn scene_text() -> String {
    let text = std::fs::read_to_string(data("scenes/validation/small_dam.toml")).unwrap();
    let text = text
        .replace("duration = 1.0", "duration = 0.2")
        .replace("fps = 50", "fps = 20");
    assert!(text.contains("duration = 0.2") && text.contains("fps = 20"));
    text
}

/// Copies the tank mesh and the shortened scene into the sandbox.
pub fn tank_files(sb: &Sandbox) -> (PathBuf, PathBuf) {
    let mesh = sb.path("small_tank.obj");
    std::fs::copy(data("scenes/validation/small_tank.obj"), &mesh).unwrap();
    let scene = sb.write("small_dam.toml", scene_text());
    (mesh, scene)
}

/// `preprocess MESH --up-axis z --cell-size CELL --band BAND -o NAME`.
pub fn preprocess(sb: &Sandbox, mesh: &Path, cell: f64, band: f64, name: &str) -> PathBuf {
    let out = sb.path(name);
    let (cell, band) = (cell.to_string(), band.to_string());
    sb.run(
        PREPROCESS,
        &[
            mesh.to_str().unwrap(),
            "-q",
            "--up-axis",
            "z",
            "--cell-size",
            &cell,
            "--band",
            &band,
            "-o",
            out.to_str().unwrap(),
        ],
        None,
    )
    .ok();
    out
}

/// Grid (cell 0.01 m, band `band`), then the simulation into `frames/`.
pub fn tank_run(sb: &Sandbox, band: f64) -> TankRun {
    let (mesh, scene) = tank_files(sb);
    let grid = preprocess(sb, &mesh, 0.01, band, "small_tank.grid");
    let frames = sb.path("frames");
    sb.run(
        SIMULATE,
        &[
            scene.to_str().unwrap(),
            "-q",
            "--grid",
            grid.to_str().unwrap(),
            "-o",
            frames.to_str().unwrap(),
        ],
        None,
    )
    .ok();
    TankRun {
        mesh,
        scene,
        grid,
        frames,
    }
}

/// [`tank_run`] (band 0.04 m) and its surfaces in `surfaces/` (`reconstruct --all`).
pub fn tank_surfaces(sb: &Sandbox) -> TankRun {
    let run = tank_run(sb, 0.04);
    sb.run(
        env!("CARGO_BIN_EXE_reconstruct"),
        &[
            run.frames.to_str().unwrap(),
            "--all",
            "--grid",
            run.grid.to_str().unwrap(),
            "-o",
            "surfaces",
            "-q",
        ],
        None,
    )
    .ok();
    run
}

//! The whole pipeline as a user runs it: `make -f pipelines/scene.mk` chains preprocess ->
//! simulate -> reconstruct -> export on a dam break in the small tank
//! (tests/data/scenes/pipeline/: 500 particles, 0.2 s, frames 0..=4), and every resulting
//! COLLADA document is judged by the schema (xmllint), DAEValidator, assimp (mesh and face counts
//! of the surface PLY and of the model) and pycollada (bit-identical geometry). Takes a few
//! seconds, most of it in the validators.

#[path = "common/collada_check.rs"]
mod collada_check;
mod common;
#[allow(dead_code)]
#[path = "collada/validators.rs"]
mod validators;

use collada_check::{assert_export_valid, model_as_exported};
use common::{data, repo, run_command, Sandbox};
use floodsph::collada::UpAxis;
use floodsph::frames::read_frame;
use floodsph::ply::read_ply;
use std::path::Path;
use std::process::Command;

const PARTICLES: usize = 500;
const FRAMES: [u32; 5] = [0, 1, 2, 3, 4];

fn make(sb: &Sandbox, args: &[&str]) -> common::Run {
    let bin = Path::new(env!("CARGO_BIN_EXE_export")).parent().unwrap();
    let mut command = Command::new("make");
    command
        .current_dir(sb.dir.path())
        .arg("-f")
        .arg(repo().join("pipelines/scene.mk"))
        .arg(format!("BIN={}", bin.display()))
        .args([
            "SCENE=tank_dam.toml",
            "MESH=small_tank.obj",
            "GRID_PARAMS=grid.mk",
            "OUT=out",
        ])
        // The documents' dates, pinned as a reproducible build would.
        .env("SOURCE_DATE_EPOCH", "1767225600")
        .args(args);
    run_command(command, None)
}

/// The sum over the stage's summary lines (one per frame: each frame is a recipe of its own) of
/// the number before `unit`.
fn summary_total(output: &str, stage: &str, unit: &str) -> usize {
    let lines: Vec<&str> = output
        .lines()
        .filter(|l| l.starts_with(&format!("{stage}:")) && l.contains(unit))
        .collect();
    assert!(!lines.is_empty(), "no {stage} summary in:\n{output}");
    lines
        .iter()
        .map(|line| {
            let words: Vec<&str> = line.split([' ', ',']).filter(|w| !w.is_empty()).collect();
            let at = words.iter().position(|w| *w == unit).unwrap();
            words[at - 1].parse::<usize>().unwrap()
        })
        .sum()
}

#[test]
fn make_runs_every_stage_and_every_document_validates() {
    let sb = Sandbox::new();
    for name in ["tank_dam.toml", "grid.mk"] {
        std::fs::copy(data("scenes/pipeline").join(name), sb.path(name)).unwrap();
    }
    let mesh = sb.path("small_tank.obj");
    std::fs::copy(data("scenes/validation/small_tank.obj"), &mesh).unwrap();

    let run = make(&sb, &[]);
    run.ok();
    let log = format!("{}{}", run.stdout(), run.stderr());
    for stage in ["frames", "surfaces", "dae"] {
        assert!(
            sb.path(&format!("out/{stage}/.complete")).exists(),
            "{stage} not stamped complete"
        );
    }
    assert!(
        make(&sb, &["-q"]).code() == 0,
        "make would rebuild something right after a full run"
    );

    let model = model_as_exported(&mesh, floodsph::mesh::UpAxis::Z);
    let mut triangles = 0;
    for frame in FRAMES {
        let data = read_frame(sb.path("out/frames"), Some(frame)).unwrap();
        assert_eq!(data.len(), PARTICLES, "frame {frame}: particles lost");
        let water = read_ply(&sb.path(&format!("out/surfaces/surface_{frame:06}.ply"))).unwrap();
        assert!(!water.triangles.is_empty(), "frame {frame}: no surface");
        triangles += water.triangles.len();
        let dae = sb.path(&format!("out/dae/frame_{frame:06}.dae"));
        assert_export_valid(&dae, &water, &model, UpAxis::ZUp);
    }
    // Nothing but those frames in each stage's directory.
    let count = |dir: &str, suffix: &str| {
        std::fs::read_dir(sb.path(dir))
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .ends_with(suffix)
            })
            .count()
    };
    assert_eq!(count("out/frames", ".parquet"), FRAMES.len());
    assert_eq!(count("out/surfaces", ".ply"), FRAMES.len());
    assert_eq!(count("out/dae", ".dae"), FRAMES.len());
    // The stages' summaries agree with what they left on disk: one run of each per frame.
    assert_eq!(summary_total(&log, "reconstruct", "frames"), FRAMES.len());
    assert_eq!(
        summary_total(&log, "reconstruct", "particles"),
        FRAMES.len() * PARTICLES
    );
    assert_eq!(summary_total(&log, "reconstruct", "triangles"), triangles);
    assert_eq!(summary_total(&log, "export", "documents"), FRAMES.len());
    assert_eq!(summary_total(&log, "export", "triangles"), triangles);

    // Every frame is a target of its own: a missing surface and a missing document are remade
    // alone (the surface's document with it), the same bytes as before.
    let surface = sb.path("out/surfaces/surface_000001.ply");
    let dae = sb.path("out/dae/frame_000003.dae");
    let before = (
        std::fs::read(&surface).unwrap(),
        std::fs::read(&dae).unwrap(),
    );
    std::fs::remove_file(&surface).unwrap();
    std::fs::remove_file(&dae).unwrap();
    let run = make(&sb, &[]);
    run.ok();
    let log = format!("{}{}", run.stdout(), run.stderr());
    assert_eq!(summary_total(&log, "reconstruct", "frames"), 1, "{log}");
    assert_eq!(summary_total(&log, "export", "documents"), 2, "{log}");
    assert_eq!(
        (
            std::fs::read(&surface).unwrap(),
            std::fs::read(&dae).unwrap()
        ),
        before
    );
    assert!(
        make(&sb, &["-q"]).code() == 0,
        "not up to date after the remake"
    );
}

//! The `export` binary as a user runs it, on surfaces `reconstruct` made from a real `simulate`
//! run of the small tank (tests/common/tank.rs): bad input (exit 2, one line, no partial
//! `.dae`), the model alone for an empty surface, sequences, pipes, pinned dates and the up
//! axis. Documents are judged by the schema, DAEValidator, assimp and pycollada
//! (tests/common/collada_check.rs).

#[path = "common/collada_check.rs"]
mod collada_check;
mod common;
#[path = "common/tank.rs"]
mod tank;
#[allow(dead_code)]
#[path = "collada/validators.rs"]
mod validators;

use collada_check::{assert_export_valid, model_as_exported, pycollada_report};
use common::{run_command, same_bytes, Run, Sandbox};
use floodsph::collada::UpAxis;
use floodsph::ply::{read_ply, write_ply};
use floodsph::surface_mesh::SurfaceMesh;
use std::process::{Command, Stdio};

const EXPORT: &str = env!("CARGO_BIN_EXE_export");
const RECONSTRUCT: &str = env!("CARGO_BIN_EXE_reconstruct");
const PINNED: &str = "2026-01-31T12:00:00Z";

fn export(sb: &Sandbox, args: &[&str]) -> Run {
    let mut all = args.to_vec();
    all.extend(["--model-up-axis", "z", "--date", PINNED, "-q"]);
    sb.run(EXPORT, &all, None)
}

/// Exit 2 with one line naming every needle; the line.
fn refused(run: &Run, needles: &[&str]) -> String {
    let line = run.bad_input(needles);
    assert_eq!(
        run.stderr().lines().count(),
        1,
        "more than one line:\n{}",
        run.stderr()
    );
    line
}

#[test]
fn bad_input_is_refused_with_one_line_and_no_partial_document() {
    let sb = Sandbox::new();
    let run = tank::tank_surfaces(&sb);
    let model = run.mesh.to_str().unwrap();
    let good = "surfaces/surface_000002.ply";

    refused(
        &export(&sb, &["missing.ply", "--model", model, "-o", "a.dae"]),
        &["missing.ply", "No such file"],
    );
    sb.write(
        "header.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n",
    );
    refused(
        &export(&sb, &["header.ply", "--model", model, "-o", "b.dae"]),
        &["header.ply", "property `x`"],
    );
    // A binary PLY cut in the middle of its faces.
    let bytes = std::fs::read(sb.path(good)).unwrap();
    sb.write("cut.ply", &bytes[..bytes.len() - 100]);
    refused(
        &export(&sb, &["cut.ply", "--model", model, "-o", "c.dae"]),
        &["cut.ply"],
    );
    // The model's file named once (not by the stage and again by the mesh loader).
    let line = refused(
        &export(&sb, &[good, "--model", "none.obj", "-o", "d.dae"]),
        &["none.obj", "cannot read"],
    );
    assert_eq!(line.matches("none.obj").count(), 1, "{line}");
    sb.write("bad.obj", "v 0 0 0\nf 1 2 3\n");
    let line = refused(
        &export(&sb, &[good, "--model", "bad.obj", "-o", "e.dae"]),
        &["bad.obj", "line 2", "vertex"],
    );
    assert_eq!(line.matches("bad.obj").count(), 1, "{line}");
    refused(
        &sb.run(
            EXPORT,
            &[good, "--model", model, "--date", "yesterday", "-o", "f.dae"],
            None,
        ),
        &["--date", "yesterday"],
    );
    // A sequence with one broken surface among good ones writes no document at all.
    std::fs::create_dir(sb.path("mixed")).unwrap();
    for frame in [0, 1] {
        let name = format!("surface_{frame:06}.ply");
        std::fs::copy(
            sb.path("surfaces").join(&name),
            sb.path("mixed").join(&name),
        )
        .unwrap();
    }
    sb.write("mixed/surface_000002.ply", &bytes[..bytes.len() / 2]);
    refused(
        &export(&sb, &["--frames", "mixed", "--model", model, "-o", "g"]),
        &["mixed/surface_000002.ply"],
    );
    refused(
        &export(&sb, &["--frames", "nothing", "--model", model, "-o", "h"]),
        &["nothing"],
    );
    for name in [
        "a.dae", "b.dae", "c.dae", "d.dae", "e.dae", "f.dae", "g", "h",
    ] {
        assert!(!sb.path(name).exists(), "{name} was left behind");
    }
    assert!(
        sb.files().iter().all(|f| !f.contains("dae")),
        "{:?}",
        sb.files()
    );
}

#[test]
fn an_empty_surface_exports_the_model_alone() {
    let sb = Sandbox::new();
    let (mesh, _) = tank::tank_files(&sb);
    write_ply(&sb.path("empty.ply"), &SurfaceMesh::default()).unwrap();
    export(
        &sb,
        &[
            "empty.ply",
            "--model",
            mesh.to_str().unwrap(),
            "-o",
            "m.dae",
        ],
    )
    .ok();
    let model = model_as_exported(&mesh, floodsph::mesh::UpAxis::Z);
    assert_eq!(model.triangles.len(), 12);
    assert_export_valid(
        &sb.path("m.dae"),
        &SurfaceMesh::default(),
        &model,
        UpAxis::ZUp,
    );
}

#[test]
fn a_sequence_gives_one_valid_document_per_surface() {
    let sb = Sandbox::new();
    let run = tank::tank_surfaces(&sb);
    let out = export(
        &sb,
        &[
            "--frames",
            "surfaces",
            "--model",
            run.mesh.to_str().unwrap(),
            "-o",
            "dae",
        ],
    );
    out.ok();
    let mut names: Vec<String> = std::fs::read_dir(sb.path("dae"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let wanted: Vec<String> = tank::FRAMES
        .iter()
        .map(|f| format!("frame_{f:06}.dae"))
        .collect();
    assert_eq!(names, wanted);
    // Every tool on one document (the pipeline test judges every frame).
    let water = read_ply(&sb.path("surfaces/surface_000003.ply")).unwrap();
    let model = model_as_exported(&run.mesh, floodsph::mesh::UpAxis::Z);
    assert_export_valid(
        &sb.path("dae/frame_000003.dae"),
        &water,
        &model,
        UpAxis::ZUp,
    );
}

#[test]
fn stdin_pipe_pinned_date_and_up_axis() {
    let sb = Sandbox::new();
    let run = tank::tank_surfaces(&sb);
    let model = run.mesh.to_str().unwrap();
    let frame = run.frames.join("frame_000002.parquet");
    // `reconstruct FRAME --grid G -o - | export - --model box.obj -o f.dae`
    let mut producer = sb.bin(RECONSTRUCT);
    producer
        .args([frame.to_str().unwrap(), "--grid"])
        .arg(&run.grid)
        .args(["-o", "-", "-q"])
        .stdout(Stdio::piped());
    let mut producer = producer.spawn().unwrap();
    let mut consumer = Command::new(EXPORT);
    consumer
        .current_dir(sb.dir.path())
        .args(["-", "--model", model, "--model-up-axis", "z"])
        .args(["--date", PINNED, "-q", "-o", "piped.dae"])
        .stdin(producer.stdout.take().unwrap());
    let piped = run_command(consumer, None);
    assert!(producer.wait().unwrap().success());
    piped.ok();
    // The same bytes as from the file, twice (a pinned date: nothing else varies).
    let file = "surfaces/surface_000002.ply";
    export(&sb, &[file, "--model", model, "-o", "one.dae"]).ok();
    std::thread::sleep(std::time::Duration::from_millis(1100));
    export(&sb, &[file, "--model", model, "-o", "two.dae"]).ok();
    assert!(same_bytes(&sb.path("piped.dae"), &sb.path("one.dae")));
    assert!(same_bytes(&sb.path("one.dae"), &sb.path("two.dae")));
    // The date is really in the file.
    sb.run(
        EXPORT,
        &[
            file,
            "--model",
            model,
            "--model-up-axis",
            "z",
            "--date",
            "2026-02-01T00:00:00Z",
            "-q",
            "-o",
            "later.dae",
        ],
        None,
    )
    .ok();
    assert!(!same_bytes(&sb.path("one.dae"), &sb.path("later.dae")));
    let report = pycollada_report(&sb.path("one.dae"));
    assert_eq!(report["created"], "2026-01-31T12:00:00+00:00");
    assert_eq!(report["up_axis"], "Z_UP");

    // --up-axis y: a valid Y_UP document holding the same meshes.
    export(
        &sb,
        &[file, "--model", model, "--up-axis", "y", "-o", "y.dae"],
    )
    .ok();
    let report = pycollada_report(&sb.path("y.dae"));
    assert_eq!(report["up_axis"], "Y_UP");
    let water = read_ply(&sb.path(file)).unwrap();
    let model = model_as_exported(&run.mesh, floodsph::mesh::UpAxis::Z);
    assert_export_valid(&sb.path("y.dae"), &water, &model, UpAxis::YUp);
}

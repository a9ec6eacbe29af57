//! glTF export judged by real tools, on surfaces `reconstruct` made from a real `simulate` run
//! of the small tank (tests/common/tank.rs): the Khronos glTF-Validator (npm gltf-validator,
//! run by tools/gltf_validate.mjs) must report no error and no warning on every frame, and
//! trimesh (the test venv's, tests/python/read_glb.py) must read back the water surface and the
//! model with the PLY's and the OBJ's vertex and face counts and positions. Also through the
//! `export` binary: the options COLLADA alone takes are refused, a bad surface leaves no
//! partial `.glb`, and the bytes are the same on a second run.
//!
//! Needs `make node-deps` (tools/node/node_modules) and the test venv: `make test` makes both;
//! a missing one fails loudly.

mod common;
#[path = "common/tank.rs"]
mod tank;

use common::{python, repo, run_command, same_bytes, Sandbox};
use floodsph::ply::read_ply;
use floodsph::surface_mesh::SurfaceMesh;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

const EXPORT: &str = env!("CARGO_BIN_EXE_export");

/// `export --frames surfaces --format gltf -o OUT` with the tank's model.
fn export_gltf(sb: &Sandbox, model: &Path, out: &str) {
    let model = model.to_str().unwrap();
    let args = [
        "--frames",
        "surfaces",
        "--model",
        model,
        "--model-up-axis",
        "z",
        "--format",
        "gltf",
        "-o",
        out,
        "-q",
    ];
    sb.run(EXPORT, &args, None).ok();
}

/// The tank run's surfaces exported as `glb/frame_NNNNNN.glb`; the model's OBJ path.
fn exported(sb: &Sandbox) -> std::path::PathBuf {
    let run = tank::tank_surfaces(sb);
    export_gltf(sb, &run.mesh, "glb");
    run.mesh
}

/// The validator's report of each file (tools/gltf_validate.mjs).
fn validate(files: &[&Path]) -> Vec<Value> {
    let script = repo().join("tools").join("gltf_validate.mjs");
    let modules = repo().join("tools").join("node").join("node_modules");
    assert!(
        modules.join("gltf-validator").exists(),
        "{} is missing: run `make test` (or `make node-deps`)",
        modules.display()
    );
    let mut command = Command::new("node");
    command.arg(script).args(files);
    let run = run_command(command, None);
    run.ok()
        .lines()
        .map(|line| serde_json::from_str(line).expect("one JSON report per line"))
        .collect()
}

/// What trimesh read from `glb` (tests/python/read_glb.py).
fn trimesh_view(glb: &Path) -> Value {
    let mut command = Command::new(python());
    command
        .arg(repo().join("tests").join("python").join("read_glb.py"))
        .arg(glb);
    serde_json::from_str(&run_command(command, None).ok()).expect("trimesh's JSON")
}

/// Asserts trimesh's mesh `name` is `mesh` in glTF's Y-up frame, `(x, y, z) -> (x, z, −y)`.
/// The file holds the mesh's f32 values, which trimesh widens to f64 exactly, so positions
/// must be equal, not close.
fn assert_same_mesh(seen: &Value, name: &str, mesh: &SurfaceMesh) {
    let entry = &seen[name];
    assert_eq!(entry["vertices"], mesh.positions.len(), "{name} vertices");
    assert_eq!(entry["faces"], mesh.triangles.len(), "{name} faces");
    for (v, [x, y, z]) in mesh.positions.iter().enumerate() {
        let read: Vec<f64> = entry["positions"][v]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_f64().unwrap())
            .collect();
        assert_eq!(
            read,
            [*x as f64, *z as f64, -*y as f64],
            "{name} vertex {v}"
        );
    }
    for (t, corners) in mesh.triangles.iter().enumerate() {
        let read: Vec<u64> = entry["triangles"][t]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .collect();
        assert_eq!(read, corners.map(u64::from), "{name} triangle {t}");
    }
}

#[test]
fn every_frame_passes_the_khronos_validator_and_reads_back_in_trimesh() {
    let sb = Sandbox::new();
    let obj = exported(&sb);
    let files: Vec<_> = tank::FRAMES
        .iter()
        .map(|f| sb.path(&format!("glb/frame_{f:06}.glb")))
        .collect();
    let reports = validate(&files.iter().map(|p| p.as_path()).collect::<Vec<_>>());
    assert_eq!(reports.len(), files.len());
    for report in &reports {
        assert_eq!(report["errors"], 0, "{report}");
        assert_eq!(report["warnings"], 0, "{report}");
    }
    let model = common::model_as_exported(&obj, floodsph::mesh::UpAxis::Z);
    for frame in [tank::FRAMES[0], *tank::FRAMES.last().unwrap()] {
        let water = read_ply(&sb.path(&format!("surfaces/surface_{frame:06}.ply"))).unwrap();
        assert!(!water.triangles.is_empty(), "frame {frame} has a surface");
        let seen = trimesh_view(&sb.path(&format!("glb/frame_{frame:06}.glb")));
        assert_same_mesh(&seen, "water", &water);
        assert_same_mesh(&seen, "model", &model);
    }
}

#[test]
fn the_binary_refuses_collada_options_and_leaves_no_partial_file() {
    let sb = Sandbox::new();
    let obj = exported(&sb);
    let model = obj.to_str().unwrap();
    let surface = "surfaces/surface_000002.ply";
    for (flag, value) in [("--up-axis", "y"), ("--date", "2026-01-31T12:00:00Z")] {
        let run = sb.run(
            EXPORT,
            &[
                surface, "--model", model, "--format", "gltf", flag, value, "-o", "x.glb",
            ],
            None,
        );
        run.bad_input(&[flag, "only for --format collada"]);
        assert!(!sb.path("x.glb").exists());
    }
    sb.write(
        "bad.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n",
    );
    let run = sb.run(
        EXPORT,
        &[
            "bad.ply", "--model", model, "--format", "gltf", "-o", "bad.glb",
        ],
        None,
    );
    run.bad_input(&["bad.ply"]);
    assert!(!sb.path("bad.glb").exists(), "no partial file");
    assert!(
        sb.files().iter().all(|f| !f.starts_with("bad.glb")),
        "no temporary left: {:?}",
        sb.files()
    );
    // The same inputs give the same bytes.
    export_gltf(&sb, &obj, "again");
    for frame in tank::FRAMES {
        let name = format!("frame_{frame:06}.glb");
        assert!(same_bytes(
            &sb.path("glb").join(&name),
            &sb.path("again").join(&name)
        ));
    }
}

/// Blender's own glTF importer (what artists use), beside the COLLADA one of tests/collada.rs.
/// Ignored by default: it needs Debian's `blender` package (3.4, ~200 packages), which
/// `make test` does not install. Its glTF importer also needs `python3-numpy` (Debian packages
/// it separately). Run it with `apt-get install blender python3-numpy` and
/// `cargo test --release --test gltf -- --ignored blender_imports_the_glb`.
#[test]
#[ignore = "needs Debian's blender package; see the doc comment"]
fn blender_imports_the_glb() {
    let blender = std::path::PathBuf::from("/usr/bin/blender");
    assert!(
        blender.exists(),
        "/usr/bin/blender is missing: `apt-get install blender python3-numpy` (Debian bookworm: 3.4.1)"
    );
    let sb = Sandbox::new();
    let obj = exported(&sb);
    let frame = *tank::FRAMES.last().unwrap();
    let water = read_ply(&sb.path(&format!("surfaces/surface_{frame:06}.ply"))).unwrap();
    let model = common::model_as_exported(&obj, floodsph::mesh::UpAxis::Z);
    let mut command = Command::new(&blender);
    command
        .args(["-b", "--factory-startup", "--python"])
        .arg(repo().join("tests/collada/blender_import.py"))
        .arg("--")
        .arg(sb.path(&format!("glb/frame_{frame:06}.glb")));
    let stdout = run_command(command, None).stdout();
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("FLOODSPH-REPORT "))
        .unwrap_or_else(|| panic!("no report from blender:\n{stdout}"));
    let report: Value = serde_json::from_str(line).unwrap();
    assert_eq!(report["result"], serde_json::json!(["FINISHED"]));
    let objects = report["objects"].as_array().unwrap();
    let names: Vec<&str> = objects
        .iter()
        .map(|o| o["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["model", "water"]);
    for (object, mesh, alpha) in [(&objects[0], &model, 1.0f32), (&objects[1], &water, 0.6)] {
        let name = object["name"].as_str().unwrap();
        assert_eq!(object["vertices"], mesh.positions.len(), "{name}");
        assert_eq!(object["faces"], mesh.triangles.len(), "{name}");
        assert_eq!(object["material"], object["name"], "{name}");
        assert_eq!(object["alpha"].as_f64().unwrap() as f32, alpha, "{name}");
        common::assert_blender_world(object, mesh, name);
    }
}

/// `python3 -m http.server` on a free loopback port, serving `dir`; killed on drop.
struct StaticServer {
    child: std::process::Child,
    port: u16,
}

impl StaticServer {
    fn start(dir: &Path) -> StaticServer {
        use std::io::BufRead;
        let mut child = Command::new("python3")
            .args(["-u", "-m", "http.server", "0", "--bind", "127.0.0.1", "-d"])
            .arg(dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("starting python3 -m http.server");
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        // "Serving HTTP on 127.0.0.1 port 41234 (http://127.0.0.1:41234/) ..."
        let port = line
            .split_whitespace()
            .skip_while(|w| *w != "port")
            .nth(1)
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("no port in `{line}`"));
        StaticServer { child, port }
    }
}

impl Drop for StaticServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The viewer page (tools/viewer, assembled by its build.py as `make viewer` does) on the tank
/// run's frames, in Debian's headless Chromium driven by playwright-core
/// (tools/viewer_check.mjs), served by a local static server and opened from disk (file://):
/// no console error; with the water hidden no water-coloured pixel;
/// on the first and the last frame, water pixels, all inside the box the frame's water mesh
/// projects to (the page computes it with its camera). The frame rates are printed.
#[test]
fn the_viewer_shows_the_water_where_the_frame_puts_it() {
    assert!(
        Path::new("/usr/bin/chromium").exists(),
        "/usr/bin/chromium is missing: run `make test` (Debian's chromium)"
    );
    let sb = Sandbox::new();
    exported(&sb);
    let mut command = Command::new("python3");
    command
        .arg(repo().join("tools/viewer/build.py"))
        .arg(sb.path("viewer"))
        .arg(sb.path("glb"))
        .arg(sb.path("small_dam.toml"));
    run_command(command, None).ok();
    let server = StaticServer::start(&sb.path("viewer"));
    let last = tank::FRAMES.len() - 1;
    // From the static server, then opened from disk (file://): the same checks.
    let page = sb.path("viewer").join("index.html");
    for url in [
        format!("http://127.0.0.1:{}/", server.port),
        format!("file://{}", page.display()),
    ] {
        let mut command = Command::new("node");
        command
            .arg(repo().join("tools/viewer_check.mjs"))
            .arg(&url)
            .arg(sb.path("viewer.png"))
            .args(["0".to_string(), last.to_string()]);
        let report: Value = serde_json::from_str(&run_command(command, None).ok()).unwrap();
        eprintln!("{url}: {report}");
        assert_eq!(
            report["errors"],
            serde_json::json!([]),
            "{url}: console errors"
        );
        assert_eq!(report["frames"], tank::FRAMES.len());
        assert_eq!(report["hidden"]["inside"], 0);
        assert_eq!(
            report["hidden"]["outside"], 0,
            "{url}: water pixels without water"
        );
        for shown in report["shown"].as_array().unwrap() {
            // A few hundred pixels at least: the tank's water covers a good part of a
            // 960 × 540 view; none outside its projected box (2 px margin for antialiasing).
            assert!(
                shown["pixels"]["inside"].as_u64().unwrap() > 500,
                "{url}: {shown}"
            );
            assert_eq!(shown["pixels"]["outside"], 0, "{url}: {shown}");
        }
    }
    assert!(sb.path("viewer.png").exists());
}

//! `tools/preview.py` (what `make preview` runs) rendering a small exported scene with Blender.
//!
//! Ignored by default, like `blender_imports_both_up_axes` in tests/collada.rs: they need
//! Debian's `blender` package (3.4, about 650 MB), which `make test` does not install. Run them
//! with `apt-get install blender` and `cargo test --release --test preview -- --ignored`.
//! The rendered PNG is read back by a second Blender process (tests/preview/png_stats.py,
//! Blender's image loader, not the renderer) that counts water-blue and model-grey pixels.

mod common;

use common::{run_command, Run, Sandbox};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn blender() -> PathBuf {
    let blender = PathBuf::from("/usr/bin/blender");
    assert!(
        blender.exists(),
        "/usr/bin/blender is missing: `apt-get install blender` (Debian bookworm: 3.4.1)"
    );
    blender
}

/// Blender running `tools/preview.py` in the sandbox with `args` after the `--`.
fn preview(sandbox: &Sandbox, args: &[&str]) -> Run {
    let mut command = sandbox.bin(blender().to_str().unwrap());
    command
        .args([
            "--background",
            "--factory-startup",
            "--python-exit-code",
            "2",
        ])
        .arg("--python")
        .arg(common::repo().join("tools/preview.py"))
        .arg("--")
        .args(args);
    run_command(command, None)
}

/// The corners and outward-wound triangles (1-based, OBJ style) of an axis-aligned box.
fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let corners = (0..8)
        .map(|i| {
            let pick = |axis: usize| {
                if i >> axis & 1 == 1 {
                    hi[axis]
                } else {
                    lo[axis]
                }
            };
            [pick(0), pick(1), pick(2)]
        })
        .collect();
    // Corner i has x from bit 0, y from bit 1, z from bit 2; each quad counter-clockwise seen
    // from outside: -x, +x, -y, +y, -z, +z.
    let quads = [
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    let triangles = quads
        .iter()
        .flat_map(|[a, b, c, d]| [[a + 1, b + 1, c + 1], [a + 1, c + 1, d + 1]])
        .collect();
    (corners, triangles)
}

/// A Z-up OBJ of a ground plate with one building, and an ASCII PLY of a slab of water beside
/// it, exported together to `scene.dae` by the real `export` binary.
fn small_scene(sandbox: &Sandbox) -> PathBuf {
    let mut obj = String::from("o model\n");
    let mut offset = 0;
    for (lo, hi) in [
        ([0.0, 0.0, -0.5], [40.0, 20.0, 0.0]),
        ([24.0, 6.0, 0.0], [32.0, 14.0, 10.0]),
    ] {
        let (corners, triangles) = cuboid(lo, hi);
        for [x, y, z] in &corners {
            obj += &format!("v {x} {y} {z}\n");
        }
        for [a, b, c] in &triangles {
            obj += &format!("f {} {} {}\n", a + offset, b + offset, c + offset);
        }
        offset += corners.len();
    }
    sandbox.write("model.obj", obj);

    let (corners, triangles) = cuboid([2.0, 2.0, 0.01], [14.0, 18.0, 2.0]);
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        corners.len(),
        triangles.len()
    );
    for [x, y, z] in &corners {
        ply += &format!("{x} {y} {z}\n");
    }
    for [a, b, c] in &triangles {
        ply += &format!("3 {} {} {}\n", a - 1, b - 1, c - 1);
    }
    sandbox.write("water.ply", ply);

    let args = [
        "water.ply",
        "--model",
        "model.obj",
        "--model-up-axis",
        "z",
        "-o",
        "scene.dae",
        "-q",
    ];
    sandbox.run(env!("CARGO_BIN_EXE_export"), &args, None).ok();
    sandbox.path("scene.dae")
}

/// What tests/preview/png_stats.py sees in a PNG.
fn png_stats(png: &Path) -> Value {
    let mut command = Command::new(blender());
    command
        .args(["-b", "--factory-startup", "--python"])
        .arg(common::repo().join("tests/preview/png_stats.py"))
        .arg("--")
        .arg(png);
    let stdout = run_command(command, None).ok();
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("FLOODSPH-REPORT "))
        .unwrap_or_else(|| panic!("no report from png_stats.py:\n{stdout}"));
    serde_json::from_str(line).unwrap()
}

#[test]
#[ignore = "needs Debian's blender package; see the module doc"]
fn renders_the_water_and_the_model_in_frame() {
    let sandbox = Sandbox::new();
    small_scene(&sandbox);
    let args = [
        "--dae",
        "scene.dae",
        "--out",
        "shots/scene.png",
        "--samples",
        "4",
        "--resolution",
        "192",
        "108",
    ];
    let stdout = preview(&sandbox, &args).ok();
    assert!(
        stdout.contains("192x108, 4 samples") && stdout.contains("2 objects (with water)"),
        "summary line missing or wrong:\n{stdout}"
    );
    // The directory is created, the temporary file renamed away.
    let png = sandbox.path("shots/scene.png");
    let names: Vec<_> = std::fs::read_dir(sandbox.path("shots"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["scene.png"]);

    let stats = png_stats(&png);
    assert_eq!(
        (stats["width"].as_u64(), stats["height"].as_u64()),
        (Some(192), Some(108))
    );
    // The water slab covers 12 x 16 m of the 40 x 20 m plate, about a quarter of it; the plate
    // fills a good part of the picture after the framing, so even seen obliquely the water
    // should be several per cent of the pixels and the grey model more. 2 % and 5 % are far
    // below that (a camera pointing past the scene, or materials not applied, give ~0), yet
    // well above the speckle that noise at 4 samples could produce.
    let water = stats["water"].as_f64().unwrap();
    let grey = stats["grey"].as_f64().unwrap();
    assert!(water > 0.02, "water-blue pixels: {water} ({stats})");
    assert!(grey > 0.05, "model-grey pixels: {grey} ({stats})");
}

#[test]
#[ignore = "needs Debian's blender package; see the module doc"]
fn bad_input_fails_with_one_line_and_no_output() {
    let sandbox = Sandbox::new();
    preview(&sandbox, &["--dae", "missing.dae", "--out", "a.png"])
        .bad_input(&["missing.dae", "no such file"]);

    sandbox.write("broken.dae", "garbage, not XML\n");
    preview(&sandbox, &["--dae", "broken.dae", "--out", "b.png"])
        .bad_input(&["broken.dae", "COLLADA import failed"]);

    // Valid COLLADA with nothing in it to render.
    sandbox.write(
        "empty.dae",
        "<?xml version=\"1.0\"?>\n<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" \
         version=\"1.4.1\"><asset><created>2026-01-01T00:00:00Z</created>\
         <modified>2026-01-01T00:00:00Z</modified></asset></COLLADA>\n",
    );
    preview(&sandbox, &["--dae", "empty.dae", "--out", "c.png"])
        .bad_input(&["empty.dae", "no mesh objects"]);

    small_scene(&sandbox);
    preview(&sandbox, &["--dae", "scene.dae", "--out", "d.jpg"]).bad_input(&["--out", ".png"]);
    preview(
        &sandbox,
        &["--dae", "scene.dae", "--out", "e.png", "--samples", "0"],
    )
    .bad_input(&["--samples", "positive"]);

    let pictures: Vec<_> = sandbox
        .files()
        .into_iter()
        .filter(|n| n.contains(".png") || n.contains(".jpg"))
        .collect();
    assert!(pictures.is_empty(), "partial output left: {pictures:?}");
}

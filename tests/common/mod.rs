//! The integration-test harness: runs the real binaries in a temporary directory, as a user would.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// The repository root (for bundled scenes and `tests/data`).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A file under `tests/data/`.
pub fn data(name: &str) -> PathBuf {
    repo().join("tests").join("data").join(name)
}

/// The test venv's Python (made by `make venv`, which `make test` runs first).
pub fn python() -> PathBuf {
    let python = repo().join(".venv").join("bin").join("python");
    assert!(
        python.exists(),
        "{} is missing: run `make test` (or `make venv`) to create the test venv",
        python.display()
    );
    python
}

/// What a finished command printed and how it exited.
pub struct Run {
    pub output: Output,
}

impl Run {
    pub fn code(&self) -> i32 {
        self.output.status.code().unwrap_or(-1)
    }
    pub fn stdout(&self) -> String {
        String::from_utf8_lossy(&self.output.stdout).into_owned()
    }
    pub fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.output.stderr).into_owned()
    }
    /// Asserts success and returns stdout.
    pub fn ok(&self) -> String {
        assert_eq!(
            self.code(),
            0,
            "command failed\nstdout:\n{}\nstderr:\n{}",
            self.stdout(),
            self.stderr()
        );
        self.stdout()
    }
    /// Asserts exit code 2 with a one-line `error:` message containing every `needle`.
    pub fn bad_input(&self, needles: &[&str]) -> String {
        let stderr = self.stderr();
        assert_eq!(self.code(), 2, "expected exit 2, stderr:\n{stderr}");
        let line = stderr
            .lines()
            .find(|l| l.starts_with("error: "))
            .unwrap_or_else(|| panic!("no `error:` line in stderr:\n{stderr}"));
        for needle in needles {
            assert!(line.contains(needle), "`{needle}` not in `{line}`");
        }
        line.to_string()
    }
}

/// A temporary working directory in which binaries are run.
pub struct Sandbox {
    pub dir: tempfile::TempDir,
}

impl Sandbox {
    pub fn new() -> Self {
        Sandbox {
            dir: tempfile::tempdir().expect("temporary directory"),
        }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    pub fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.path(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&path, contents).unwrap();
        path
    }

    /// The names of the files in the sandbox (to prove no partial output was left).
    pub fn files(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// A command for one of the crate's binaries, run inside the sandbox.
    pub fn bin(&self, exe: &str) -> Command {
        let mut command = Command::new(exe);
        command.current_dir(self.dir.path());
        command.stdin(Stdio::null());
        command
    }

    /// Runs a binary with arguments and optional stdin.
    pub fn run(&self, exe: &str, args: &[&str], stdin: Option<&[u8]>) -> Run {
        let mut command = self.bin(exe);
        command.args(args);
        run_command(command, stdin)
    }
}

/// Runs a command to completion, feeding `stdin` if given.
pub fn run_command(mut command: Command, stdin: Option<&[u8]>) -> Run {
    use std::io::Write;
    command.stdout(Stdio::piped()).stderr(Stdio::piped());
    if stdin.is_some() {
        command.stdin(Stdio::piped());
    }
    let mut child = command.spawn().expect("spawning binary");
    if let Some(input) = stdin {
        let mut pipe = child.stdin.take().unwrap();
        pipe.write_all(input).unwrap();
    }
    Run {
        output: child.wait_with_output().expect("waiting for binary"),
    }
}

/// Compares two files byte for byte.
pub fn same_bytes(a: &Path, b: &Path) -> bool {
    std::fs::read(a).unwrap() == std::fs::read(b).unwrap()
}

/// The rows of a reference CSV under `tests/data/reference/` (`#` lines and the header row
/// skipped), each parsed to numbers.
pub fn reference_rows(name: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(data(&format!("reference/{name}"))).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect()
}

/// Builds the grid `grid` of `mesh` (Z up) in the sandbox with a volume map for support radius
/// `h` and the fluid inside (a tank), cells of `h / 2`.
pub fn tank_grid_with_volume_map(sandbox: &Sandbox, mesh: &str, h: f64, grid: &str) {
    let (h, cell) = (h.to_string(), (h / 2.0).to_string());
    sandbox
        .run(
            env!("CARGO_BIN_EXE_preprocess"),
            &[
                mesh,
                "-q",
                "--up-axis",
                "z",
                "--support-radius",
                &h,
                "--cell-size",
                &cell,
                "--fluid-side",
                "inside",
                "-o",
                grid,
            ],
            None,
        )
        .ok();
}

/// Every frame of a frames directory, in order.
pub fn read_frames(dir: &Path) -> Vec<floodsph::frames::FrameData> {
    use floodsph::frames::{frame_path, list_frames, read_frame};
    list_frames(dir)
        .unwrap()
        .into_iter()
        .map(|f| read_frame(frame_path(dir, f), Some(f)).unwrap())
        .collect()
}

/// Every f64 column of a Parquet file, by name (other columns left out).
pub fn f64_columns(path: &Path) -> std::collections::HashMap<String, Vec<f64>> {
    floodsph::gauges::files::read_f64_columns(path).unwrap()
}

/// SplitMix64, as in examples/generate_city.rs: the same selection on every platform.
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Meshes (boxes, sheets) as the separate shells of one object, as city models come.
pub fn boxes(parts: &[floodsph::mesh::TriMesh]) -> floodsph::mesh::LoadedMesh {
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for part in parts {
        let base = vertices.len() as u32;
        vertices.extend_from_slice(&part.vertices);
        triangles.extend(part.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    let (mesh, _) = floodsph::mesh::TriMesh::from_triangles(&vertices, &triangles).unwrap();
    floodsph::mesh::LoadedMesh::from_mesh(mesh, "boxes")
}

/// Per-layer sums `(Σ z, Σ p, count)` of a column at rest in a square tank `width` m across
/// (layers of thickness `s` m, `layers + 1` of them): the interior, and the particles within `h`
/// of a side wall, over `frames`.
pub type LayerSums = Vec<(f64, f64, usize)>;

pub fn column_layers(
    frames: &[&floodsph::frames::FrameData],
    (s, h, width): (f64, f64, f64),
    layers: usize,
) -> (LayerSums, LayerSums) {
    let mut interior = vec![(0.0, 0.0, 0usize); layers + 1];
    let mut wall = vec![(0.0, 0.0, 0usize); layers + 1];
    for frame in frames {
        let pressure = frame.pressure.as_ref().unwrap();
        for (p, &pr) in frame.position.iter().zip(pressure) {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            let k = ((z / s).floor() as usize).min(layers);
            let near_wall = x < h || x > width - h || y < h || y > width - h;
            let sums = if near_wall {
                &mut wall[k]
            } else {
                &mut interior[k]
            };
            sums.0 += z;
            sums.1 += pr as f64;
            sums.2 += 1;
        }
    }
    (interior, wall)
}

/// The largest `|p − ρ g (H − z)| / (ρ g H)` of the interior and of the wall layers, every
/// layer but the top two (the free surface), against
/// tests/data/reference/hydrostatic_tank_pressure.csv; prints each layer.
pub fn worst_layer_errors(
    (interior, wall): (&LayerSums, &LayerSums),
    surface: f64,
    rho_g_h: f64,
) -> (f64, f64) {
    let reference: Vec<(f64, f64)> = reference_rows("hydrostatic_tank_pressure.csv")
        .into_iter()
        .map(|f| (f[0], f[2]))
        .collect();
    let interpolate = |x: f64| {
        let w = reference
            .windows(2)
            .find(|w| x >= w[0].0 && x <= w[1].0)
            .unwrap_or_else(|| panic!("{x} outside the reference"));
        w[0].1 + (x - w[0].0) / (w[1].0 - w[0].0) * (w[1].1 - w[0].1)
    };
    let layers = interior.len() - 1;
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..layers.saturating_sub(1) {
        for (which, sums) in [(0, &interior[k]), (1, &wall[k])] {
            if sums.2 == 0 {
                continue;
            }
            let z = sums.0 / sums.2 as f64;
            let mean = sums.1 / sums.2 as f64;
            let expected = rho_g_h * interpolate(z / surface);
            let error = (mean - expected) / rho_g_h;
            eprintln!(
                "layer {k:2} {} z {z:.4}: p {mean:7.1} Pa, ρ g (H − z) {expected:7.1} Pa, {:+.2} % of ρ g H",
                if which == 0 { "interior" } else { "walls   " },
                100.0 * error
            );
            if which == 0 {
                worst.0 = worst.0.max(error.abs());
            } else {
                worst.1 = worst.1.max(error.abs());
            }
        }
    }
    worst
}

/// The mean over rows with `time ≥ from` of every f64 column of a Parquet file.
pub fn means_from(path: &std::path::Path, from: f64) -> std::collections::HashMap<String, f64> {
    let columns = f64_columns(path);
    let late: Vec<bool> = columns["time"].iter().map(|&t| t >= from - 1e-9).collect();
    let count = late.iter().filter(|&&l| l).count() as f64;
    columns
        .into_iter()
        .map(|(name, values)| {
            let sum: f64 = values
                .iter()
                .zip(&late)
                .filter(|(_, &l)| l)
                .map(|(v, _)| v)
                .sum();
            (name, sum / count)
        })
        .collect()
}

/// The particle mass the run used (its scene in a frame's metadata).
pub fn scene_mass(out: &std::path::Path) -> f64 {
    let frame =
        floodsph::frames::read_frame(floodsph::frames::frame_path(out, 0), Some(0)).unwrap();
    floodsph::scene::Scene::from_json(&frame.metadata.scene_json.unwrap())
        .unwrap()
        .physics
        .particle_mass
}

/// The free surface of a column at rest: over `frames`, the mean of the top particle's height
/// plus half the spacing `s` (a particle stands for a cube of side `s`), m.
pub fn settled_surface(frames: &[&floodsph::frames::FrameData], s: f64) -> f64 {
    frames
        .iter()
        .map(|f| {
            f.position
                .iter()
                .map(|p| p[2] as f64)
                .fold(f64::MIN, f64::max)
        })
        .sum::<f64>()
        / frames.len() as f64
        + 0.5 * s
}

/// The model as `export` puts it in a document: the OBJ loaded into the Z-up world (`up_axis`:
/// the file's, as `--model-up-axis`), with area-weighted vertex normals.
pub fn model_as_exported(
    obj: &Path,
    up_axis: floodsph::mesh::UpAxis,
) -> floodsph::surface_mesh::SurfaceMesh {
    let options = floodsph::mesh::ObjOptions {
        scale: 1.0,
        up_axis,
    };
    let loaded = floodsph::mesh::load_obj(obj, &options).expect("loading the model");
    floodsph::collada::surface_from_model(&loaded.mesh.vertices, &loaded.mesh.triangles)
        .expect("model normals")
}

/// Asserts that Blender's report of an imported object (`world`: its vertices in world space,
/// tests/collada/blender_import.py) puts every vertex of `mesh` where the file had it, to
/// 1e-5 m: Blender applies a file's up axis with an f32 rotation, whose errors of cos(90°) in
/// f32 (~4e-8) times coordinates up to 10 m stay below that, far below any visible offset.
pub fn assert_blender_world(
    object: &serde_json::Value,
    mesh: &floodsph::surface_mesh::SurfaceMesh,
    what: &str,
) {
    let world = object["world"].as_array().unwrap();
    assert_eq!(world.len(), mesh.positions.len(), "{what}");
    for (seen, written) in world.iter().zip(&mesh.positions) {
        for axis in 0..3 {
            let component = seen[axis].as_f64().unwrap();
            assert!(
                (component - written[axis] as f64).abs() < 1e-5,
                "{what}: blender put {written:?} at {seen}"
            );
        }
    }
}

/// Asserts that `frame` still holds `particles` particles and that none is behind a wall of
/// `obstacle` (the grid's signed distance) or inside the model (the driver's ray test).
/// Tolerance: the f32 rounding of a stored position (4 ulp of its largest coordinate).
pub fn assert_frame_in_model(
    obstacle: &floodsph::simulation::setup::Obstacle,
    frame: &floodsph::frames::FrameData,
    particles: usize,
) {
    use floodsph::geometry::Vec3;
    let points: Vec<Vec3> = frame
        .position
        .iter()
        .map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect();
    assert_eq!(
        points.len(),
        particles,
        "frame {}: particles lost",
        frame.frame
    );
    let behind = points
        .iter()
        .filter(|p| {
            obstacle.grid.query(p).is_some_and(|q| {
                obstacle.side.fluid_distance(q.signed_distance)
                    < -4.0 * f32::EPSILON as f64 * p.amax().max(1.0)
            })
        })
        .count();
    assert_eq!(behind, 0, "frame {}: {behind} behind a wall", frame.frame);
    assert_eq!(
        floodsph::simulation::setup::count_inside(obstacle, &points).unwrap(),
        0
    );
}

/// Asserts that every frame of the frames directory `one` has the same bytes in `two` (a run
/// at 1 thread against one at 2).
pub fn assert_same_frames(one: &Path, two: &Path) {
    for f in floodsph::frames::list_frames(one).unwrap() {
        assert!(
            same_bytes(
                &floodsph::frames::frame_path(one, f),
                &floodsph::frames::frame_path(two, f)
            ),
            "frame {f} differs between 1 and 2 threads"
        );
    }
}

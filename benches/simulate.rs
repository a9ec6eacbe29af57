//! `simulate` end to end, as a user runs it (the real binaries, frames written): the paper's
//! Table 1 (steps per second for the cuboid and the city with each collision method, and the
//! grid's precomputation time) and the throughput of a dam break at 10 k, 100 k and 1 M
//! particles, and DFSPH beside WCSPH on a 32 768-particle dam break (after SPlisHSPlasH's
//! DamBreakModel). Prints figures, asserts no timing. `cargo bench --bench simulate`
//! (`-- --quick`: Table 1 only, shorter runs; `-- --no-million`: skip the 1 M run). Run without
//! `--bench` (as `cargo test --all-targets`, i.e. `make test`, does) it is a smoke test of a few
//! seconds: the same code on runs of a few steps.
//!
//! fps: the paper's "frames per second" of its interactive runs is one simulation step per
//! displayed frame, so here fps = solver steps per wall second (frames are written at the
//! scene's rate meanwhile, as in a real run). The machine is shared: each figure is also given
//! per user-CPU second of the child process (`/proc/self/stat` cutime, 100 Hz ticks), which
//! other users' load does not inflate. Runs start from rest; the cuboid runs cover the collapse
//! and the wall impact (0.5 s), the city runs the first second of the release.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[path = "common/table1.rs"]
mod table1;

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");
const PREPROCESS: &str = env!("CARGO_BIN_EXE_preprocess");

/// Children's user + system CPU time so far, s (Linux; 0 elsewhere).
fn children_cpu() -> (f64, f64) {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return (0.0, 0.0);
    };
    // Fields after the parenthesised command name; cutime and cstime are fields 16 and 17.
    let rest = &stat[stat.rfind(')').unwrap_or(0) + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
            / 100.0
    };
    (tick(13), tick(14))
}

struct Timed {
    wall: f64,
    user: f64,
    stderr: String,
}

fn timed(command: &mut Command) -> Timed {
    let before = children_cpu();
    let started = Instant::now();
    let output = command.output().expect("running a binary");
    let wall = started.elapsed().as_secs_f64();
    let after = children_cpu();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "{command:?} failed:\n{stderr}");
    Timed {
        wall,
        user: after.0 - before.0,
        stderr,
    }
}

fn preprocess(mesh: &Path, up: &str, cell: f64, band: f64, out: &Path) -> Timed {
    preprocess_with(mesh, up, cell, band, out, &[])
}

/// `preprocess` with `extra` arguments (the volume map's `--support-radius`, `--fluid-side`).
fn preprocess_with(
    mesh: &Path,
    up: &str,
    cell: f64,
    band: f64,
    out: &Path,
    extra: &[&str],
) -> Timed {
    timed(
        Command::new(PREPROCESS)
            .args([
                mesh.to_str().unwrap(),
                "-q",
                "--up-axis",
                up,
                "--cell-size",
                &cell.to_string(),
                "--band",
                &band.to_string(),
                "-o",
                out.to_str().unwrap(),
            ])
            .args(extra),
    )
}

/// Figures parsed from `simulate`'s summary line.
struct Summary {
    particles: u64,
    steps: u64,
    neighbours: f64,
}

fn summary(stderr: &str) -> Summary {
    let line = stderr
        .lines()
        .rfind(|l| l.starts_with("simulate:"))
        .unwrap_or_else(|| panic!("no summary in:\n{stderr}"));
    let number_before = |unit: &str| -> f64 {
        let end = line
            .find(unit)
            .unwrap_or_else(|| panic!("no `{unit}` in `{line}`"));
        line[..end]
            .split([' ', '('])
            .rfind(|w| !w.is_empty())
            .and_then(|w| w.parse().ok())
            .unwrap_or_else(|| panic!("no number before `{unit}` in `{line}`"))
    };
    Summary {
        particles: number_before(" particles (") as u64,
        steps: number_before(" steps") as u64,
        neighbours: number_before(" neighbours"),
    }
}

fn simulate(scene: &Path, grid: &Path, out: &Path) -> (Timed, Summary) {
    let t = timed(Command::new(SIMULATE).args([
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--grid",
        grid.to_str().unwrap(),
    ]));
    let s = summary(&t.stderr);
    (t, s)
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A copy of a bundled scene with absolute mesh path and `edits` (duration, fps, method).
fn scene_variant(
    dir: &Path,
    source: &str,
    mesh: &str,
    edits: &[(&str, String)],
    name: &str,
) -> PathBuf {
    let mesh_path = repo().join(mesh);
    let file = mesh_path.file_name().unwrap().to_str().unwrap();
    let mesh_line = format!("mesh = \"{file}\"");
    let mut all = vec![(
        mesh_line.as_str(),
        format!("mesh = \"{}\"", mesh_path.display()),
    )];
    all.extend(edits.iter().map(|(from, to)| (*from, to.clone())));
    let text = table1::scene_text(&repo(), source, &all).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// How long the runs are.
#[derive(Copy, Clone, PartialEq)]
enum Mode {
    Full,
    Quick,
    Smoke,
}

/// The simulated time of a Table 1 run: the cuboid runs cover the collapse and the wall impact,
/// the city runs the release.
fn run_duration(scene: &str, mode: Mode) -> f64 {
    match (scene, mode) {
        ("cuboid", Mode::Full) => 0.5,
        ("cuboid", Mode::Quick) => 0.2,
        (_, Mode::Full) => 1.0,
        (_, Mode::Quick) => 0.4,
        (_, Mode::Smoke) => 0.04,
    }
}

fn table1(dir: &Path, mode: Mode) {
    println!("\nTable 1 (paper: Intel P9400 2.4 GHz, mostly one core)");
    println!(
        "| scene | particles | method | steps | fps (steps / wall s) | steps / CPU s | paper fps | neighbours |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut precomputation = Vec::new();
    for row in &table1::TABLE1 {
        let grid = dir.join(format!("{}.grid", row.name));
        precomputation.push(preprocess(
            &repo().join(row.mesh),
            row.up_axis,
            row.grid_cell,
            row.grid_band,
            &grid,
        ));
        let duration = run_duration(row.name, mode);
        for (m, method) in table1::METHODS.iter().enumerate() {
            let scene = scene_variant(
                dir,
                row.scene,
                row.mesh,
                &row.edits(duration, method),
                &format!("{}_{method}.toml", row.name),
            );
            let (t, s) = simulate(&scene, &grid, &dir.join(format!("{}_{method}", row.name)));
            println!(
                "| {} | {} (paper {}) | {method} | {} | {:.1} | {:.1} | {} | {:.1} |",
                row.name,
                s.particles,
                row.paper_particles,
                s.steps,
                s.steps as f64 / t.wall,
                s.steps as f64 / t.user.max(1e-9),
                row.paper_fps[m],
                s.neighbours
            );
        }
    }
    for (row, t) in table1::TABLE1.iter().zip(&precomputation) {
        println!(
            "| precomputation | | {} grid (cell {} m, band {} m) | | {:.2} s wall, {:.2} s CPU | | paper {} | |",
            row.name, row.grid_cell, row.grid_band, t.wall, t.user, row.paper_precomputation
        );
    }
}

/// The cost of the volume-map walls against the paper's distance method (issue 10's targets:
/// a step at most 1.2×, the grid build at most 2×), on the Table 1 scenes with their own
/// support radius `h` (the band). Both runs from rest over the same simulated time; the step
/// counts differ a little (the continuity density changes the adaptive step), so the figure
/// is the time per step. The smoke run (`cargo test`) does the cuboid only.
fn walls(dir: &Path, mode: Mode) {
    println!(
        "\nWalls: the volume-map model against the distance method (time per step; grid build)"
    );
    println!(
        "| scene | particles | distance: steps, ms/step wall, CPU | volume-map: steps, ms/step wall, CPU | ratio wall, CPU (target ≤ 1.2) |"
    );
    println!("|---|---|---|---|---|");
    let mut builds = Vec::new();
    let rows = if mode == Mode::Smoke { 1 } else { 2 };
    for row in &table1::TABLE1[..rows] {
        let mesh = repo().join(row.mesh);
        let (cell, h) = (row.grid_cell, row.grid_band);
        let plain = dir.join(format!("{}_plain.grid", row.name));
        let mapped = dir.join(format!("{}_map.grid", row.name));
        let t_plain = preprocess(&mesh, row.up_axis, cell, h, &plain);
        let h_text = h.to_string();
        let map_args = ["--support-radius", &h_text, "--fluid-side", row.fluid_side];
        let t_map = preprocess_with(&mesh, row.up_axis, cell, h, &mapped, &map_args);
        let size = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len()) as f64 / 1048576.0;
        builds.push((row.name, t_plain, t_map, size(&plain), size(&mapped)));
        let duration = run_duration(row.name, mode);
        let run = |method: &str, grid: &Path| {
            let scene = scene_variant(
                dir,
                row.scene,
                row.mesh,
                &row.edits(duration, method),
                &format!("{}_walls_{method}.toml", row.name),
            );
            simulate(
                &scene,
                grid,
                &dir.join(format!("{}_walls_{method}", row.name)),
            )
        };
        let (td, sd) = run("distance", &plain);
        let (tv, sv) = run("volume-map", &mapped);
        let per_step = |t: f64, s: &Summary| 1e3 * t / s.steps.max(1) as f64;
        let (dw, du) = (per_step(td.wall, &sd), per_step(td.user, &sd));
        let (vw, vu) = (per_step(tv.wall, &sv), per_step(tv.user, &sv));
        println!(
            "| {} | {} | {}, {dw:.2}, {du:.2} | {}, {vw:.2}, {vu:.2} | {:.2}, {:.2} |",
            row.name,
            sd.particles,
            sd.steps,
            sv.steps,
            vw / dw,
            vu / du.max(1e-9)
        );
    }
    println!(
        "\n| grid | without the map: wall s, CPU s, MiB | with the map: wall s, CPU s, MiB | ratio wall, CPU (target ≤ 2) |"
    );
    println!("|---|---|---|---|");
    for (name, a, b, size_a, size_b) in builds {
        println!(
            "| {name} | {:.2}, {:.2}, {size_a:.1} | {:.2}, {:.2}, {size_b:.1} | {:.2}, {:.2} |",
            a.wall,
            a.user,
            b.wall,
            b.user,
            b.wall / a.wall,
            b.user / a.user.max(1e-9)
        );
    }
}

/// The box tank of [`solvers`], `size` m from the origin, as OBJ (outward normals, Z up).
fn tank_obj(size: [f64; 3]) -> String {
    let [x, y, z] = size;
    let mut text = String::new();
    for (a, b, c) in [(0.0, 0.0, 0.0), (x, 0.0, 0.0), (x, y, 0.0), (0.0, y, 0.0)]
        .into_iter()
        .chain([(0.0, 0.0, z), (x, 0.0, z), (x, y, z), (0.0, y, z)])
    {
        text += &format!("v {a} {b} {c}\n");
    }
    for face in [
        [1, 4, 3],
        [1, 3, 2],
        [5, 6, 7],
        [5, 7, 8],
        [1, 2, 6],
        [1, 6, 5],
        [4, 8, 7],
        [4, 7, 3],
        [1, 5, 8],
        [1, 8, 4],
        [2, 3, 7],
        [2, 7, 6],
    ] {
        text += &format!("f {} {} {}\n", face[0], face[1], face[2]);
    }
    text
}

/// DFSPH beside WCSPH on one dam break after SPlisHSPlasH's DamBreakModel: a block of
/// 32 × 32 × 32 particles (s = 0.03 m, 0.96 m a side) released in a 3.2 × 0.96 × 1.6 m tank,
/// the volume-map walls, `duration` s simulated; each solver's steps, iterations and wall time.
fn solvers(dir: &Path, duration: f64) {
    let (s, h) = (0.03, 0.06);
    let mesh = dir.join("solvers_tank.obj");
    std::fs::write(&mesh, tank_obj([3.2, 0.96, 1.6])).unwrap();
    let grid = dir.join("solvers_tank.grid");
    let h_text = h.to_string();
    let map_args = [
        "--support-radius",
        h_text.as_str(),
        "--fluid-side",
        "inside",
    ];
    preprocess_with(&mesh, "z", s, h, &grid, &map_args);
    // At least two frames after the first, whatever the duration (the smoke test's is short).
    let fps = (2.0 / duration).max(25.0);
    for kind in ["wcsph", "dfsph"] {
        let text = format!(
            "[simulation]\nduration = {duration}\nfps = {fps}\nparticle_spacing = {s}\n\n\
             [domain]\nmin = [-0.1, -0.1, -0.1]\nmax = [3.3, 1.06, 1.7]\n\n\
             [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.96, 0.96, 0.96]\n\n\
             [solver]\nkind = \"{kind}\"\n\n\
             [model]\nmesh = \"{}\"\nup_axis = \"z\"\nfluid_side = \"inside\"\n\n\
             [collision]\nmethod = \"volume-map\"\n",
            mesh.display()
        );
        let scene = dir.join(format!("solvers_{kind}.toml"));
        std::fs::write(&scene, text).unwrap();
        let (t, sm) = simulate(&scene, &grid, &dir.join(format!("solvers_{kind}")));
        let line = t.stderr.lines().rfind(|l| l.starts_with("simulate:"));
        // "DFSPH a + b iterations per step": the words before "iterations per step".
        let iterations = line
            .and_then(|l| l.find("DFSPH ").map(|i| &l[i + 6..]))
            .and_then(|rest| rest.split(" iterations").next())
            .unwrap_or("-");
        println!(
            "| {kind} | {} | {} | {iterations} | {:.2} | {:.2} |",
            sm.particles, sm.steps, t.wall, t.user
        );
    }
}

/// A dam break of about `target` particles: the cuboid scene's column at a spacing that gives
/// that count, `steps` steps long (adaptive, dt ≈ 0.4 h / c at rest).
fn throughput(dir: &Path, target: f64, steps: u32) {
    let run = table1::DamBreakRun::new(target, steps);
    let (s, h) = (run.spacing, run.support_radius);
    let cuboid = &table1::TABLE1[0];
    let scene = scene_variant(
        dir,
        cuboid.scene,
        cuboid.mesh,
        &run.edits(),
        &format!("throughput_{target}.toml"),
    );
    let grid = dir.join(format!("throughput_{target}.grid"));
    preprocess(&repo().join(cuboid.mesh), cuboid.up_axis, h / 2.0, h, &grid);
    let (t, sm) = simulate(&scene, &grid, &dir.join(format!("throughput_{target}")));
    let particle_steps = sm.particles as f64 * sm.steps as f64;
    println!(
        "| {} | {:.4} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.1} |",
        sm.particles,
        s,
        sm.steps,
        t.wall,
        t.user,
        particle_steps / t.wall / 1e6,
        particle_steps / t.user.max(1e-9) / 1e6,
        sm.neighbours
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = if !args.iter().any(|a| a == "--bench") {
        Mode::Smoke
    } else if args.iter().any(|a| a == "--quick") {
        Mode::Quick
    } else {
        Mode::Full
    };
    let million = mode == Mode::Full && !args.iter().any(|a| a == "--no-million");
    let dir = tempfile::tempdir().unwrap();
    println!(
        "benches/simulate.rs: {} threads available (RAYON_NUM_THREADS={})",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "unset".into())
    );
    table1(dir.path(), mode);
    walls(dir.path(), mode);
    println!(
        "\nSolvers: a 32 × 32 × 32 block released in a tank (SPlisHSPlasH's DamBreakModel; the issue's aim: DFSPH's 1 s in at most 8 s on 2 cores)"
    );
    println!("| solver | particles | steps | iterations per step (constant-density + divergence-free) | wall s | user CPU s |");
    println!("|---|---|---|---|---|---|");
    solvers(
        dir.path(),
        match mode {
            Mode::Full => 1.0,
            Mode::Quick => 0.2,
            Mode::Smoke => 0.004,
        },
    );
    if mode == Mode::Quick {
        return;
    }
    println!("\nDam-break throughput (cuboid column, distance method, from rest; includes setup and two frames)");
    println!("| particles | spacing m | steps | wall s | user CPU s | M particle-steps / wall s | M particle-steps / CPU s | neighbours |");
    println!("|---|---|---|---|---|---|---|---|");
    if mode == Mode::Smoke {
        throughput(dir.path(), 1e4, 5);
        println!("(smoke test: run `cargo bench --bench simulate` for the figures)");
        return;
    }
    throughput(dir.path(), 1e4, 200);
    throughput(dir.path(), 1e5, 40);
    if million {
        throughput(dir.path(), 1e6, 10);
    } else {
        println!("| 1 000 000 | not run (--no-million) | | | | | | |");
    }
}

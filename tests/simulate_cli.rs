//! `simulate` as a user runs it: refused inputs (exit 2, one `error:` line, no output left),
//! `--resume` after a SIGKILL, thread-count independence, and the blow-up stop.
//!
//! Scenes: `tests/data/scenes/validation/` (small tanks, a few hundred particles: each run takes
//! about a second).

mod common;

use common::{data, run_command, Run, Sandbox};
use floodsph::frames::{list_frames, read_frame};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");
const PREPROCESS: &str = env!("CARGO_BIN_EXE_preprocess");

fn validation(name: &str) -> PathBuf {
    data("scenes/validation").join(name)
}

/// Copies validation scene `name` into the sandbox (its mesh beside it), edited by `edit`.
fn scene_copy(sb: &Sandbox, name: &str, mesh: &str, edit: impl Fn(String) -> String) -> PathBuf {
    std::fs::copy(validation(mesh), sb.path(mesh)).unwrap();
    let text = std::fs::read_to_string(validation(name)).unwrap();
    sb.write(name, edit(text))
}

/// The nearest-face grid of a Z-up tank fixture, cell 1 cm.
fn grid(sb: &Sandbox, mesh: &Path, name: &str, band: f64) -> PathBuf {
    let out = sb.path(name);
    sb.run(
        PREPROCESS,
        &[
            mesh.to_str().unwrap(),
            "-q",
            "--up-axis",
            "z",
            "--cell-size",
            "0.01",
            "--band",
            &band.to_string(),
            "-o",
            out.to_str().unwrap(),
        ],
        None,
    )
    .ok();
    out
}

fn simulate(sb: &Sandbox, scene: &Path, out: &str, grid: &Path, extra: &[&str]) -> Run {
    let mut args = vec![
        scene.to_str().unwrap(),
        "-q",
        "-o",
        out,
        "--grid",
        grid.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    sb.run(SIMULATE, &args, None)
}

/// Exit 2, exactly one `error:` line holding every needle, no panic, and no `out` directory.
fn refused(sb: &Sandbox, run: &Run, needles: &[&str]) -> String {
    let line = run.bad_input(needles);
    let stderr = run.stderr();
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !sb.path("out").exists(),
        "partial output left: {:?}",
        sb.files()
    );
    line
}

fn frame_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("frame_"))
        .collect();
    names.sort();
    names
}

/// Every frame file of `a` equals, byte for byte, the one of the same name in `b`.
fn assert_same_frames(a: &Path, b: &Path) {
    let names = frame_files(a);
    assert!(!names.is_empty());
    assert_eq!(names, frame_files(b), "different frame sets");
    for name in &names {
        assert!(
            common::same_bytes(&a.join(name), &b.join(name)),
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// `needle` occurs exactly once in `line` (a file named once, not by each layer of context).
fn once(line: &str, needle: &str) {
    assert_eq!(
        line.matches(needle).count(),
        1,
        "`{needle}` not once in `{line}`"
    );
}

#[test]
fn missing_scene_is_refused() {
    let sb = Sandbox::new();
    let run = sb.run(SIMULATE, &["nope.toml", "-o", "out"], None);
    let line = refused(&sb, &run, &["nope.toml", "No such file"]);
    once(&line, "nope.toml");
}

#[test]
fn misspelt_scene_key_is_refused_with_its_line() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t + "\n[physics]\nviscosty = 0.1\n"
    });
    let g = grid(&sb, &sb.path("small_tank.obj"), "tank.grid", 0.04);
    let run = simulate(&sb, &scene, "out", &g, &[]);
    let line = refused(
        &sb,
        &run,
        &["small_dam.toml", "physics.viscosty", "viscosity"],
    );
    once(&line, "small_dam.toml");
}

#[test]
fn missing_mesh_is_refused() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace("mesh = \"small_tank.obj\"", "mesh = \"missing.obj\"")
    });
    let run = sb.run(
        SIMULATE,
        &[scene.to_str().unwrap(), "-o", "out", "-q"],
        None,
    );
    refused(&sb, &run, &["model.mesh", "missing.obj"]);
}

#[test]
fn grid_of_another_mesh_is_refused_with_the_rebuild_command() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| t);
    // The same tank 10 cm longer: a grid of a mesh that is not the scene's.
    let other = std::fs::read_to_string(validation("small_tank.obj"))
        .unwrap()
        .replace("v 0.4 ", "v 0.5 ");
    let other_mesh = sb.write("other.obj", other);
    let g = grid(&sb, &other_mesh, "other.grid", 0.04);
    let run = simulate(&sb, &scene, "out", &g, &[]);
    let line = refused(
        &sb,
        &run,
        &["other.grid", "another mesh", "preprocess", "small_tank.obj"],
    );
    assert!(line.contains("--up-axis z"), "{line}");
}

#[test]
fn grid_band_below_collision_distance_is_refused() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| t);
    // d = h = 2 × 0.02 m = 0.04 m; a band of 0.02 m leaves half the band unanswered.
    let g = grid(&sb, &sb.path("small_tank.obj"), "thin.grid", 0.02);
    // The hint is one command, whole between its back-quotes.
    let line = refused_then_rebuilt(
        &sb,
        &scene,
        &g,
        &["thin.grid", "band", "collision.distance", "--band 0.04`"],
    );
    once(&line, "small_dam.toml");
}

/// `simulate` refuses `grid` for `scene` (as [`refused`]); the one command its hint quotes,
/// pasted as it is, builds a grid that `simulate` then accepts. The refusal's line.
fn refused_then_rebuilt(sb: &Sandbox, scene: &Path, grid: &Path, needles: &[&str]) -> String {
    let line = refused(sb, &simulate(sb, scene, "out", grid, &[]), needles);
    rebuild_as_told(sb, &line);
    simulate(sb, scene, "out", grid, &[]).ok();
    line
}

/// Runs the one `preprocess ...` command quoted in `line` (the sandbox's paths hold no spaces).
fn rebuild_as_told(sb: &Sandbox, line: &str) {
    assert_eq!(
        line.matches('`').count(),
        2,
        "not one quoted command: {line}"
    );
    let command = line.split('`').nth(1).unwrap();
    let words: Vec<&str> = command.split_whitespace().collect();
    assert_eq!(words[0], "preprocess", "{line}");
    let mut args = words[1..].to_vec();
    args.push("-q");
    sb.run(PREPROCESS, &args, None).ok();
}

#[test]
fn missing_or_broken_grid_is_refused_with_the_command_that_builds_it() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| t);
    let missing = sb.path("missing.grid");
    let needles = [
        "missing.grid",
        "does not exist",
        "build it with `preprocess",
    ];
    refused_then_rebuilt(&sb, &scene, &missing, &needles);

    std::fs::remove_dir_all(sb.path("out")).unwrap();
    let broken = sb.write("broken.grid", "not a grid");
    let needles = ["broken.grid", "not a floodsph grid file", "small_tank.obj"];
    refused_then_rebuilt(&sb, &scene, &broken, &needles);
}

#[test]
fn grid_without_volume_map_is_refused_with_one_command() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace("method = \"distance\"", "method = \"volume-map\"")
    });
    let g = grid(&sb, &sb.path("small_tank.obj"), "plain.grid", 0.04);
    let needles = [
        "plain.grid",
        "no volume map",
        "--support-radius 0.04 --fluid-side inside`",
    ];
    refused_then_rebuilt(&sb, &scene, &g, &needles);
}

/// 0.1 × 0.1 × 0.2 m of water at a spacing of 0.1 mm: 2 × 10⁹ particles, inside the 32-bit
/// id limit, about 821 GiB. Refused from the count before any particle, mesh or grid is
/// loaded (an allocation of 48 GB for the positions alone used to abort with exit 134).
#[test]
fn a_scene_too_large_for_memory_is_refused_before_allocating() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace("particle_spacing = 0.02", "particle_spacing = 0.0001")
    });
    let g = tank_grid(&sb);
    let started = Instant::now();
    let line = refused(
        &sb,
        &simulate(&sb, &scene, "out", &g, &[]),
        &[
            "2000000000 particles",
            "would need about 709.7 GiB",
            "over --max-memory",
            "particle_spacing",
        ],
    );
    once(&line, "small_dam.toml");
    assert!(started.elapsed() < Duration::from_secs(10), "{line}");

    // A normal scene (250 particles, about 160 kB) under a limit set below it.
    let scene = validation("small_dam.toml");
    refused(
        &sb,
        &simulate(&sb, &scene, "out", &g, &["--max-memory", "10KiB"]),
        &["250 particles", "over --max-memory 10.0 KiB"],
    );
    refused(
        &sb,
        &simulate(&sb, &scene, "out", &g, &["--max-memory", "lots"]),
        &["--max-memory", "`lots` is not a byte size"],
    );
    simulate(&sb, &scene, "out", &g, &["--max-memory", "1MiB"]).ok();
}

#[test]
fn fluid_inside_the_model_is_refused_with_the_count() {
    let sb = Sandbox::new();
    // The block reaches x = 0.44 m, the tank ends at 0.4 m: lattice columns at x = 0.41 and
    // 0.43 m lie outside the tank, 2 × 5 (y) × 10 (z) = 100 of 22 × 5 × 10 = 1100 particles.
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace("max = [0.1, 0.1, 0.2]", "max = [0.44, 0.1, 0.2]")
    });
    let g = grid(&sb, &sb.path("small_tank.obj"), "tank.grid", 0.04);
    let run = simulate(&sb, &scene, "out", &g, &[]);
    refused(&sb, &run, &["100 of 1100 particles", "inside the model"]);
}

/// Kills a run (SIGKILL) once frame 5 exists, then resumes it: the frames equal an
/// uninterrupted run's, and every frame written before the kill was readable.
fn resume_after_kill(sb: &Sandbox, scene: &Path, g: &Path) {
    let scene = scene.to_path_buf();
    simulate(sb, &scene, "reference", g, &[]).ok();

    let mut command = sb.bin(SIMULATE);
    command
        .args([scene.to_str().unwrap(), "-q", "-o", "killed", "--grid"])
        .arg(g)
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    let mut child = command.spawn().unwrap();
    let started = Instant::now();
    let killed = sb.path("killed");
    while !killed.join("frame_000005.parquet").exists() {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no frame 5 after 2 min"
        );
        assert!(child.try_wait().unwrap().is_none(), "run ended early");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let frames = list_frames(&killed).unwrap();
    let last = *frames.last().unwrap();
    assert!(
        last < 50,
        "the run finished before the kill ({last}): nothing was resumed"
    );
    for frame in &frames {
        let path = floodsph::frames::frame_path(&killed, *frame);
        let read = read_frame(&path, Some(*frame))
            .unwrap_or_else(|e| panic!("frame {frame} unreadable after the kill: {e}"));
        assert_eq!(read.len(), 250);
    }

    simulate(sb, &scene, "killed", g, &["--resume"]).ok();
    assert_same_frames(&sb.path("reference"), &killed);
}

fn tank_grid(sb: &Sandbox) -> PathBuf {
    grid(sb, &validation("small_tank.obj"), "tank.grid", 0.04)
}

/// The scene as written (water's viscosity, artificial viscosity 0.05).
///
/// Fails on main at 70a4189: frames 0-5 are equal, frame 6 (the first after the resume)
/// differs. Cause: the checkpoint holds x and v after the closing half-kick, and
/// `Solver::initialise` recomputes the accelerations from that v, whereas the uninterrupted
/// run's accelerations were computed from the mid-step velocity (before the closing kick);
/// viscosity depends on v, so the first half-kick after a resume differs. With both
/// viscosities 0 the bytes match (the test below). Fix: save the solver's accelerations in the
/// checkpoint's `solver_state` and restore them instead of recomputing (src/solver).
#[test]
fn resume_after_kill_gives_the_same_bytes() {
    let sb = Sandbox::new();
    let g = tank_grid(&sb);
    resume_after_kill(&sb, &validation("small_dam.toml"), &g);
}

/// The same with the volume-map walls and the continuity equation: the checkpoint's densities
/// are the integrated state, and the resumed run gives the same bytes.
#[test]
fn resume_after_kill_gives_the_same_bytes_with_volume_map_walls() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace("method = \"distance\"", "method = \"volume-map\"")
            + "\n[[gauge]]\nname = \"p\"\nkind = \"pressure\"\nposition = [0.4, 0.05, 0.02]\n\
               \n[[gauge]]\nname = \"level\"\nkind = \"level\"\nposition = [0.2, 0.05]\n"
    });
    common::tank_grid_with_volume_map(&sb, "small_tank.obj", 0.04, "mapped.grid");
    let g = sb.path("mapped.grid");
    resume_after_kill(&sb, &scene, &g);
    // The gauges' and loads' histories continue through the checkpoint: the same bytes too.
    for name in ["_gauges.parquet", "_loads.parquet"] {
        let (a, b) = (
            sb.path("reference").join(name),
            sb.path("killed").join(name),
        );
        assert!(a.exists(), "{name} not written");
        assert!(common::same_bytes(&a, &b), "{name} differs after --resume");
    }
}

/// The same with DFSPH (`[solver] kind = "dfsph"`) and the volume-map walls: the checkpoint
/// holds the solves' warm starts, and the resumed run gives the same frames and loads.
#[test]
fn resume_after_kill_gives_the_same_bytes_with_dfsph() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace("method = \"distance\"", "method = \"volume-map\"")
            .replace("[model]", "[solver]\nkind = \"dfsph\"\n\n[model]")
    });
    common::tank_grid_with_volume_map(&sb, "small_tank.obj", 0.04, "mapped.grid");
    let g = sb.path("mapped.grid");
    resume_after_kill(&sb, &scene, &g);
    let (a, b) = (
        sb.path("reference").join("_loads.parquet"),
        sb.path("killed").join("_loads.parquet"),
    );
    assert!(
        common::same_bytes(&a, &b),
        "_loads.parquet differs after --resume"
    );
}

/// The same with an inviscid fluid, where the recomputed accelerations are exact: the kill,
/// the readable frames and the resumption are checked.
#[test]
fn resume_after_kill_gives_the_same_bytes_inviscid() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace(
            "[model]",
            "[physics]\nviscosity = 0.0\nartificial_viscosity = 0.0\n\n[model]",
        )
    });
    let g = tank_grid(&sb);
    resume_after_kill(&sb, &scene, &g);
}

fn run_with_threads(sb: &Sandbox, scene: &Path, grid: &Path, out: &str, threads: &str) {
    let mut command = sb.bin(SIMULATE);
    command
        .args([scene.to_str().unwrap(), "-q", "-o", out, "--grid"])
        .arg(grid)
        .env("RAYON_NUM_THREADS", threads);
    run_command(command, None).ok();
}

#[test]
fn frames_do_not_depend_on_the_thread_count() {
    let sb = Sandbox::new();
    // Distance method on the 1 600-particle flume (enough work for rayon to split).
    let scene = validation("dam_break_2d.toml");
    let g = grid(&sb, &validation("flume.obj"), "flume.grid", 0.02);
    run_with_threads(&sb, &scene, &g, "one", "1");
    run_with_threads(&sb, &scene, &g, "two", "2");
    assert_same_frames(&sb.path("one"), &sb.path("two"));

    // Intersection method on the small tank.
    let scene = scene_copy(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace("method = \"distance\"", "method = \"intersection\"")
    });
    let g = grid(&sb, &sb.path("small_tank.obj"), "tank.grid", 0.04);
    run_with_threads(&sb, &scene, &g, "one_x", "1");
    run_with_threads(&sb, &scene, &g, "two_x", "2");
    assert_same_frames(&sb.path("one_x"), &sb.path("two_x"));
}

fn max_speed(dir: &Path) -> f64 {
    let mut max = 0.0f64;
    for frame in list_frames(dir).unwrap() {
        let data = read_frame(floodsph::frames::frame_path(dir, frame), Some(frame)).unwrap();
        for v in data.velocity.unwrap() {
            let s = (v[0] as f64).hypot(v[1] as f64).hypot(v[2] as f64);
            max = max.max(s);
        }
    }
    max
}

#[test]
fn blow_up_stops_with_frame_and_time_and_keeps_earlier_frames() {
    let sb = Sandbox::new();
    let scene = scene_copy(&sb, "blow_up.toml", "small_tank.obj", |t| t);
    let g = grid(&sb, &sb.path("small_tank.obj"), "tank.grid", 0.04);
    let run = simulate(&sb, &scene, "out", &g, &[]);
    let stderr = run.stderr();
    assert_eq!(run.code(), 1, "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    let line = errors[0];
    assert!(line.contains("blow-up"), "{line}");
    // A fixed-step run is pointed at adaptive stepping (an adaptive one at its limits: see the
    // unit test of `blow_up_hint`).
    assert!(
        line.ends_with("(try [time_stepping] method = \"adaptive\" or a smaller dt)"),
        "{line}"
    );
    // "blow-up while computing frame N at t = T s".
    let frame: u32 = line
        .split("frame ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no frame number in `{line}`"));
    let time: f64 = line
        .split("t = ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no time in `{line}`"));
    assert!((1..=10).contains(&frame), "{line}");
    // The failing step lies within the frame being computed (frame interval 0.02 s).
    assert!(
        time > (frame - 1) as f64 * 0.02 - 1e-9 && time <= frame as f64 * 0.02 + 1e-9,
        "{line}"
    );
    let kept = list_frames(sb.path("out")).unwrap();
    assert_eq!(kept, (0..frame).collect::<Vec<_>>(), "{line}");
    for f in kept {
        read_frame(floodsph::frames::frame_path(&sb.path("out"), f), Some(f)).unwrap();
    }

    // The same stiff fluid with adaptive stepping runs to the end. A weakly compressible fluid
    // is only valid below Mach 0.1 (here c = √k = 100 m/s, so 10 m/s); the free-fall speed of
    // the 0.2 m column, √(2 g H) = 2 m/s, is the physical scale: bound at Mach 0.1.
    let scene = scene_copy(&sb, "blow_up.toml", "small_tank.obj", |t| {
        t.replace("method = \"fixed\"\ndt = 0.01", "method = \"adaptive\"")
    });
    simulate(&sb, &scene, "adaptive", &g, &[]).ok();
    assert_eq!(list_frames(sb.path("adaptive")).unwrap().len(), 11);
    let vmax = max_speed(&sb.path("adaptive"));
    assert!(vmax < 10.0, "max speed {vmax} m/s exceeds Mach 0.1");
    eprintln!("blow_up.toml adaptive: max speed over the run {vmax:.3} m/s");
}

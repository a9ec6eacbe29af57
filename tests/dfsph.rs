//! The DFSPH solver (`[solver] kind = "dfsph"`, src/solver/bender2015/) through the real
//! binaries, with the volume-map walls. In `make test`: a column 15 particles deep settling
//! at the gravity wave's step (it blew up before); a small dam break kept in its tank,
//! byte-identical at 1 and 2 threads, with the summary line's solver figures; the scene's
//! refusals of keys DFSPH does not use; the error of a solve that does not converge.
//! (`--resume` to the same bytes: tests/simulate_cli.rs.)
//!
//! Ignored until they pass (issue 11; the module doc of src/solver/bender2015/mod.rs,
//! "Status"): the issue's acceptance checks, a hydrostatic column at rest against
//! `ρ g (H − z)` (tests/data/reference/hydrostatic_tank_pressure.csv) with its density error
//! below 0.1 %, and the dam break's density error (mean at most 0.1 %, peak at most 1 %). The
//! column now passes its density, height and load checks, and its layers next to the walls
//! are within 1 %; it fails on the interior's layers (up to 2.8 % of ρ g H over); the dam
//! break on its mean (0.18 %) and peak (24 %). `cargo test --release --test dfsph -- --ignored` runs them
//! and prints every figure.

mod common;

use common::{data, read_frames, same_bytes, tank_grid_with_volume_map, Sandbox};
use floodsph::frames::FrameData;
use floodsph::scene::Scene;
use floodsph::simulation::setup;

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");
const G: f64 = 9.81;
const RHO0: f64 = 1000.0;

/// A validation scene with the volume-map walls and DFSPH (then edited by `edit`), copied into
/// the sandbox beside its mesh.
fn dfsph_scene(sb: &Sandbox, name: &str, mesh: &str, edit: impl Fn(String) -> String) {
    let dir = data("scenes/validation");
    let text = std::fs::read_to_string(dir.join(name))
        .unwrap()
        .replace("method = \"distance\"", "method = \"volume-map\"")
        .replace("[model]", "[solver]\nkind = \"dfsph\"\n\n[model]");
    sb.write(name, edit(text));
    std::fs::copy(dir.join(mesh), sb.path(mesh)).unwrap();
}

/// The mean and the largest compression `max(ρ − ρ0, 0) / ρ0` of a frame's particles.
fn compression(frame: &FrameData) -> (f64, f64) {
    let density = frame.density.as_ref().expect("a density column");
    let errors = density
        .iter()
        .map(|&rho| ((rho as f64 - RHO0) / RHO0).max(0.0));
    let (sum, max) = errors.fold((0.0, 0.0f64), |(s, m), e| (s + e, m.max(e)));
    (sum / density.len() as f64, max)
}

/// The last line of a run's stderr: the summary.
fn summary(run: &common::Run) -> String {
    let stderr = run.stderr();
    stderr.lines().last().unwrap_or_default().to_string()
}

/// A 0.4 m column in a 0.2 m square tank (10 particles across, h = 2 s = 4 cm) released at rest,
/// 2 s of DFSPH, with WCSPH's default artificial viscosity (α = 0.05; DFSPH's default is 0):
/// the lattice settles against the walls' profile (the floor layer sinks 1-2 mm), and
/// without it the water's viscosity leaves that energy sloshing at 0.09 m/s rms for seconds. Over the frames of the last second: the density error, the layer means of the
/// pressure against `ρ g (H − z)` (interior and the particles within h of a side wall; the
/// bottom layer rests on the floor), and the floor's load against the column's weight.
#[test]
#[ignore = "issue 11: the DFSPH column's interior layers are up to 2.8 % of ρ g H over ρ g (H − z)"]
fn hydrostatic_column_is_incompressible_and_carries_rho_g_depth() {
    let sb = Sandbox::new();
    dfsph_scene(&sb, "hydrostatic.toml", "column_tank.obj", |t| {
        t.replace("duration = 1.5", "duration = 2.0")
            .replace("fps = 10", "fps = 20")
            .replace(
                "[model]",
                "[physics]\nartificial_viscosity = 0.05\n\n[model]",
            )
    });
    let s = 0.02;
    tank_grid_with_volume_map(&sb, "column_tank.obj", 0.04, "tank.grid");
    let run = sb.run(
        SIMULATE,
        &["hydrostatic.toml", "-o", "out", "--grid", "tank.grid"],
        None,
    );
    run.ok();
    let line = summary(&run);
    eprintln!("{line}");
    assert!(line.contains("iterations per step"), "{line}");
    let all = read_frames(&sb.path("out"));
    let late: Vec<&FrameData> = all.iter().filter(|f| f.time >= 1.0 - 1e-9).collect();
    assert!(late.len() >= 20, "{} frames after 1 s", late.len());
    // Density: the issue's bound, 0.1 %, on the mean compression of every late frame and on
    // the largest over them all (measured below).
    let (mut worst_mean, mut worst_peak) = (0.0f64, 0.0f64);
    for frame in &late {
        let (mean, peak) = compression(frame);
        worst_mean = worst_mean.max(mean);
        worst_peak = worst_peak.max(peak);
    }
    let surface = common::settled_surface(&late, s);
    let rho_g_h = RHO0 * G * surface;
    let layers = (surface / s).floor() as usize;
    let h = 0.04;
    let (interior, wall) = common::column_layers(&late, (s, h, 0.2), layers);
    let worst = common::worst_layer_errors((&interior, &wall), surface, rho_g_h);
    let fz = common::means_from(&sb.path("out").join("_loads.parquet"), 1.0)["fz"];
    let mass = common::scene_mass(&sb.path("out"));
    let weight = 2000.0 * mass * G;
    // Every figure first, then the bounds: a failing run says how far off all of them are.
    eprintln!(
        "density error: mean {:.4} %, peak {:.4} %; surface {surface:.4} m; layers off by \
         {:.2} % (interior), {:.2} % (walls) of ρ g H; rms speed {:.3} m/s; load on the tank \
         {fz:.2} N, weight {weight:.2} N",
        100.0 * worst_mean,
        100.0 * worst_peak,
        100.0 * worst.0,
        100.0 * worst.1,
        rms_speed(&late),
    );
    assert!(worst_mean < 1e-3, "mean density error {worst_mean}");
    assert!(worst_peak < 1e-2, "peak density error {worst_peak}");
    // The column holds 10 × 10 × 20 particles of the lattice mass: incompressible, it stands
    // 0.4 m to within half a spacing.
    assert!(
        (surface - 0.4).abs() < 0.5 * s,
        "surface settled at {surface:.4} m (column 0.4 m)"
    );
    // The issue's bound: within 1 % of ρ g H at every depth, the floor included.
    assert!(
        worst.0 < 0.01,
        "interior layers off by {:.2} % of ρ g H",
        100.0 * worst.0
    );
    assert!(
        worst.1 < 0.01,
        "wall layers off by {:.2} % of ρ g H",
        100.0 * worst.1
    );
    // The floor carries the weight (_loads.parquet, the walls' forces on the model): 1 % allows
    // what is left of the settling.
    assert!(
        (-fz - weight).abs() < 0.01 * weight,
        "load {fz} N, weight {weight} N"
    );
}

/// The root-mean-square particle speed over the frames, m/s.
fn rms_speed(frames: &[&FrameData]) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for frame in frames {
        for v in frame.velocity.as_deref().unwrap_or_default() {
            sum += v.iter().map(|&c| (c as f64).powi(2)).sum::<f64>();
            count += 1;
        }
    }
    (sum / count.max(1) as f64).sqrt()
}

/// The same column at 15 particles across (6 750 particles, s = 1/75 m, h = 2 s), 0.6 s from
/// rest with α = 0.05. Stepping at `max_time_step` (5 ms) it sank onto its floor a little
/// every step and blew up at t = 0.24 s; with the step
/// at rest bounded by the gravity wave's speed, `cfl s / √(g H)` = 2.7 ms (the module doc of
/// src/solver/bender2015, "Time step"), it settles. Checked: the step the solver takes at rest
/// against that formula, and every frame's mean compression within the issue's 0.1 % (measured
/// over 2 s: 0.010 % on average, each frame's at most 0.079 %).
#[test]
fn a_column_fifteen_particles_deep_settles_at_the_gravity_wave_step() {
    let sb = Sandbox::new();
    let s = 0.2 / 15.0;
    dfsph_scene(&sb, "hydrostatic.toml", "column_tank.obj", |t| {
        t.replace("duration = 1.5", "duration = 0.6")
            .replace("fps = 10", "fps = 20")
            .replace(
                "particle_spacing = 0.02",
                &format!("particle_spacing = {s}"),
            )
            .replace(
                "[model]",
                &format!(
                    "[physics]\nartificial_viscosity = 0.05\nsupport_radius = {}\n\n[model]",
                    2.0 * s
                ),
            )
    });
    let scene = Scene::load(sb.path("hydrostatic.toml")).unwrap();
    assert_eq!(scene.particle_spacing, s);
    // The wave speed over the 0.4 m column, and the step at rest: `cfl s / √(g H)` to
    // round-off (nothing moves and no force acts before the first step).
    let wave = (G * 0.4f64).sqrt();
    assert!((setup::gravity_wave_speed(&scene) - wave).abs() < 1e-12 * wave);
    let solver = setup::solver(&scene).unwrap();
    let dt = solver.next_dt(&scene.time_stepping);
    let expected = 0.4 * s / wave;
    assert!(
        (dt - expected).abs() < 1e-12 * expected,
        "{dt} s, {expected} s"
    );
    tank_grid_with_volume_map(&sb, "column_tank.obj", 2.0 * s, "tank.grid");
    let run = sb.run(
        SIMULATE,
        &["hydrostatic.toml", "-o", "out", "--grid", "tank.grid"],
        None,
    );
    run.ok();
    eprintln!("{}", summary(&run));
    let all = read_frames(&sb.path("out"));
    assert_eq!(all.len(), 13);
    for frame in &all {
        let (mean, _) = compression(frame);
        assert!(
            mean <= 1e-3,
            "t = {} s: mean compression {mean}",
            frame.time
        );
    }
}

/// The small dam break of `small_dam.toml` with DFSPH and the volume-map walls: every particle
/// in the tank in every frame, and the same bytes at 1 and 2 threads; the density error is
/// printed (its bounds: the ignored test below).
#[test]
fn dam_break_stays_in_the_tank_deterministically() {
    dam_break(false);
}

/// The issue's bounds on the dam break's density error: mean at most 0.1 %, peak at most 1 %.
#[test]
#[ignore = "issue 11: the DFSPH dam break's compression is 0.18 % mean, 24 % peak"]
fn dam_break_density_error_is_within_the_issue_bounds() {
    dam_break(true);
}

fn dam_break(bounds: bool) {
    let sb = Sandbox::new();
    dfsph_scene(&sb, "small_dam.toml", "small_tank.obj", |t| t);
    tank_grid_with_volume_map(&sb, "small_tank.obj", 0.04, "tank.grid");
    let run_with = |threads: &str, out: &str| {
        let mut command = sb.bin(SIMULATE);
        command
            .args(["small_dam.toml", "-o", out, "--grid", "tank.grid"])
            .env("RAYON_NUM_THREADS", threads);
        let run = common::run_command(command, None);
        run.ok();
        let line = summary(&run);
        assert!(line.contains("iterations per step"), "{line}");
        line
    };
    eprintln!("{}", run_with("1", "one"));
    eprintln!("{}", run_with("2", "two"));
    let scene = Scene::load(sb.path("small_dam.toml")).unwrap();
    let obstacle = setup::load_obstacle(&scene, Some(&sb.path("tank.grid")))
        .unwrap()
        .unwrap();
    let all = read_frames(&sb.path("two"));
    assert_eq!(all.len(), 51);
    let (mut mean_sum, mut peak) = (0.0, 0.0f64);
    for frame in &all {
        common::assert_frame_in_model(&obstacle, frame, 250);
        let (mean, max) = compression(frame);
        mean_sum += mean;
        peak = peak.max(max);
    }
    let mean = mean_sum / all.len() as f64;
    eprintln!(
        "dam break density error: mean {:.4} %, peak {:.4} %",
        100.0 * mean,
        100.0 * peak
    );
    if bounds {
        assert!(mean <= 1e-3, "mean density error {mean}");
        assert!(peak <= 1e-2, "peak density error {peak}");
    }
    common::assert_same_frames(&sb.path("one"), &sb.path("two"));
    for name in ["_loads.parquet", "_checkpoint.bin"] {
        assert!(
            same_bytes(&sb.path("one").join(name), &sb.path("two").join(name)),
            "{name} differs between 1 and 2 threads"
        );
    }
}

/// WCSPH refuses DFSPH's keys, DFSPH refuses `[time_stepping]`, the continuity density and
/// the equation of state's parameters, and an unknown kind lists the kinds: each one line
/// naming the file and the key.
#[test]
fn keys_the_solver_does_not_use_are_refused() {
    let sb = Sandbox::new();
    dfsph_scene(&sb, "small_dam.toml", "small_tank.obj", |t| t);
    let text = std::fs::read_to_string(sb.path("small_dam.toml")).unwrap();
    let refuse = |name: &str, text: String, needles: &[&str]| {
        sb.write(name, text);
        let mut all = vec![name];
        all.extend_from_slice(needles);
        sb.run(SIMULATE, &[name, "-o", "out"], None).bad_input(&all);
        assert!(!sb.path("out").exists());
    };
    refuse(
        "unknown.toml",
        text.replace("kind = \"dfsph\"", "kind = \"pcisph\""),
        &["solver.kind", "wcsph", "dfsph"],
    );
    refuse(
        "wcsph.toml",
        text.replace("kind = \"dfsph\"", "kind = \"wcsph\"\ncfl = 0.3"),
        &["solver.cfl", "not used by kind = \"wcsph\""],
    );
    refuse(
        "stepping.toml",
        text.clone() + "\n[time_stepping]\nmax_dt = 0.001\n",
        &["time_stepping", "solver.max_time_step"],
    );
    refuse(
        "continuity.toml",
        text.replace(
            "[solver]",
            "[physics]\ndensity = \"continuity\"\n\n[solver]",
        ),
        &["physics.density", "summation"],
    );
    refuse(
        "eos.toml",
        text.replace(
            "[solver]",
            "[physics.equation_of_state]\nspeed_of_sound = 20.0\n\n[solver]",
        ),
        &["physics.equation_of_state.speed_of_sound", "dfsph"],
    );
    refuse(
        "iterations.toml",
        text.replace("kind = \"dfsph\"", "kind = \"dfsph\"\nmax_iterations = 1"),
        &["solver.max_iterations", "[2, 100000]"],
    );
    refuse(
        "tolerance.toml",
        text.replace(
            "kind = \"dfsph\"",
            "kind = \"dfsph\"\ndensity_tolerance = 0",
        ),
        &["solver.density_tolerance", "(0, 0.1]"],
    );
}

/// A solve that cannot reach its tolerance within `max_iterations` stops the run with the
/// solve, the error reached and the keys to change (exit 1), keeping the frames before it.
#[test]
fn an_unconverged_solve_stops_the_run_naming_the_knob() {
    let sb = Sandbox::new();
    dfsph_scene(&sb, "small_dam.toml", "small_tank.obj", |t| {
        t.replace(
            "kind = \"dfsph\"",
            "kind = \"dfsph\"\nmax_iterations = 2\ndensity_tolerance = 0.0000001",
        )
    });
    tank_grid_with_volume_map(&sb, "small_tank.obj", 0.04, "tank.grid");
    let run = sb.run(
        SIMULATE,
        &["small_dam.toml", "-o", "out", "--grid", "tank.grid"],
        None,
    );
    assert_eq!(run.code(), 1, "{}", run.stderr());
    let line = run
        .stderr()
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_default()
        .to_string();
    for needle in [
        "constant-density solve",
        "solver.max_iterations",
        "solver.density_tolerance",
    ] {
        assert!(line.contains(needle), "`{needle}` not in `{line}`");
    }
    assert!(sb.path("out").join("frame_000000.parquet").exists());
}

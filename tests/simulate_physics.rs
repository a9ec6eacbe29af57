//! `simulate` against physics: particles conserved and kept out of the model (box tank and a
//! piece of the bundled city, both collision methods), a hydrostatic column
//! (tests/data/reference/hydrostatic_tank_pressure.csv) and a dam-break surge front
//! (Martin & Moyce 1952, Koshizuka & Oka 1996: tests/data/reference/).
//!
//! Runs are small (a few thousand particles at most) and short, so that each takes seconds.
//!
//! The hydrostatic and dam-break checks run with the scene's default wall push-out, the Eq 20
//! spring `c = 2 g / d` (it holds a particle against gravity at the band's edge, no more). A
//! stiffer default, `2 g (1 + H/h) / d`, was measured here to squeeze a 0.4 m column to 9–14 kPa
//! (ρ g H = 3.9 kPa) and to run the dam-break front 70 % faster than Martin & Moyce, which is
//! why the default is what it is; the sweep c = 0, 2g/d, 3000 1/s², 2g(1+H/h)/d gave front
//! slopes dZ/dT = 1.09, 1.31, 1.6, 2.1 against the experiments' 1.05–1.31.

mod common;
#[path = "../benches/common/fit.rs"]
mod fit;

use common::{data, Sandbox};
use fit::least_squares;
use floodsph::collision::FluidSide;
use floodsph::frames::{frame_path, list_frames, read_frame, FrameData};
use floodsph::geometry::Vec3;
use floodsph::scene::Scene;
use floodsph::simulation::setup;
use std::path::{Path, PathBuf};

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");
const PREPROCESS: &str = env!("CARGO_BIN_EXE_preprocess");
const G: f64 = 9.81;

fn validation(name: &str) -> PathBuf {
    data("scenes/validation").join(name)
}

fn preprocess(sb: &Sandbox, mesh: &Path, up: &str, cell: f64, band: f64, name: &str) -> PathBuf {
    preprocess_with(sb, mesh, up, cell, band, name, &[])
}

/// [`preprocess`] with `extra` arguments (a volume map's `--support-radius`, `--fluid-side`).
fn preprocess_with(
    sb: &Sandbox,
    mesh: &Path,
    up: &str,
    cell: f64,
    band: f64,
    name: &str,
    extra: &[&str],
) -> PathBuf {
    let out = sb.path(name);
    let mut args = vec![
        mesh.to_str().unwrap().to_string(),
        "-q".into(),
        "--up-axis".into(),
        up.into(),
        "--cell-size".into(),
        cell.to_string(),
        "--band".into(),
        band.to_string(),
        "-o".into(),
        out.to_str().unwrap().into(),
    ];
    args.extend(extra.iter().map(|a| a.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    sb.run(PREPROCESS, &args, None).ok();
    out
}

/// Runs `scene` into `out` and returns the summary line.
fn simulate(sb: &Sandbox, scene: &Path, grid: &Path, out: &str) -> String {
    let run = sb.run(
        SIMULATE,
        &[
            scene.to_str().unwrap(),
            "-o",
            out,
            "--grid",
            grid.to_str().unwrap(),
        ],
        None,
    );
    run.ok();
    let stderr = run.stderr();
    let summary = stderr
        .lines()
        .rfind(|l| l.starts_with("simulate:"))
        .unwrap_or_default()
        .to_string();
    eprintln!("{}: {summary}", scene.display());
    summary
}

/// Writes `text` (a validation scene, edited) into the sandbox beside a copy of `mesh`.
fn scene_copy(sb: &Sandbox, name: &str, text: String, mesh: Option<&str>) -> PathBuf {
    if let Some(mesh) = mesh {
        std::fs::copy(validation(mesh), sb.path(mesh)).unwrap();
    }
    sb.write(name, text)
}

fn frames(dir: &Path) -> Vec<FrameData> {
    list_frames(dir)
        .unwrap()
        .into_iter()
        .map(|f| read_frame(frame_path(dir, f), Some(f)).unwrap())
        .collect()
}

fn positions(frame: &FrameData) -> Vec<Vec3> {
    frame
        .position
        .iter()
        .map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect()
}

// ------------------------------------------------------------------ conservation, no leak

/// No particle removed, every id present, none behind the model's surface: by the signed
/// distance of the grid where it answers (tolerance: the f32 rounding of a stored position,
/// 4 ulp of its largest coordinate; a projected particle sits ε = 10⁻³ h on the fluid side,
/// above that), and by the driver's own `count_inside` (ray test) everywhere.
fn assert_conserved_and_outside(scene_path: &Path, grid: &Path, out: &Path, expected: usize) {
    let scene = Scene::load(scene_path).unwrap();
    let obstacle = setup::load_obstacle(&scene, Some(grid)).unwrap().unwrap();
    let all = frames(out);
    let last = all.last().unwrap();
    assert_eq!(last.len(), expected, "particles lost: {}", out.display());
    assert_eq!(
        last.id,
        (0..expected as u32).collect::<Vec<_>>(),
        "ids changed"
    );
    for frame in &all {
        let pts = positions(frame);
        let mut behind = 0;
        for p in &pts {
            if let Some(q) = obstacle.grid.query(p) {
                let tolerance = 4.0 * f32::EPSILON as f64 * p.amax().max(1.0);
                if obstacle.side.fluid_distance(q.signed_distance) < -tolerance {
                    behind += 1;
                }
            }
        }
        assert_eq!(
            behind, 0,
            "frame {}: {behind} particles behind the surface",
            frame.frame
        );
        let inside = setup::count_inside(&obstacle, &pts).unwrap();
        assert_eq!(
            inside, 0,
            "frame {}: {inside} particles inside",
            frame.frame
        );
    }
}

/// The bundled cuboid scene (scenes/box/dam_break.toml, 5 625 particles), shortened to 0.3 s:
/// the surge reaches the far wall (1.2 m) at about 0.25 s, so both the floor run and the wall
/// impact are covered.
#[test]
fn box_tank_keeps_every_particle_inside_with_both_methods() {
    let sb = Sandbox::new();
    let mesh = common::repo().join("scenes/box/box.obj");
    let grid = preprocess(&sb, &mesh, "y", 0.02, 0.04, "box.grid");
    let text = std::fs::read_to_string(common::repo().join("scenes/box/dam_break.toml")).unwrap();
    for method in ["distance", "intersection"] {
        let scene = sb.write(
            &format!("box_{method}.toml"),
            text.replace("duration = 2.0", "duration = 0.3")
                .replace("fps = 25", "fps = 10")
                .replace(
                    "mesh = \"box.obj\"",
                    &format!("mesh = \"{}\"", mesh.display()),
                )
                .replace(
                    "method = \"distance\"       # or \"intersection\"",
                    &format!("method = \"{method}\""),
                ),
        );
        let summary = simulate(&sb, &scene, &grid, method);
        assert!(summary.contains(", 0 removed"), "{summary}");
        assert_conserved_and_outside(&scene, &grid, &sb.path(method), 5625);
    }
}

/// A block of water on the bundled city's ground flowing against two buildings
/// (tests/data/scenes/validation/city_block.toml), with each method.
#[test]
fn city_keeps_every_particle_out_of_buildings_and_ground_with_every_method() {
    let sb = Sandbox::new();
    let mesh = common::repo().join("scenes/city/city.obj");
    // Cell 0.65 m, band 1.3 m = h of the scene (s = 0.65 m), with the volume map for that h:
    // one grid for the three methods (the paper's ignore the map).
    let grid = preprocess_with(
        &sb,
        &mesh,
        "y",
        0.65,
        1.3,
        "city.grid",
        &["--support-radius", "1.3", "--fluid-side", "outside"],
    );
    let text = std::fs::read_to_string(validation("city_block.toml"))
        .unwrap()
        .replace(
            "mesh = \"../../../../scenes/city/city.obj\"",
            &format!("mesh = \"{}\"", mesh.display()),
        );
    for method in ["distance", "intersection", "volume-map"] {
        let scene = sb.write(
            &format!("city_{method}.toml"),
            text.replace("method = \"distance\"", &format!("method = \"{method}\"")),
        );
        simulate(&sb, &scene, &grid, method);
        assert_conserved_and_outside(&scene, &grid, &sb.path(method), 486);
        // The water reached the buildings (x >= 50 m), so the walls were exercised.
        let last = frames(&sb.path(method)).pop().unwrap();
        let reach = last.position.iter().map(|p| p[0]).fold(f32::MIN, f32::max);
        assert!(
            reach > 49.0,
            "{method}: the water only reached x = {reach} m"
        );
    }
}

// ------------------------------------------------------------------ hydrostatic column

/// Reference: tests/data/reference/hydrostatic_tank_pressure.csv, `p = ρ g (H − z)`, read here as
/// `p/(ρ g H)` against `z/H` and rescaled to the column.
fn hydrostatic_reference() -> Vec<(f64, f64)> {
    // z/H (H = 1 m), p/(ρ g H)
    common::reference_rows("hydrostatic_tank_pressure.csv")
        .into_iter()
        .map(|f| (f[0], f[2]))
        .collect()
}

fn hydrostatic(push_out: Option<f64>) {
    let sb = Sandbox::new();
    let mut text = std::fs::read_to_string(validation("hydrostatic.toml")).unwrap();
    if let Some(c) = push_out {
        text = text.replace(
            "method = \"distance\"",
            &format!("method = \"distance\"\npush_out = {c}"),
        );
    }
    let scene = scene_copy(&sb, "hydrostatic.toml", text, Some("column_tank.obj"));
    let grid = preprocess(
        &sb,
        &sb.path("column_tank.obj"),
        "z",
        0.01,
        0.04,
        "tank.grid",
    );
    simulate(&sb, &scene, &grid, "out");
    let all = frames(&sb.path("out"));
    let (rho0, s, h) = (1000.0, 0.02, 0.04);
    let mass = rho0 * s * s * s;

    // Kinetic energy decays: the release from a uniform lattice sloshes; viscosity must damp it.
    let energy: Vec<f64> = all
        .iter()
        .map(|f| {
            let v = f.velocity.as_ref().unwrap();
            v.iter()
                .map(|v| 0.5 * mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64)
                .sum()
        })
        .collect();
    let peak = energy.iter().cloned().fold(0.0, f64::max);
    eprintln!("kinetic energy per frame (J): {energy:?}");
    // At rest the energy is 0; the residual is the lattice's re-arrangement noise. A frame of
    // the last half second is settled when its energy is below 5 % of the peak (measured 1-2 %).
    // Now and then a particle pinned on the floor by the distance method (no pressure at the
    // wall) is squeezed and kicks its neighbours for a frame or two, which also throws that
    // frame's pressure fit off by 20 %; which run it happens in is a matter of rounding.
    // Measured on this scene and 15 copies with particle_spacing perturbed by up to 1e-7
    // relative: a late frame unsettled (up to 1.5 J, 5 m/s; the settled column holds 0.01 J) in
    // 4 of 16 runs with a cell's particles in index order, 7 of 16 in id order (the order a
    // distributed run needs; the nominal scene among them, at 1.5 s), never more than 2 of the
    // 6 frames. Required: at least 4 of the 6 frames settled, and the pressure checked on
    // those.

    // Pressure against depth, in the interior: farther than d = h from the side walls (the distance
    // method acts there, and SPH's density is deficient near a wall without boundary particles),
    // more than 2 h above the lowest particle (the floor band) and more than 3 h below the top
    // (the free surface's density deficiency reaches h, plus its ripple). Pooled over the settled
    // frames of the last half second: one frame's fit swings by ±15 % with the column's residual
    // sloshing (measured frame by frame), which the mean over frames averages out.
    let late: Vec<&FrameData> = all
        .iter()
        .zip(&energy)
        .filter(|(f, &e)| f.time >= 1.0 - 1e-9 && e < 0.05 * peak)
        .map(|(f, _)| f)
        .collect();
    let after = all.iter().filter(|f| f.time >= 1.0 - 1e-9).count();
    assert!(
        after >= 6 && late.len() >= after - 2,
        "{} of the {after} frames after 1 s settled: {energy:?}",
        late.len()
    );
    let (mut top, mut bottom) = (0.0, 0.0);
    let mut interior: Vec<(f64, f64)> = Vec::new();
    for frame in &late {
        let pressure = frame.pressure.as_ref().unwrap();
        let zs: Vec<f32> = frame.position.iter().map(|p| p[2]).collect();
        let frame_top = zs.iter().cloned().fold(f32::MIN, f32::max) as f64;
        let frame_bottom = zs.iter().cloned().fold(f32::MAX, f32::min) as f64;
        top += frame_top / late.len() as f64;
        bottom += frame_bottom / late.len() as f64;
        interior.extend(
            frame
                .position
                .iter()
                .zip(pressure)
                .filter(|(p, _)| {
                    let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
                    x > h
                        && x < 0.2 - h
                        && y > h
                        && y < 0.2 - h
                        && z > frame_bottom + 2.0 * h
                        && z < frame_top - 3.0 * h
                })
                .map(|(p, &pr)| (p[2] as f64, pr as f64)),
        );
    }
    // The free surface: half a spacing above the top particle centres (each stands for a cube).
    let surface = top + 0.5 * s;
    assert!(
        interior.len() > 100 * late.len(),
        "{} interior particles in {} frames",
        interior.len(),
        late.len()
    );
    let (slope, _) = least_squares(&interior);
    eprintln!(
        "hydrostatic: surface {surface:.4} m (column 0.4 m), dp/dz = {slope:.0} Pa/m (-ρ g = {:.0}), \
         {} interior samples in {} frames",
        -rho0 * G,
        interior.len(),
        late.len()
    );
    // The gradient: -ρ g within 10 %. A WCSPH fluid at c = 28 m/s is compressed by ρ g H / c² ≈
    // 0.5 % at the floor (Tait), which changes ρ g by less than that; the rest is the lattice
    // noise of the pressure (measured −2.6 % over the frames of 1-1.5 s with c = 2 g / d, the
    // frames one by one between −15 % and +15 %).
    assert!(
        (slope / (-rho0 * G) - 1.0).abs() < 0.10,
        "dp/dz = {slope:.0} Pa/m, expected {:.0} ± 10 %",
        -rho0 * G
    );
    // Layer means against the reference curve scaled to the column's depth H = surface − z:
    // within 2 ρ g s, the head of two particle spacings. The free surface of a particle fluid is
    // only known to about a spacing; measured with the calibrated particle mass, the layers sit a
    // nearly constant 70–310 Pa above ρ g (H − z) (the gradient itself is within 1 %): as if the
    // surface were 1–1.5 spacings above the top particles. Without boundary particles the wall
    // springs of the distance method act on a band 2 s wide on each side of this 10-particle-wide
    // column, which is the likely cause; the offset is reported, not hidden, by the eprintln above.
    let reference = hydrostatic_reference();
    let depth = surface - bottom;
    let mut worst: f64 = 0.0;
    let mut z = bottom + 2.0 * h + 0.5 * s;
    while z < top - 3.0 * h {
        let layer: Vec<f64> = interior
            .iter()
            .filter(|p| (p.0 - z).abs() < 0.5 * s)
            .map(|p| p.1)
            .collect();
        if !layer.is_empty() {
            let mean = layer.iter().sum::<f64>() / layer.len() as f64;
            // Reference p/(ρ g H) at z/H, interpolated in the CSV (linear, as p is).
            let zeta = (z - bottom) / depth;
            let pair = reference
                .windows(2)
                .find(|w| zeta >= w[0].0 && zeta <= w[1].0)
                .unwrap();
            let f = (zeta - pair[0].0) / (pair[1].0 - pair[0].0);
            let expected = rho0 * G * depth * (pair[0].1 + f * (pair[1].1 - pair[0].1));
            eprintln!("  z {z:.3} m: p {mean:7.0} Pa, ρ g (H − z) {expected:7.0} Pa");
            worst = worst.max((mean - expected).abs());
        }
        z += s;
    }
    eprintln!(
        "hydrostatic: worst layer error {worst:.0} Pa (ρ g s = {:.0} Pa)",
        rho0 * G * s
    );
    assert!(
        worst < 2.0 * rho0 * G * s,
        "layer pressure off by {worst:.0} Pa, more than 2 ρ g s"
    );
}

/// With the default push-out spring (`c = 2 g / d = 490 1/s²` here).
#[test]
fn hydrostatic_column_matches_rho_g_depth() {
    hydrostatic(None);
}

// ------------------------------------------------------------------ dam break

/// `(T, Z)` rows of a reference CSV.
fn reference_front(name: &str) -> Vec<(f64, f64)> {
    common::reference_rows(name)
        .into_iter()
        .map(|f| (f[0], f[1]))
        .collect()
}

fn interpolate(curve: &[(f64, f64)], t: f64) -> Option<f64> {
    curve
        .windows(2)
        .find(|w| t >= w[0].0 && t <= w[1].0)
        .map(|w| w[0].1 + (t - w[0].0) / (w[1].0 - w[0].0) * (w[1].1 - w[0].1))
}

fn dam_break(push_out: Option<f64>) {
    let sb = Sandbox::new();
    let mut text = std::fs::read_to_string(validation("dam_break_2d.toml")).unwrap();
    if let Some(c) = push_out {
        text = text.replace(
            "method = \"distance\"",
            &format!("method = \"distance\"\npush_out = {c}"),
        );
    }
    let scene = scene_copy(&sb, "dam_break_2d.toml", text, Some("flume.obj"));
    let grid = preprocess(&sb, &sb.path("flume.obj"), "z", 0.01, 0.02, "flume.grid");
    simulate(&sb, &scene, &grid, "out");
    let (a, s) = (0.1, 0.01);
    let scale = (2.0 * G / a).sqrt();
    // The front: the 99th percentile of x (robust to the few droplets a WCSPH front sheds; 1 % of
    // 1 600 particles is 16, two of the 8 × 2 particles of a front column), plus half a spacing
    // (a particle stands for a cube of side s: at t = 0 this gives Z = 1 exactly).
    let sph: Vec<(f64, f64)> = frames(&sb.path("out"))
        .iter()
        .map(|f| {
            let mut x: Vec<f32> = f.position.iter().map(|p| p[0]).collect();
            x.sort_by(f32::total_cmp);
            let p99 = x[((x.len() - 1) as f64 * 0.99).round() as usize] as f64;
            (f.time * scale, (p99 + 0.5 * s) / a)
        })
        .collect();
    eprintln!(
        "SPH front (T, Z): {}",
        sph.iter()
            .map(|(t, z)| format!("({t:.2}, {z:.2})"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    // The far wall is at Z = 6: compare up to Z = 5 (before the front feels it).
    let usable = |t: f64| interpolate(&sph, t).filter(|z| *z < 5.0);
    let mut slopes = Vec::new();
    for name in [
        "martin_moyce_1952_front_n2_2_a2.25in.csv",
        "martin_moyce_1952_front_n2_2_a1.125in.csv",
        "koshizuka_oka_1996_front_experiment.csv",
    ] {
        // After T ≈ 1 (the gate's lift time slows the measured start, README of the data).
        let pairs: Vec<(f64, f64, f64)> = reference_front(name)
            .into_iter()
            .filter(|(t, _)| *t >= 1.0)
            .filter_map(|(t, z)| usable(t).map(|zs| (t, z, zs)))
            .collect();
        assert!(
            pairs.len() >= 3,
            "{name}: only {} comparable points",
            pairs.len()
        );
        let experiment = least_squares(&pairs.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>()).0;
        let simulated = least_squares(&pairs.iter().map(|p| (p.0, p.2)).collect::<Vec<_>>()).0;
        let worst = pairs
            .iter()
            .map(|p| (p.2 - p.1).abs() / p.1)
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: {} points, T in [{:.2}, {:.2}]: slope dZ/dT experiment {experiment:.3}, \
             SPH {simulated:.3}; worst |ΔZ|/Z {:.1} %",
            pairs.len(),
            pairs[0].0,
            pairs.last().unwrap().0,
            100.0 * worst
        );
        slopes.push((name, experiment, simulated, worst));
    }
    // Front speed: the experiments disagree among themselves (dZ/dT over T >= 1: Martin & Moyce
    // 1.25 and 1.31, Koshizuka & Oka 1.05, a 25 % spread: gate lift, tank, digitisation). The
    // simulation's slope must lie in their envelope widened by 10 % on each side (digitisation
    // and the frictionless quasi-2D flume). Measured at 70a4189: SPH 1.27-1.30, i.e. within 4 %
    // of Martin & Moyce and 22 % above Koshizuka & Oka.
    let low = slopes.iter().map(|s| s.1).fold(f64::MAX, f64::min);
    let high = slopes.iter().map(|s| s.1).fold(f64::MIN, f64::max);
    for (name, experiment, simulated, worst) in slopes {
        assert!(
            simulated > 0.9 * low && simulated < 1.1 * high,
            "{name}: front speed dZ/dT {simulated:.3} outside the experiments' envelope \
             [{low:.3}, {high:.3}] ± 10 % (this experiment {experiment:.3})"
        );
        // Position within 20 % of each experiment over T >= 1: the spread above plus the gate's
        // delay (the measured fronts start late).
        assert!(
            worst < 0.20,
            "{name}: front position off by {:.0} %",
            100.0 * worst
        );
    }
}

/// With the default push-out spring (`c = 2 g / d = 981 1/s²`, d = h = 0.02 m).
#[test]
fn dam_break_front_matches_experiments() {
    dam_break(None);
}

/// The tank fixtures are wound with outward normals (what `fluid_side = "inside"` assumes): just
/// above each floor the grid's signed distance is negative (behind the normals), just below it
/// positive, and the side reads both correctly.
#[test]
fn tank_fixtures_have_outward_normals() {
    let sb = Sandbox::new();
    for (mesh, centre) in [
        ("small_tank.obj", [0.2, 0.05]),
        ("column_tank.obj", [0.1, 0.1]),
        ("flume.obj", [0.3, 0.04]),
    ] {
        let grid = preprocess(
            &sb,
            &validation(mesh),
            "z",
            0.01,
            0.02,
            &format!("{mesh}.grid"),
        );
        let grid = floodsph::distance_grid::DistanceGrid::load(&grid).unwrap();
        let above = grid.query(&Vec3::new(centre[0], centre[1], 0.005)).unwrap();
        let below = grid
            .query(&Vec3::new(centre[0], centre[1], -0.005))
            .unwrap();
        assert!(
            (above.signed_distance + 0.005).abs() < 1e-12,
            "{mesh}: {above:?}"
        );
        assert!(
            (below.signed_distance - 0.005).abs() < 1e-12,
            "{mesh}: {below:?}"
        );
        assert!(FluidSide::Inside.fluid_distance(above.signed_distance) > 0.0);
    }
}

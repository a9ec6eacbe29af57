//! floodsph's surface reconstruction against splashsurf (a Rust peer) on the same particles, in
//! one run on one machine: wall time, mesh size, and the error on a lattice sphere.
//!
//! Run: `make bench-splashsurf` (installs splashsurf into `~/.cache/floodsph-bench/splashsurf`
//! if missing, then runs this with `FLOODSPH_SPLASHSURF` pointing at it). Without
//! `FLOODSPH_SPLASHSURF` this bench prints how to run it and does nothing, so that a plain
//! `cargo bench` does not need splashsurf. `FLOODSPH_BENCH_QUICK=1`: only the 100 k cases.
//! Set `RAYON_NUM_THREADS` to fix the thread count; splashsurf gets the same count (`-n`).
//! `FLOODSPH_BENCH_OUT=DIR` keeps the particle files and both tools' meshes there (floodsph's
//! written after timing) instead of in a temporary directory.
//!
//! What is compared:
//! - Particles: the shapes of `benches/reconstruct.rs` (a block at rest, a dam-break-like block
//!   with a sloped sheet; 100 k and 1 M particles), the 100 k block shifted by a third of a cube
//!   off the grid planes, and a lattice sphere of radius `R = 10 s`.
//!   Positions are rounded to f32 once; both tools get those same values (floodsph in memory,
//!   splashsurf through a binary PLY point file, which is exact for f32).
//! - Resolution: spacing `s = 0.1 m`, particle radius `r = s/2`; cube `0.5 r = s/4` for both
//!   (`--cube-size 0.5`; floodsph `cell_size = s/4`, as `reconstruct --cell-size 0.025`).
//! - Kernel support: floodsph `h = 2 s`; splashsurf's compact support is twice its smoothing
//!   length, given in radii, so `--smoothing-length 2.0` gives `2 · 2 · r = 2 s` as well. The
//!   kernels differ (floodsph poly6, splashsurf cubic spline), as do the iso-levels (floodsph
//!   its flat-face level, 0.498 of the colour field for `h = 2 s`; splashsurf its default
//!   threshold 0.6 of the normalised density): each tool runs with its own defaults there.
//!   Particle volume: splashsurf uses `(2r)³ = s³`, floodsph `m/ρ0 = s³`, the same.
//! - Time: floodsph is timed in process (`reconstruct_surface`, best of the repeats: no file
//!   input or output); splashsurf as a process (best wall time of the repeats: reading the PLY
//!   points, reconstructing, writing the PLY mesh), and from its own timing report the
//!   reconstruction alone (its `surface reconstruction` scope less the scopes that read the
//!   points and write the mesh), which is what the ratio uses. CPU seconds (user + system, from
//!   /proc) of the best repeats are printed too: on a shared machine they move less than wall.
//!
//! It prints figures and asserts nothing about them (only that each tool produced a mesh).

use floodsph::geometry::Vec3;
use floodsph::reconstruct::{reconstruct_surface, ReconstructionParameters};
use floodsph::surface_mesh::SurfaceMesh;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[path = "common/particle_sets.rs"]
mod particle_sets;
use particle_sets::{cpu_seconds, S};

const H: f64 = 2.0 * S;
const CELL: f64 = S / 4.0;
/// splashsurf's arguments for the same set-up (see the module doc).
const PARTICLE_RADIUS: f64 = S / 2.0;
const SMOOTHING_LENGTH_IN_RADII: f64 = 2.0;
const CUBE_SIZE_IN_RADII: f64 = 0.5;
const SURFACE_THRESHOLD: f64 = 0.6;
const SPHERE_RADIUS: f64 = 10.0 * S;
/// Off the lattice, so that the sphere is not symmetric about a lattice node.
const SPHERE_CENTRE: [f64; 3] = [0.013, -0.021, 0.034];

fn round_f32(p: Vec3) -> Vec3 {
    p.map(|c| c as f32 as f64)
}

/// The set as splashsurf reads it back from the f32 PLY point file.
fn rounded(points: Vec<Vec3>) -> Vec<Vec3> {
    points.into_iter().map(round_f32).collect()
}

fn sphere() -> Vec<Vec3> {
    let centre = Vec3::from(SPHERE_CENTRE);
    let n = (SPHERE_RADIUS / S).ceil() as i64 + 1;
    let mut points = Vec::new();
    for k in -n..n {
        for j in -n..n {
            for i in -n..n {
                let p = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * S;
                if (p - centre).norm() < SPHERE_RADIUS {
                    points.push(round_f32(p));
                }
            }
        }
    }
    points
}

/// A binary little-endian PLY point file (`float x y z`), what splashsurf reads.
fn write_points(path: &Path, points: &[Vec3]) {
    let mut out = BufWriter::new(std::fs::File::create(path).expect("create point file"));
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    )
    .expect("write point file");
    for p in points {
        for c in p.iter() {
            out.write_all(&(*c as f32).to_le_bytes())
                .expect("write point file");
        }
    }
    out.flush().expect("write point file");
}

struct Run {
    mesh: SurfaceMesh,
    /// Best wall time, s (floodsph: in process; splashsurf: the whole process).
    wall: f64,
    /// CPU time of the best-wall repeat, s (splashsurf: the whole process).
    cpu: f64,
    /// splashsurf only: its own profile of `reconstruct_surface`, s (best of the repeats).
    reconstruction: Option<f64>,
}

fn floodsph(points: &[Vec3], repeats: usize) -> Run {
    let params = ReconstructionParameters {
        cell_size: CELL,
        ..ReconstructionParameters::new(S, H)
    };
    let (mut best, mut best_cpu) = (f64::INFINITY, f64::NAN);
    let mut mesh = SurfaceMesh::default();
    for _ in 0..repeats {
        let (start, cpu) = (Instant::now(), cpu_seconds(false));
        let (m, _) = reconstruct_surface(points, &params, None).expect("floodsph reconstruction");
        let wall = start.elapsed().as_secs_f64();
        if wall < best {
            (best, best_cpu) = (wall, cpu_seconds(false) - cpu);
        }
        mesh = m;
    }
    assert!(!mesh.is_empty(), "floodsph produced no surface");
    Run {
        mesh,
        wall: best,
        cpu: best_cpu,
        reconstruction: None,
    }
}

/// The total time of a scope in splashsurf's timing report, s. Its lines look like
/// `[..][INFO]   surface reconstruction: 100.00%, 1234.56ms avg, 1 call (total: 1.235s)`.
fn splashsurf_scope_total(log: &str, scope: &str) -> Option<f64> {
    let key = format!(" {scope}: ");
    let line = log.lines().find(|l| l.contains(&key))?;
    let total = line.split("(total: ").nth(1)?.split("s)").next()?;
    total.trim().parse().ok()
}

/// splashsurf's reconstruction alone, s: its `surface reconstruction` scope (read, reconstruct,
/// write) less the reading of the particles and the writing of the mesh, which are scopes of
/// their own.
fn splashsurf_reconstruction_time(log: &str) -> Option<f64> {
    let total = splashsurf_scope_total(log, "surface reconstruction")?;
    // The outer scope first: the plain one may be nested in it.
    let read = [
        "loading particle positions and attributes",
        "loading particle positions",
    ]
    .iter()
    .find_map(|scope| splashsurf_scope_total(log, scope))?;
    let write = splashsurf_scope_total(log, "write surface mesh to file")?;
    Some(total - read - write)
}

fn splashsurf(binary: &Path, dir: &Path, name: &str, points: &[Vec3], repeats: usize) -> Run {
    let input = dir.join(format!("{name}_particles.ply"));
    let output = dir.join(format!("{name}_surface.ply"));
    write_points(&input, points);
    let threads = rayon::current_num_threads().to_string();
    let (mut best, mut best_cpu, mut best_reconstruction) = (f64::INFINITY, f64::NAN, None::<f64>);
    for _ in 0..repeats {
        let (start, cpu) = (Instant::now(), cpu_seconds(true));
        let result = Command::new(binary)
            .arg("reconstruct")
            .arg(&input)
            .arg("-o")
            .arg(&output)
            .args(["-r", &PARTICLE_RADIUS.to_string()])
            .args(["-l", &SMOOTHING_LENGTH_IN_RADII.to_string()])
            .args(["-c", &CUBE_SIZE_IN_RADII.to_string()])
            .args(["-t", &SURFACE_THRESHOLD.to_string()])
            .args(["--mt-particles=on", "-n", &threads])
            .output()
            .expect("run splashsurf");
        let wall = start.elapsed().as_secs_f64();
        let log = format!(
            "{}{}",
            String::from_utf8_lossy(&result.stdout),
            String::from_utf8_lossy(&result.stderr)
        );
        assert!(result.status.success(), "splashsurf failed:\n{log}");
        if wall < best {
            (best, best_cpu) = (wall, cpu_seconds(true) - cpu);
        }
        if let Some(t) = splashsurf_reconstruction_time(&log) {
            best_reconstruction = Some(best_reconstruction.map_or(t, |b| b.min(t)));
        }
    }
    let mesh = floodsph::ply::read_ply(&output).expect("read splashsurf's mesh");
    assert!(!mesh.is_empty(), "splashsurf produced no surface");
    Run {
        mesh,
        wall: best,
        cpu: best_cpu,
        reconstruction: best_reconstruction,
    }
}

/// Radial errors of the vertices from the sphere, and the enclosed volume's relative error.
struct SphereError {
    max: f64,
    rms: f64,
    mean: f64,
    volume: f64,
}

fn sphere_error(mesh: &SurfaceMesh) -> SphereError {
    let centre = Vec3::from(SPHERE_CENTRE);
    let point = |p: [f32; 3]| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let errors: Vec<f64> = mesh
        .positions
        .iter()
        .map(|&p| (point(p) - centre).norm() - SPHERE_RADIUS)
        .collect();
    let n = errors.len() as f64;
    // Divergence theorem about the centre; the sign does not depend on the winding convention
    // because the magnitude is taken (both meshes are closed).
    let volume: f64 = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| point(mesh.positions[v as usize]) - centre);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum::<f64>()
        .abs();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * SPHERE_RADIUS.powi(3);
    SphereError {
        max: errors.iter().fold(0f64, |m, e| m.max(e.abs())),
        rms: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        mean: errors.iter().sum::<f64>() / n,
        volume: volume / exact - 1.0,
    }
}

fn keep_floodsph_mesh(dir: Option<&Path>, name: &str, mesh: &SurfaceMesh) {
    if let Some(dir) = dir {
        let path = dir.join(format!("{name}_floodsph.ply"));
        floodsph::ply::write_ply(&path, mesh).expect("write floodsph's mesh");
    }
}

fn splashsurf_binary() -> Option<PathBuf> {
    std::env::var_os("FLOODSPH_SPLASHSURF").map(PathBuf::from)
}

fn main() {
    let Some(binary) = splashsurf_binary() else {
        println!(
            "splashsurf comparison skipped: FLOODSPH_SPLASHSURF is not set (run `make bench-splashsurf`)"
        );
        return;
    };
    let version = Command::new(&binary)
        .arg("--version")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", binary.display()));
    let quick = std::env::var_os("FLOODSPH_BENCH_QUICK").is_some();
    let temp = tempfile::tempdir().expect("temp dir");
    let keep = std::env::var_os("FLOODSPH_BENCH_OUT").map(PathBuf::from);
    if let Some(dir) = &keep {
        std::fs::create_dir_all(dir).expect("create FLOODSPH_BENCH_OUT");
    }
    let dir = keep.as_deref().unwrap_or(temp.path());
    println!(
        "floodsph vs {version}: s = {S} m, cube s/4 = {CELL} m, support 2s = {H} m, {} threads",
        rayon::current_num_threads()
    );
    println!(
        "splashsurf reconstruct -r {PARTICLE_RADIUS} -l {SMOOTHING_LENGTH_IN_RADII} -c {CUBE_SIZE_IN_RADII} -t {SURFACE_THRESHOLD} --mt-particles=on -n {}",
        rayon::current_num_threads()
    );

    // The lattice block's faces fall on grid planes of both tools' grids (origins at multiples
    // of the cube); the shifted copy, by a third of a cube, shows what that does to the
    // triangle counts.
    let shift = Vec3::repeat(CELL / 3.0);
    let shifted: Vec<Vec3> = particle_sets::block(47, 47, 46)
        .into_iter()
        .map(|p| round_f32(p + shift))
        .collect();
    let mut cases = vec![
        ("block 100k", rounded(particle_sets::block(47, 47, 46))),
        ("block 100k +c/3", shifted),
        ("dam break 100k", rounded(particle_sets::dam_break(37))),
    ];
    if !quick {
        cases.push(("block 1M", rounded(particle_sets::block(100, 100, 100))));
        cases.push(("dam break 1M", rounded(particle_sets::dam_break(79))));
    }
    println!();
    println!(
        "{:<16} {:>9} {:>11} {:>11} {:>12} {:>7} {:>10} {:>10} {:>11} {:>11}",
        "case",
        "particles",
        "floodsph s",
        "splash s",
        "splash run s",
        "ratio",
        "flood cpu",
        "splash cpu",
        "tri flood",
        "tri splash"
    );
    for (name, points) in &cases {
        let repeats = if points.len() > 500_000 { 2 } else { 3 };
        let file_name: String = name
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        let ours = floodsph(points, repeats);
        let theirs = splashsurf(&binary, dir, &file_name, points, repeats);
        keep_floodsph_mesh(keep.as_deref(), &file_name, &ours.mesh);
        let splash_reconstruction = theirs.reconstruction.unwrap_or(f64::NAN);
        println!(
            "{name:<16} {:>9} {:>11.3} {:>11.3} {:>12.3} {:>7.2} {:>10.2} {:>10.2} {:>11} {:>11}",
            points.len(),
            ours.wall,
            splash_reconstruction,
            theirs.wall,
            ours.wall / splash_reconstruction,
            ours.cpu,
            theirs.cpu,
            ours.mesh.triangles.len(),
            theirs.mesh.triangles.len()
        );
    }
    println!(
        "(floodsph s: reconstruct_surface in process; splash s: splashsurf's reconstruction from its \
         timing report; splash run s: the splashsurf process, PLY in and out; ratio = floodsph s / splash s; \
         cpu: user + system s of the same repeats, splashsurf's for the whole process)"
    );

    let points = sphere();
    println!();
    println!(
        "sphere R = 10 s = {SPHERE_RADIUS} m, {} particles: radial error of the vertices (units of s), enclosed volume error",
        points.len()
    );
    let ours = floodsph(&points, 1);
    let theirs = splashsurf(&binary, dir, "sphere", &points, 1);
    keep_floodsph_mesh(keep.as_deref(), "sphere", &ours.mesh);
    for (tool, run) in [("floodsph", &ours), ("splashsurf", &theirs)] {
        let e = sphere_error(&run.mesh);
        println!(
            "{tool:<11} max {:.4} s  rms {:.4} s  mean {:+.4} s  volume {:+.3} %  ({} vertices, {} triangles)",
            e.max / S,
            e.rms / S,
            e.mean / S,
            100.0 * e.volume,
            run.mesh.positions.len(),
            run.mesh.triangles.len()
        );
    }
}

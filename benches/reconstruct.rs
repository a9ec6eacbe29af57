//! Reconstruction benchmark: time, mesh size and accuracy of `reconstruct_surface`.
//!
//! Run: `cargo bench --bench reconstruct` (prints a table; `FLOODSPH_BENCH_QUICK=1` runs only the
//! 100 k cases). Set `RAYON_NUM_THREADS` to fix the thread count.
//!
//! Conventions (so the figures compare with splashsurf): particle spacing `s = 0.1 m`, particle
//! radius `r = s/2` (splashsurf's `--particle-radius`), support radius `h = 2 s = 4 r`
//! (splashsurf's `--smoothing-length 2.0`, whose compact support is twice the smoothing length).
//! Cube sizes: "half radius" = `0.5 r = s/4` (splashsurf `--cube-size 0.5`), and our default
//! `s/2 = r`.
//!
//! Shapes: a block of fluid at rest, and a dam-break-like shape (a block with a sloped sheet in
//! front: a wedge whose top falls linearly from the block's height to two layers).

use floodsph::geometry::Vec3;
use floodsph::reconstruct::{reconstruct_surface, ReconstructionParameters};
use std::time::Instant;

#[path = "common/particle_sets.rs"]
mod particle_sets;
use particle_sets::{block, cpu_seconds, dam_break, S};

const H: f64 = 2.0 * S;

fn time_case(name: &str, particles: &[Vec3], cell: f64, label: &str) {
    let params = ReconstructionParameters {
        cell_size: cell,
        ..ReconstructionParameters::new(S, H)
    };
    let mut best = f64::INFINITY;
    let mut best_cpu = f64::INFINITY;
    let mut stats = None;
    let repeats = if particles.len() > 500_000 { 2 } else { 3 };
    for _ in 0..repeats {
        let (start, cpu) = (Instant::now(), cpu_seconds(false));
        let (mesh, s) = reconstruct_surface(particles, &params, None).expect("reconstruction");
        best = best.min(start.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu_seconds(false) - cpu);
        assert!(!mesh.is_empty());
        stats = Some(s);
    }
    let stats = stats.unwrap();
    println!(
        "{name:<22} {:>9} particles  cube {label:<13} {best:>7.3} s wall {best_cpu:>7.2} s cpu  {:>9} vertices {:>9} triangles  {:>6} bricks",
        particles.len(),
        stats.vertices,
        stats.triangles,
        stats.bricks
    );
}

fn sphere_error(radius: f64, cell: f64, label: &str) {
    let centre = Vec3::new(0.013, -0.021, 0.034);
    let n = (radius / S).ceil() as i64 + 1;
    let mut particles = Vec::new();
    for k in -n..n {
        for j in -n..n {
            for i in -n..n {
                let p = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * S;
                if (p - centre).norm() < radius {
                    particles.push(p);
                }
            }
        }
    }
    let params = ReconstructionParameters {
        cell_size: cell,
        ..ReconstructionParameters::new(S, H)
    };
    let (mesh, _) = reconstruct_surface(&particles, &params, None).expect("reconstruction");
    let errors: Vec<f64> = mesh
        .positions
        .iter()
        .map(|p| (Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64) - centre).norm() - radius)
        .collect();
    let max = errors.iter().fold(0f64, |m, e| m.max(e.abs()));
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let volume: f64 = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| {
                let p = mesh.positions[v as usize];
                Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
            });
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    println!(
        "sphere R = {radius} m ({:>6} particles) cube {label:<13} radial error max {:.4} s, rms {:.4} s, mean {:+.4} s; volume error {:+.3} %",
        particles.len(),
        max / S,
        rms / S,
        mean / S,
        100.0 * (volume / exact - 1.0)
    );
}

fn main() {
    let quick = std::env::var_os("FLOODSPH_BENCH_QUICK").is_some();
    println!(
        "reconstruct benchmark: s = {S} m, h = {H} m, {} threads",
        rayon::current_num_threads()
    );
    let cells = [(S / 4.0, "s/4 = r/2"), (S / 2.0, "s/2 (default)")];
    for &(cell, label) in &cells {
        sphere_error(1.0, cell, label);
        sphere_error(2.0, cell, label);
    }
    let mut cases = vec![
        ("block 100k", block(47, 47, 46)),
        ("dam break 100k", dam_break(37)),
    ];
    if !quick {
        cases.push(("block 1M", block(100, 100, 100)));
        cases.push(("dam break 1M", dam_break(79)));
    }
    for (name, particles) in &cases {
        for &(cell, label) in &cells {
            time_case(name, particles, cell, label);
        }
    }
}

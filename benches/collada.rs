//! COLLADA export throughput: a 1.5 M-triangle water sheet plus a box, written to a sink
//! (formatting alone), to a plain file, and through `AtomicFile` (what `export` does: temp
//! file, fsync, rename); then the same meshes as glTF (`.glb`) to a sink and through
//! `AtomicFile`. Prints MB/s of output, the median time of one document (the figure to compare
//! between the formats: their sizes differ) and the peak-memory growth while writing.
//!
//! `cargo bench --bench collada` (set `COLLADA_BENCH_CELLS` to change the grid, default 866:
//! 751 689 vertices, 1 499 912 triangles). Under `cargo test` it is a quick smoke run.

use floodsph::atomic_file::AtomicFile;
use floodsph::collada::{write_collada, ColladaOptions, UpAxis};
use floodsph::gltf::{write_glb, GltfOptions};
use floodsph::surface_mesh::SurfaceMesh;
use std::io::{self, Write};
use std::time::Instant;

fn sheet(cells: u32) -> SurfaceMesh {
    let mut mesh = SurfaceMesh::default();
    let row = cells + 1;
    for j in 0..row {
        for i in 0..row {
            let (x, y) = (
                100.0 * i as f32 / cells as f32,
                80.0 * j as f32 / cells as f32,
            );
            let z = 2.0 + 0.3 * (0.7 * x).sin() * (0.5 * y).cos();
            let (dx, dy) = (
                0.21 * (0.7 * x).cos() * (0.5 * y).cos(),
                -0.15 * (0.7 * x).sin() * (0.5 * y).sin(),
            );
            let length = (dx * dx + dy * dy + 1.0).sqrt();
            mesh.positions.push([x, y, z]);
            mesh.normals
                .push([-dx / length, -dy / length, 1.0 / length]);
        }
    }
    for j in 0..cells {
        for i in 0..cells {
            let a = j * row + i;
            mesh.triangles.push([a, a + 1, a + row + 1]);
            mesh.triangles.push([a, a + row + 1, a + row]);
        }
    }
    mesh
}

fn boxy() -> SurfaceMesh {
    let positions: Vec<[f32; 3]> = (0..8)
        .map(|i| {
            [
                (i & 1) as f32 * 10.0,
                (i >> 1 & 1) as f32 * 10.0,
                (i >> 2 & 1) as f32 * 5.0,
            ]
        })
        .collect();
    let normals = positions
        .iter()
        .map(|p| {
            let v = [p[0] - 5.0, p[1] - 5.0, p[2] - 2.5];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let triangles = quads
        .iter()
        .flat_map(|[a, b, c, d]| [[*a, *b, *c], [*a, *c, *d]])
        .collect();
    SurfaceMesh {
        positions,
        normals,
        triangles,
    }
}

/// Counts bytes, discards them.
struct Counter(u64);
impl Write for Counter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0 += buf.len() as u64;
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// Peak resident memory so far, KiB (Linux `VmHWM`).
fn peak_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// CPU time all threads of this process have run, s (Linux `/proc/self/task/*/schedstat`,
/// nanoseconds; rayon's threads live on between runs). On a machine shared with other jobs,
/// wall time counts their share too; CPU time does not.
fn cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return f64::NAN;
    };
    let mut nanoseconds = 0u64;
    for task in tasks.flatten() {
        let stat = std::fs::read_to_string(task.path().join("schedstat")).unwrap_or_default();
        nanoseconds += stat
            .split_whitespace()
            .next()
            .and_then(|n| n.parse::<u64>().ok())
            .unwrap_or(0);
    }
    nanoseconds as f64 * 1e-9
}

/// Wall and CPU seconds of one run.
struct Timing {
    wall: f64,
    cpu: f64,
}

fn time(run: impl FnOnce()) -> Timing {
    let (wall, cpu) = (Instant::now(), cpu_seconds());
    run();
    Timing {
        wall: wall.elapsed().as_secs_f64(),
        cpu: cpu_seconds() - cpu,
    }
}

fn report(label: &str, bytes: u64, timings: &[Timing]) {
    let mut wall: Vec<f64> = timings.iter().map(|t| t.wall).collect();
    let mut cpu: Vec<f64> = timings.iter().map(|t| t.cpu).collect();
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    let mb = bytes as f64 / 1e6;
    println!(
        "{label:<30} {mb:>6.1} MB  wall: best {:>5.0} MB/s, median {:>5.0} MB/s ({:>6.1} ms)  \
         CPU: best {:>5.0} MB/s, median {:>5.0} MB/s",
        mb / wall[0],
        mb / wall[wall.len() / 2],
        1e3 * wall[wall.len() / 2],
        mb / cpu[0],
        mb / cpu[cpu.len() / 2],
    );
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --all-targets` (make test) runs this binary
    // without it: then a small mesh and one run, a smoke test rather than minutes of benching.
    let benching = std::env::args().any(|a| a == "--bench");
    let cells: u32 = std::env::var("COLLADA_BENCH_CELLS")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(if benching { 866 } else { 20 });
    let water = sheet(cells);
    let model = boxy();
    let mut options = ColladaOptions::with_timestamp("2026-01-31T12:00:00Z");
    println!(
        "water: {} vertices, {} triangles; model: {} triangles",
        water.positions.len(),
        water.triangles.len(),
        model.triangles.len()
    );
    let peak_before = peak_kib();
    if let Ok(load) = std::fs::read_to_string("/proc/loadavg") {
        println!("load average: {}", load.trim());
    }
    let runs = if benching { 5 } else { 1 };

    for up_axis in [UpAxis::ZUp, UpAxis::YUp] {
        options.up_axis = up_axis;
        let mut bytes = 0;
        let mut timings = Vec::new();
        for _ in 0..runs {
            let mut counter = Counter(0);
            timings.push(time(|| {
                write_collada(&mut counter, Some(&water), Some(&model), &options).unwrap()
            }));
            bytes = counter.0;
        }
        report(&format!("sink, {up_axis}"), bytes, &timings);
    }
    options.up_axis = UpAxis::ZUp;

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.dae");
    let mut timings = Vec::new();
    for _ in 0..runs {
        timings.push(time(|| {
            let file = std::fs::File::create(&path).unwrap();
            write_collada(file, Some(&water), Some(&model), &options).unwrap();
        }));
    }
    let bytes = std::fs::metadata(&path).unwrap().len();
    report("file (no fsync)", bytes, &timings);

    let mut timings = Vec::new();
    for _ in 0..runs {
        timings.push(time(|| {
            let mut file = AtomicFile::create(&path).unwrap();
            write_collada(&mut file, Some(&water), Some(&model), &options).unwrap();
            file.commit().unwrap();
        }));
    }
    report("AtomicFile (fsync + rename)", bytes, &timings);

    let gltf = GltfOptions::default();
    let mut timings = Vec::new();
    let mut bytes = 0;
    for _ in 0..runs {
        let mut counter = Counter(0);
        timings.push(time(|| {
            write_glb(&mut counter, Some(&water), Some(&model), &gltf).unwrap()
        }));
        bytes = counter.0;
    }
    report("glTF: sink", bytes, &timings);
    let glb = dir.path().join("bench.glb");
    let mut timings = Vec::new();
    for _ in 0..runs {
        timings.push(time(|| {
            let mut file = AtomicFile::create(&glb).unwrap();
            write_glb(&mut file, Some(&water), Some(&model), &gltf).unwrap();
            file.commit().unwrap();
        }));
    }
    report("glTF: AtomicFile", bytes, &timings);

    if let (Some(before), Some(after)) = (peak_before, peak_kib()) {
        println!(
            "peak RSS: {before} KiB with the meshes built, {after} KiB after all writes (+{} KiB)",
            after.saturating_sub(before)
        );
    }
}

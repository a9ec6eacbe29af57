//! Nearest-face grid benchmark: build time, memory, file size, cells, load time, query error
//! against brute force and query throughput, at three cell sizes for a ~100 k-face city-like mesh
//! (and the bundled city at its scene parameters). Prints figures; asserts no timings.
//!
//! `cargo bench --bench grid` (RAYON_NUM_THREADS to vary the threads).

use floodsph::distance_grid::{format_bytes, BuildOptions, DistanceGrid, GridParams};
use floodsph::geometry::{FaceId, Vec3};
use floodsph::mesh::generate::{city, CitySpec};
use floodsph::mesh::{load_obj, ObjOptions, TriMesh, UpAxis};
use rayon::prelude::*;
use std::time::Instant;

/// splitmix64 in [0, 1).
struct Random(u64);
impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Points within `band` of the surface (on a random face, moved by up to `band` per axis, so some
/// fall beyond it).
fn band_points(mesh: &TriMesh, band: f64, n: usize, seed: u64) -> Vec<Vec3> {
    let mut random = Random(seed);
    (0..n)
        .map(|_| {
            let f = (random.next() * mesh.triangles.len() as f64) as u32;
            let [a, b, c] = mesh.triangle(FaceId(f));
            let (mut u, mut v) = (random.next(), random.next());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let offset =
                Vec3::new(random.next(), random.next(), random.next()) * 2.0 - Vec3::repeat(1.0);
            a + (b - a) * u + (c - a) * v + offset * band
        })
        .collect()
}

/// CPU time of this process (user + system), s: unlike wall time, barely affected by other
/// processes on a shared machine. Linux only (reads /proc); NaN elsewhere.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name; utime and stime are the 12th and 13th.
    let rest = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // Clock ticks are 100 per second on Linux (USER_HZ).
    (ticks(11) + ticks(12)) / 100.0
}

fn measure(name: &str, mesh: &TriMesh, params: GridParams, brute_force_points: usize) {
    let (started, cpu) = (Instant::now(), cpu_seconds());
    let (grid, stats) =
        DistanceGrid::build(mesh.clone(), &params, &BuildOptions::default()).expect("build");
    let build = started.elapsed().as_secs_f64();
    let build_cpu = cpu_seconds() - cpu;
    let cells = grid.cell_stats();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.grid");
    let started = Instant::now();
    grid.save(&path).unwrap();
    let save = started.elapsed().as_secs_f64();
    let file_size = std::fs::metadata(&path).unwrap().len();
    let started = Instant::now();
    let loaded = DistanceGrid::load(&path).unwrap();
    let load = started.elapsed().as_secs_f64();
    assert!(loaded == grid);
    drop(loaded);

    // Error against brute force (every face), on points in and around the band.
    let points = band_points(mesh, params.band, brute_force_points, 7);
    let errors: Vec<(f64, bool)> = points
        .par_iter()
        .map(|p| match (grid.query(p), grid.query_exhaustive(p)) {
            (Some(a), Some(b)) => (
                (a.distance - b.distance).abs(),
                a.face != b.face || a.normal != b.normal || a.signed_distance != b.signed_distance,
            ),
            (None, None) => (0.0, false),
            _ => (f64::INFINITY, true),
        })
        .collect();
    let max_error = errors.iter().map(|e| e.0).fold(0.0, f64::max);
    let mean_error = errors.iter().map(|e| e.0).sum::<f64>() / errors.len() as f64;
    let mismatches = errors.iter().filter(|e| e.1).count();

    // Throughput.
    let queries = band_points(mesh, params.band, 2_000_000, 11);
    let started = Instant::now();
    let answered = queries
        .par_iter()
        .filter(|p| grid.query(p).is_some())
        .count();
    let parallel = queries.len() as f64 / started.elapsed().as_secs_f64();
    let single: Vec<Vec3> = queries[..1_000_000].to_vec();
    let (started, cpu) = (Instant::now(), cpu_seconds());
    let mut hits = 0usize;
    for p in &single {
        hits += grid.query(p).is_some() as usize;
    }
    let serial = single.len() as f64 / started.elapsed().as_secs_f64();
    let per_cpu_second = single.len() as f64 / (cpu_seconds() - cpu);
    // The same points in spatial order (by 2 m blocks), as a simulation's sorted particles come.
    let mut sorted = single.clone();
    let block = |p: &Vec3| (p / 2.0).map(|x| x.floor() as i64);
    sorted.sort_by_key(|p| {
        let b = block(p);
        (b.z, b.y, b.x)
    });
    let cpu = cpu_seconds();
    for p in &sorted {
        hits += grid.query(p).is_some() as usize;
    }
    let sorted_per_cpu_second = sorted.len() as f64 / (cpu_seconds() - cpu);
    std::hint::black_box(hits);

    println!(
        "{name}: {} faces, cell {} m, band {} m: build {build:.3} s wall, {build_cpu:.2} s CPU ({} distance evaluations), \
         structure {}, file {} (save {save:.3} s, load {load:.3} s), {} cells stored in {} bricks, \
         candidates/cell mean {:.2} max {}; error vs brute force on {} points: max {max_error:e} m, \
         mean {mean_error:e} m, {mismatches} mismatches; queries {:.2} M/s on {} threads, {:.2} M/s on 1 \
         ({:.2} M per CPU-second, {:.2} M in spatial order; {:.0}% of query points in the band)",
        mesh.triangles.len(),
        params.cell_size,
        params.band,
        stats.distance_evaluations,
        format_bytes(grid.memory_bytes()),
        format_bytes(file_size),
        cells.cells,
        cells.bricks,
        cells.mean_candidates(),
        cells.max_candidates,
        points.len(),
        parallel / 1e6,
        rayon::current_num_threads(),
        serial / 1e6,
        per_cpu_second / 1e6,
        sorted_per_cpu_second / 1e6,
        100.0 * answered as f64 / queries.len() as f64,
    );
}

fn main() {
    // ~100 k faces: 100 buildings with facades split 10 × 10 (0.8 m × 0.4–2 m panels) on a
    // 146 m square ground split 30 × 30.
    let spec = CitySpec {
        blocks: 10,
        building: 8.0,
        street: 6.0,
        min_height: 4.0,
        max_height: 20.0,
        ground_split: 30,
        wall_split: 10,
        seed: 3,
    };
    let mesh = city(&spec);
    println!(
        "generated city: {} faces, {} vertices, area {:.0} m²; support radius h = 1 m, band = h",
        mesh.triangles.len(),
        mesh.vertices.len(),
        mesh.area()
    );
    // A smoke run (`cargo test --all-targets`, i.e. `make test`) exercises the same code at the
    // coarsest cell size only; `cargo bench` measures all three.
    let smoke = !std::env::args().any(|a| a == "--bench");
    let cell_sizes: &[f64] = if smoke { &[1.0] } else { &[1.0, 0.5, 0.25] };
    for &cell_size in cell_sizes {
        measure(
            "generated city",
            &mesh,
            GridParams {
                cell_size,
                band: 1.0,
            },
            2000,
        );
    }
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/city/city.obj");
    if bundled.exists() {
        let loaded = load_obj(
            &bundled,
            &ObjOptions {
                scale: 1.0,
                up_axis: UpAxis::Y,
            },
        )
        .unwrap();
        // scenes/city/grid.mk.
        measure(
            "scenes/city/city.obj",
            &loaded.mesh,
            GridParams {
                cell_size: 0.65,
                band: 1.3,
            },
            5000,
        );
    }
    println!("(the paper's city grid took 2 min 18 s to build)");
}

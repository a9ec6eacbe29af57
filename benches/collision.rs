//! Collision pass cost of both methods on the paper's Table 1 scenes (cuboid: 5 510 particles in
//! a box tank; city: 8 892 particles flowing among ~60 buildings on a ≥ 20 k-triangle mesh), and
//! the BVH build time. Prints figures; run with `cargo bench --bench collision`.
//!
//! The particles do not interact (no SPH): a leap-frog under gravity brings them against the
//! walls, floor and buildings, so the timed passes include the contact work of a real run.
//! The distance method runs over the exact box field (`AabbField`: one box for the tank, 61 for
//! the city), not the nearest-face grid; its per-query cost is printed separately.

use floodsph::bvh::Bvh;
use floodsph::collision::shapes::{box_query, city, AabbField, TriMesh};
use floodsph::collision::{
    Collider, CollisionStats, DistanceCollider, DistanceConfig, FluidSide, IntersectionCollider,
    IntersectionConfig,
};
use floodsph::geometry::{SurfaceField, Vec3};
use std::hint::black_box;
use std::time::Instant;

struct Scene {
    name: &'static str,
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    dt: f64,
}

fn cuboid() -> (Scene, TriMesh, AabbField, f64) {
    // A 1 m tank, 19 × 29 × 10 = 5 510 particles at 3 cm spacing, h = 6 cm, released one h off
    // the floor and walls with a sideways push (a sloshing start).
    let h = 0.06;
    let mut x = Vec::new();
    for k in 0..10 {
        for j in 0..29 {
            for i in 0..19 {
                x.push(Vec3::new(
                    h + 0.03 * i as f64,
                    h + 0.03 * j as f64,
                    h + 0.03 * k as f64,
                ));
            }
        }
    }
    let v = vec![Vec3::new(1.5, 0.5, 0.0); x.len()];
    let mut mesh = TriMesh::default();
    mesh.add_box(Vec3::zeros(), Vec3::repeat(1.0), 1, true);
    let field = AabbField::new(vec![(Vec3::zeros(), Vec3::repeat(1.0))], 10.0);
    let scene = Scene {
        name: "cuboid",
        x,
        v,
        dt: 1e-3,
    };
    (scene, mesh, field, h)
}

fn city_scene() -> (Scene, TriMesh, AabbField, f64) {
    // 200 m tile, 60 buildings; ground 80² quads and 4² quads per building face: 22 400 triangles.
    let c = city(200.0, 60, 80, 4);
    // 8 892 particles at 0.5 m spacing (h = 1 m) in the streets, a flood wave moving along +x.
    let h = 1.0;
    let mut x = Vec::new();
    let (mut i, mut j, mut k) = (0usize, 0usize, 0usize);
    while x.len() < 8892 {
        let p = Vec3::new(
            -95.0 + 0.5 * i as f64,
            -95.0 + 0.5 * j as f64,
            h + 0.5 * k as f64,
        );
        if c.boxes[1..]
            .iter()
            .all(|(lo, hi)| box_query(lo, hi, &p).0 > h)
        {
            x.push(p);
        }
        i += 1;
        if i == 380 {
            i = 0;
            j += 1;
            if j == 380 {
                j = 0;
                k += 1;
            }
        }
    }
    let v = vec![Vec3::new(4.0, 1.0, 0.0); x.len()];
    let field = AabbField::new(c.boxes.clone(), 1e4);
    let scene = Scene {
        name: "city",
        x,
        v,
        dt: 5e-3,
    };
    (scene, c.mesh, field, h)
}

/// Leap-frog under gravity for `steps`; returns (median and minimum seconds of one collider
/// pass, stats summed). The machine is shared: the minimum is the least disturbed figure.
fn run(collider: &dyn Collider, scene: &Scene, steps: usize) -> ((f64, f64), CollisionStats) {
    let g = Vec3::new(0.0, 0.0, -9.81);
    let dt = scene.dt;
    let mut x = scene.x.clone();
    let mut v = scene.v.clone();
    let mut old = x.clone();
    let mut seconds = Vec::with_capacity(steps);
    let mut total = CollisionStats::default();
    for _ in 0..steps {
        for u in v.iter_mut() {
            *u += 0.5 * dt * g;
        }
        old.copy_from_slice(&x);
        for (p, u) in x.iter_mut().zip(&v) {
            *p += dt * u;
        }
        let start = Instant::now();
        total = total + collider.resolve(&old, &mut x, &mut v, dt);
        seconds.push(start.elapsed().as_secs_f64());
        for u in v.iter_mut() {
            *u += 0.5 * dt * g;
        }
    }
    black_box(&x);
    seconds.sort_by(f64::total_cmp);
    ((seconds[steps / 2], seconds[0]), total)
}

fn report(
    scene: &Scene,
    method: &str,
    threads: usize,
    (median, min): (f64, f64),
    steps: usize,
    s: CollisionStats,
) {
    let n = scene.x.len();
    println!(
        "{:7} {:13} threads {threads}: median {:7.3} ms/pass, min {:7.3} ms/pass = {:6.1} ns/particle ({:.0} passes/s); per pass: corrected {:.0}, crossings {:.1}, projected {:.1}",
        scene.name,
        method,
        median * 1e3,
        min * 1e3,
        min * 1e9 / n as f64,
        1.0 / min,
        s.corrected as f64 / steps as f64,
        s.crossings as f64 / steps as f64,
        s.projected as f64 / steps as f64,
    );
}

fn main() {
    let steps = 300;
    for (scene, mesh, field, h) in [cuboid(), city_scene()] {
        let side = if scene.name == "cuboid" {
            FluidSide::Inside
        } else {
            FluidSide::Outside
        };
        let start = Instant::now();
        let intersection = IntersectionCollider::new(
            &mesh.vertices,
            &mesh.triangles,
            side,
            IntersectionConfig::default(),
        )
        .unwrap();
        let build = start.elapsed().as_secs_f64();
        println!(
            "{}: {} particles, {} triangles, BVH {} nodes built in {:.2} ms",
            scene.name,
            scene.x.len(),
            mesh.triangles.len(),
            intersection.bvh().node_count(),
            build * 1e3
        );
        let distance =
            DistanceCollider::new(&field, side, DistanceConfig::for_support_radius(h)).unwrap();
        // The field's own cost, to separate it from the collider's logic.
        let start = Instant::now();
        let mut acc = 0.0;
        for p in &scene.x {
            acc += field.query(p).map_or(0.0, |q| q.distance);
        }
        black_box(acc);
        println!(
            "{}: box-field query {:.1} ns",
            scene.name,
            start.elapsed().as_secs_f64() * 1e9 / scene.x.len() as f64
        );
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (s, stats) = run(&distance, &scene, steps);
                report(&scene, "distance", threads, s, steps, stats);
                let (s, stats) = run(&intersection, &scene, steps);
                report(&scene, "intersection", threads, s, steps, stats);
            });
        }
    }
    // BVH build for ~100 k triangles.
    let mut big = TriMesh::default();
    big.add_ground(
        Vec3::new(-100.0, -100.0, 0.0),
        Vec3::new(100.0, 100.0, 0.0),
        0.0,
        200,
    );
    let c = city(200.0, 60, 1, 8);
    big.vertices.extend(c.mesh.vertices.iter().copied());
    let base = big.vertices.len() - c.mesh.vertices.len();
    big.triangles
        .extend(c.mesh.triangles.iter().map(|t| t.map(|i| i + base as u32)));
    let mut best = f64::INFINITY;
    let mut nodes = 0;
    for _ in 0..5 {
        let start = Instant::now();
        let bvh = Bvh::build(&big.vertices, &big.triangles).unwrap();
        best = best.min(start.elapsed().as_secs_f64());
        nodes = bvh.node_count();
    }
    println!(
        "BVH build: {} triangles, {nodes} nodes in {:.1} ms (one thread, best of 5)",
        big.triangles.len(),
        best * 1e3
    );
}

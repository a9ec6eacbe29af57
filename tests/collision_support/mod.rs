//! Helpers of tests/collision.rs: a fixed random sequence, the leap-frog driver, the test
//! tanks and their colliders.
#![allow(dead_code)]

use floodsph::collision::shapes::{box_query, AabbField, MeshField, TriMesh};
use floodsph::collision::{
    Collider, CollisionStats, DistanceCollider, DistanceConfig, FluidSide, IntersectionCollider,
    IntersectionConfig,
};
use floodsph::geometry::Vec3;

pub const G: Vec3 = Vec3::new(0.0, 0.0, -9.81);

/// Fixed-sequence generator (SplitMix64): tests are reproducible without a dependency.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    pub fn vec(&mut self, lo: f64, hi: f64) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
}

/// The unit box tank.
pub fn tank() -> (Vec3, Vec3) {
    (Vec3::zeros(), Vec3::repeat(1.0))
}

pub fn tank_mesh() -> TriMesh {
    let (lo, hi) = tank();
    let mut m = TriMesh::default();
    m.add_box(lo, hi, 1, true);
    assert_eq!(m.triangles.len(), 12);
    m
}

/// Support radius of the tests' particles, m.
pub const H: f64 = 0.05;

pub fn distance_config() -> DistanceConfig {
    DistanceConfig::for_support_radius(H)
}

/// Kick-drift-kick under `gravity` for `steps`, calling `check` after every step.
#[allow(clippy::too_many_arguments)]
pub fn run(
    collider: &dyn Collider,
    x: &mut [Vec3],
    v: &mut [Vec3],
    gravity: Vec3,
    dt: f64,
    steps: usize,
    mut check: impl FnMut(usize, &[Vec3], &[Vec3]),
) -> CollisionStats {
    let mut total = CollisionStats::default();
    let mut old = x.to_vec();
    for step in 0..steps {
        for vi in v.iter_mut() {
            *vi += 0.5 * dt * gravity;
        }
        old.copy_from_slice(x);
        for (xi, vi) in x.iter_mut().zip(v.iter()) {
            *xi += dt * vi;
        }
        total = total + collider.resolve(&old, x, v, dt);
        for vi in v.iter_mut() {
            *vi += 0.5 * dt * gravity;
        }
        check(step, x, v);
    }
    total
}

/// How far `p` is outside the tank (0 inside or on it), m.
pub fn outside_tank(p: &Vec3) -> f64 {
    let (lo, hi) = tank();
    let (sd, _, _) = box_query(&lo, &hi, p);
    sd.max(0.0)
}

/// Hit points are `from + t·seg` in f64 on a unit box: roundoff ~1e-16 m. A particle may lie that
/// close behind a wall it has not hit yet (a corner resolved over the next steps); anything
/// beyond 1e-12 m is a real escape.
pub const ROUNDOFF: f64 = 1e-12;

pub fn cloud(n: usize, seed: u64, speed: f64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut rng = Rng(seed);
    let x = (0..n).map(|_| rng.vec(0.1, 0.9)).collect();
    let v = (0..n).map(|_| rng.vec(-speed, speed)).collect();
    (x, v)
}

/// The three colliders of the tank: the distance method over the exact box field and over the
/// brute-force field of the 12-triangle mesh (pseudonormals at edges and vertices, as the grid
/// answers), and the intersection method over the mesh.
pub fn tank_colliders<'a>(
    field: &'a AabbField,
    mesh_field: &'a MeshField,
) -> Vec<(&'static str, Box<dyn Collider + 'a>)> {
    let m = tank_mesh();
    vec![
        (
            "distance",
            Box::new(DistanceCollider::new(field, FluidSide::Inside, distance_config()).unwrap()),
        ),
        (
            "distance/mesh",
            Box::new(
                DistanceCollider::new(mesh_field, FluidSide::Inside, distance_config()).unwrap(),
            ),
        ),
        (
            "intersection",
            Box::new(
                IntersectionCollider::new(
                    &m.vertices,
                    &m.triangles,
                    FluidSide::Inside,
                    IntersectionConfig::default(),
                )
                .unwrap(),
            ),
        ),
    ]
}

pub fn tank_field() -> AabbField {
    let (lo, hi) = tank();
    // The band must cover d; every point of the tank is within 0.5 m of a wall.
    AabbField::new(vec![(lo, hi)], 10.0)
}

/// A closed triangular prism along x whose cross-section has a 30° apex: an acute concave corner
/// for a contained fluid. Winding made outward by the convexity test (centroid inside).
pub fn wedge_tank() -> TriMesh {
    let half = 15f64.to_radians().tan();
    let section = [(0.0, 0.5), (1.0, 0.5 - half), (1.0, 0.5 + half)];
    let mut m = TriMesh::default();
    for x in [0.0, 1.0] {
        for (y, z) in section {
            m.vertices.push(Vec3::new(x, y, z));
        }
    }
    let mut tris = vec![[0u32, 1, 2], [3, 4, 5]];
    for k in 0..3u32 {
        let (a, b) = (k, (k + 1) % 3);
        tris.push([a, b, b + 3]);
        tris.push([a, b + 3, a + 3]);
    }
    let centre = m.vertices.iter().sum::<Vec3>() / 6.0;
    for t in &mut tris {
        let [a, b, c] = t.map(|i| m.vertices[i as usize]);
        if (b - a).cross(&(c - a)).dot(&(a - centre)) < 0.0 {
            t.swap(1, 2);
        }
    }
    m.triangles = tris;
    m
}

/// How far `p` is outside the convex mesh `m` (max over face planes), m.
pub fn outside_convex(m: &TriMesh, p: &Vec3) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.vertices[i as usize]);
            (p - a).dot(&(b - a).cross(&(c - a)).normalize())
        })
        .fold(0.0, f64::max)
}

//! Procedural meshes: boxes, spheres, tori and a city-like block layout.
//!
//! Why it exists: tests and benchmarks need closed, curved and city-shaped meshes of a chosen
//! size without shipping files; scenes may use them as simple obstacles. All are wound
//! counter-clockwise seen from outside (outward normals), in the Z-up world.

use super::TriMesh;
use crate::geometry::Vec3;

/// Appends a quad `a b c d` (counter-clockwise seen from the side its normal points to), split
/// into `n × n` quads.
fn push_quad(
    vertices: &mut Vec<Vec3>,
    triangles: &mut Vec<[u32; 3]>,
    [a, b, _c, d]: [Vec3; 4],
    n: usize,
) {
    let n = n.max(1);
    let base = vertices.len() as u32;
    let (u, v) = (b - a, d - a);
    for j in 0..=n {
        for i in 0..=n {
            vertices.push(a + u * (i as f64 / n as f64) + v * (j as f64 / n as f64));
        }
    }
    let at = |i: usize, j: usize| base + (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
}

fn finish(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> TriMesh {
    TriMesh::from_triangles(&vertices, &triangles)
        .expect("generated meshes are finite and in range")
        .0
}

/// The six faces of the box `[min, max]`, each split into `n × n` quads; `bottom: false` leaves
/// the bottom open (a building standing on the ground).
fn push_box(
    vertices: &mut Vec<Vec3>,
    triangles: &mut Vec<[u32; 3]>,
    min: Vec3,
    max: Vec3,
    n: usize,
    bottom: bool,
) {
    let p = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
    let (x0, y0, z0, x1, y1, z1) = (min.x, min.y, min.z, max.x, max.y, max.z);
    let mut quads = vec![
        [p(x0, y0, z1), p(x1, y0, z1), p(x1, y1, z1), p(x0, y1, z1)], // top, +z
        [p(x0, y0, z0), p(x1, y0, z0), p(x1, y0, z1), p(x0, y0, z1)], // -y
        [p(x1, y0, z0), p(x1, y1, z0), p(x1, y1, z1), p(x1, y0, z1)], // +x
        [p(x1, y1, z0), p(x0, y1, z0), p(x0, y1, z1), p(x1, y1, z1)], // +y
        [p(x0, y1, z0), p(x0, y0, z0), p(x0, y0, z1), p(x0, y1, z1)], // -x
    ];
    if bottom {
        quads.push([p(x0, y0, z0), p(x0, y1, z0), p(x1, y1, z0), p(x1, y0, z0)]);
        // -z
    }
    for q in quads {
        push_quad(vertices, triangles, q, n);
    }
}

/// A closed box with outward normals, each face split into `n × n` quads (2n² triangles).
pub fn box_mesh(min: Vec3, max: Vec3, n: usize) -> TriMesh {
    let (mut v, mut t) = (Vec::new(), Vec::new());
    push_box(&mut v, &mut t, min, max, n, true);
    finish(v, t)
}

/// A UV sphere: `rings` latitude bands, `segments` longitudes (2·segments·(rings − 1) triangles).
pub fn uv_sphere(centre: Vec3, radius: f64, rings: usize, segments: usize) -> TriMesh {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut v = vec![centre + Vec3::new(0.0, 0.0, radius)];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            v.push(
                centre
                    + radius
                        * Vec3::new(
                            theta.sin() * phi.cos(),
                            theta.sin() * phi.sin(),
                            theta.cos(),
                        ),
            );
        }
    }
    v.push(centre - Vec3::new(0.0, 0.0, radius));
    let south = (v.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let mut t = Vec::new();
    for j in 0..segments {
        t.push([0, ring(1, j), ring(1, j + 1)]);
        t.push([south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            t.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            t.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    finish(v, t)
}

/// A torus around the z axis: tube centre-line radius `major`, tube radius `minor`.
pub fn torus(centre: Vec3, major: f64, minor: f64, n_major: usize, n_minor: usize) -> TriMesh {
    let (nu, nv) = (n_major.max(3), n_minor.max(3));
    let mut v = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = std::f64::consts::TAU * i as f64 / nu as f64;
        for j in 0..nv {
            let w = std::f64::consts::TAU * j as f64 / nv as f64;
            let rho = major + minor * w.cos();
            v.push(centre + Vec3::new(rho * u.cos(), rho * u.sin(), minor * w.sin()));
        }
    }
    let at = |i: usize, j: usize| ((i % nu) * nv + j % nv) as u32;
    let mut t = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            t.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            t.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    finish(v, t)
}

/// A city-like layout: a square ground plane at z = 0 and a grid of box buildings without
/// bottoms standing on it (heights pseudo-random from `seed`).
#[derive(Copy, Clone, Debug)]
pub struct CitySpec {
    /// Buildings along each side.
    pub blocks: usize,
    /// Footprint edge of a building, m.
    pub building: f64,
    /// Street width between buildings (and around them), m.
    pub street: f64,
    /// Building heights are uniform in [min_height, max_height], m.
    pub min_height: f64,
    pub max_height: f64,
    /// Ground plane split into `ground_split²` quads.
    pub ground_split: usize,
    /// Each building face split into `wall_split²` quads.
    pub wall_split: usize,
    pub seed: u64,
}

/// The city of `spec` (see [`CitySpec`]); 2·ground_split² + 10·wall_split²·blocks² triangles.
pub fn city(spec: &CitySpec) -> TriMesh {
    let (mut v, mut t) = (Vec::new(), Vec::new());
    let pitch = spec.building + spec.street;
    let extent = spec.blocks as f64 * pitch + spec.street;
    push_quad(
        &mut v,
        &mut t,
        [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(extent, 0.0, 0.0),
            Vec3::new(extent, extent, 0.0),
            Vec3::new(0.0, extent, 0.0),
        ],
        spec.ground_split,
    );
    let mut state = spec.seed;
    let mut next = || {
        // splitmix64: deterministic, dependency-free.
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..spec.blocks {
        for j in 0..spec.blocks {
            let x0 = spec.street + i as f64 * pitch;
            let y0 = spec.street + j as f64 * pitch;
            let height = spec.min_height + (spec.max_height - spec.min_height) * next();
            push_box(
                &mut v,
                &mut t,
                Vec3::new(x0, y0, 0.0),
                Vec3::new(x0 + spec.building, y0 + spec.building, height),
                spec.wall_split,
                false,
            );
        }
    }
    finish(v, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume by the divergence theorem: positive for outward winding.
    fn volume(m: &TriMesh) -> f64 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.vertices[i as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn closed_meshes_are_outward_with_the_right_volume() {
        let b = box_mesh(Vec3::zeros(), Vec3::new(1.0, 2.0, 3.0), 3);
        assert!((volume(&b) - 6.0).abs() < 1e-12);
        assert_eq!(b.triangles.len(), 6 * 2 * 9);
        let s = uv_sphere(Vec3::zeros(), 1.0, 32, 64);
        // A polyhedron inscribed in the unit sphere: slightly less than 4π/3.
        let v = volume(&s);
        assert!(
            v > 0.98 * 4.0 / 3.0 * std::f64::consts::PI && v < 4.19,
            "{v}"
        );
        let t = torus(Vec3::zeros(), 2.0, 0.5, 64, 32);
        let expected = 2.0 * std::f64::consts::PI.powi(2) * 2.0 * 0.25;
        assert!((volume(&t) / expected - 1.0).abs() < 0.01);
    }
}

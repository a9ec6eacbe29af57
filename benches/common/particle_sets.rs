//! Particle sets shared by the surface benchmarks (`benches/reconstruct.rs`,
//! `benches/splashsurf.rs`), so both time the same shapes: lattice sites at spacing `S`.

use floodsph::geometry::Vec3;

/// Particle spacing of the sets, m.
pub const S: f64 = 0.1;

/// A block of `nx × ny × nz` cell-centred lattice sites.
pub fn block(nx: usize, ny: usize, nz: usize) -> Vec<Vec3> {
    let mut points = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                points.push(Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * S);
            }
        }
    }
    points
}

/// A block `n × n × n` and in front of it (along +x) a wedge `2n` long, as wide, whose height
/// falls from `n` layers to 2.
pub fn dam_break(n: usize) -> Vec<Vec3> {
    let mut points = block(n, n, n);
    for i in 0..2 * n {
        let layers = n - ((n - 2) * (i + 1)) / (2 * n);
        for k in 0..layers {
            for j in 0..n {
                points.push(Vec3::new((n + i) as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * S);
            }
        }
    }
    points
}

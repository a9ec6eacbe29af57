//! What the surface benchmarks (`benches/reconstruct.rs`, `benches/splashsurf.rs`) share: the
//! particle sets, so both time the same shapes (lattice sites at spacing `S`), and the CPU clock.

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

/// CPU seconds (user + system) of this process (`children = false`) or of its waited-for
/// children, from /proc (Linux; USER_HZ = 100; 0 elsewhere): the machine may be shared, so wall
/// time alone can mislead.
pub fn cpu_seconds(children: bool) -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map(|(_, rest)| rest.split_whitespace().collect())
        .unwrap_or_default();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // After the command name: state is field 0; utime, stime, cutime, cstime fields 11 to 14.
    let first = if children { 13 } else { 11 };
    (ticks(first) + ticks(first + 1)) / 100.0
}

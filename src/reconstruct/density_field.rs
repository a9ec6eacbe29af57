//! The SPH colour field `c(x) = Σ_j m_j/ρ_j W(x − x_j, h)` (METHOD.md section 1, Eq 12, poly6
//! kernel, `ρ_j = ρ0`), sampled on the vertices of a sparse grid of bricks, and the iso-level that
//! puts the surface of a fluid at rest at its true boundary.
//!
//! Why it exists: marching cubes needs the field at grid vertices, and only near particles (cost
//! grows with the fluid, not the domain). Space is cut into bricks of `brick` × `brick` × `brick`
//! cells; a brick is evaluated only if a particle's support reaches it, and each particle is
//! splatted onto the vertices of that brick within `h` of it.
//!
//! Determinism and seamlessness: a vertex on a face between two bricks is evaluated by both. The
//! two values are bit-identical because (a) each brick's particle list follows one global order
//! (home brick, then index), (b) every difference is taken in global grid coordinates (`I − g_j`,
//! `I` an integer vertex index, `g_j` the particle's grid coordinate computed once), (c) the
//! clipping ranges are computed in global coordinates before being cut to the brick. Neighbouring cubes therefore see
//! the same corner signs, which keeps the surface closed across bricks.
//!
//! Units: the field is accumulated *unscaled*, as `Σ (h_g² − r_g²)³` in grid units (`r_g = r /
//! cell`); [`FieldScale`] converts an iso-level in colour units to that scale. It does not compute
//! densities for the solver (see the simulation's own density pass).

use crate::geometry::Vec3;
use std::f64::consts::PI;

/// Largest grid vertex index along one axis: keys pack three of them in 20 bits each.
pub const MAX_GRID_INDEX: i64 = (1 << 20) - 1;

/// `P(d) = ∫∫ W(√(ρ² + d²), h) dA`: the poly6 kernel integrated over a plane at distance `d`
/// from its centre, `315 (h² − d²)⁴ / (256 h⁹)` (from `∫₀^√a (a − ρ²)³ ρ dρ = a⁴/8`). It
/// integrates to 1 over `d`, as the kernel does over space.
pub fn poly6_plane_integral(d: f64, h: f64) -> f64 {
    let a = h * h - d * d;
    if a <= 0.0 {
        0.0
    } else {
        315.0 * a.powi(4) / (256.0 * h.powi(9))
    }
}

/// Colour field of a half-space of particles on a cell-centred cubic lattice of spacing `s`
/// (volume `volume` each), at a height `z` above the half-space's true face (the face lies `s/2`
/// beyond the last layer's centres), averaged over the lattice's lateral period.
///
/// The lateral average of a lattice sum is exact as a plane integral (each layer contributes
/// `(volume / s²) P(d)`), so this is `(volume / s²) Σ_k P(z + (k + ½) s)`.
pub fn half_space_colour(z: f64, spacing: f64, support_radius: f64, volume: f64) -> f64 {
    let layers = (support_radius / spacing).ceil() as usize + 2;
    (0..layers)
        .map(|k| poly6_plane_integral(z + (k as f64 + 0.5) * spacing, support_radius))
        .sum::<f64>()
        * volume
        / (spacing * spacing)
}

/// The default iso-level: the colour field at the true face of a fluid block at rest (see
/// [`half_space_colour`] at `z = 0`). For `h = 2s` it is 0.498, about half the interior value
/// (1.004): the lattice's midpoint rule almost reproduces the continuum's ½.
pub fn flat_face_iso_level(spacing: f64, support_radius: f64, volume: f64) -> f64 {
    half_space_colour(0.0, spacing, support_radius, volume)
}

/// Colour field deep inside a lattice block at rest (every layer on both sides), 1.004 for
/// `h = 2s`: the reference for "clearly inside".
pub fn lattice_interior_colour(spacing: f64, support_radius: f64, volume: f64) -> f64 {
    let layers = (support_radius / spacing).ceil() as i64 + 1;
    (-layers..=layers)
        .map(|k| poly6_plane_integral(k as f64 * spacing, support_radius))
        .sum::<f64>()
        * volume
        / (spacing * spacing)
}

/// Converts colour-field values to the unscaled sums the bricks accumulate.
#[derive(Copy, Clone, Debug)]
pub struct FieldScale {
    /// `c = factor · Σ (h_g² − r_g²)³`.
    pub factor: f64,
}

impl FieldScale {
    /// `W = 315 / (64 π h⁹) (h² − r²)³ = 315 cell⁶ / (64 π h⁹) (h_g² − r_g²)³`, times the
    /// particle volume `m / ρ0`.
    pub fn new(volume: f64, support_radius: f64, cell: f64) -> Self {
        FieldScale {
            factor: volume * 315.0 * cell.powi(6) / (64.0 * PI * support_radius.powi(9)),
        }
    }
}

/// The sparse grid: vertex `I = (i, j, k)` sits at `origin + cell · I`; `origin` is a multiple of
/// `cell` so that grids of successive frames line up.
#[derive(Clone, Debug)]
pub struct Grid {
    pub origin: Vec3,
    pub cell: f64,
    /// `h / cell`.
    pub support: f64,
    /// Cells per brick edge.
    pub brick: i64,
}

impl Grid {
    /// Grid coordinate of a world point.
    #[inline]
    pub fn to_grid(&self, x: &Vec3) -> [f64; 3] {
        let g = (x - self.origin) / self.cell;
        [g.x, g.y, g.z]
    }

    /// Bricks (per axis, inclusive range) whose vertices `[bB − 1, bB + B + 1]` (the brick's
    /// own vertices and one ghost layer for the gradient) may lie within `h` of grid point `g`.
    #[inline]
    pub fn brick_range(&self, g: f64) -> (i64, i64) {
        let b = self.brick as f64;
        let lo = ((g - self.support - 1.0) / b).floor() as i64;
        let hi = ((g + self.support + 1.0) / b).floor() as i64;
        (lo.max(0), hi)
    }
}

/// A brick's coordinates packed into a sortable key (z-major, then y, then x).
#[inline]
pub fn brick_key(b: [i64; 3]) -> u64 {
    ((b[2] as u64) << 40) | ((b[1] as u64) << 20) | b[0] as u64
}

#[inline]
pub fn brick_coords(key: u64) -> [i64; 3] {
    let mask = (1u64 << 20) - 1;
    [
        (key & mask) as i64,
        ((key >> 20) & mask) as i64,
        (key >> 40) as i64,
    ]
}

/// The colour field of one brick: vertices `bB − 1 ..= bB + B + 1` along each axis.
///
/// Values are f32 (relative precision 1e-7 on a field of order 1, far below anything the surface
/// resolves); the squared distances are computed in f64 in global grid coordinates and rounded
/// once, so every brick computes the same term for the same particle and vertex.
pub struct BrickField {
    /// Vertices per axis (`B + 3`).
    pub side: usize,
    pub values: Vec<f32>,
    /// Global index of local vertex 0 (the ghost vertex `bB − 1`).
    pub first: [i64; 3],
    /// Scratch: `(I − g_x)²` over a particle's whole x range.
    dx2: Vec<f32>,
}

impl BrickField {
    pub fn new(brick: i64) -> Self {
        let side = brick as usize + 3;
        BrickField {
            side,
            values: vec![0.0; side * side * side],
            first: [0; 3],
            dx2: Vec::new(),
        }
    }

    #[inline]
    pub fn index(&self, local: [usize; 3]) -> usize {
        (local[2] * self.side + local[1]) * self.side + local[0]
    }

    /// Field at local vertex (0-based, including the ghost layer).
    #[inline]
    pub fn at(&self, local: [usize; 3]) -> f64 {
        self.values[self.index(local)] as f64
    }

    /// Fills the field of brick `b` from the particles `members` (indices into `grid_positions`,
    /// ascending).
    pub fn splat(
        &mut self,
        grid: &Grid,
        b: [i64; 3],
        members: &[u32],
        grid_positions: &[[f64; 3]],
    ) {
        self.values.fill(0.0);
        self.first = [0, 1, 2].map(|k| b[k] * grid.brick - 1);
        let first = self.first;
        let last = first.map(|f| f + self.side as i64 - 1);
        let h2 = grid.support * grid.support;
        let side = self.side;
        for &particle in members {
            let g = grid_positions[particle as usize];
            // The particle's whole x range in the brick, used for every row rather than the
            // row's chord: vertices beyond the chord add max(ry − dx², 0) = 0, and a short run
            // of SIMD lanes costs less than the chord's square root and roundings. Each term
            // is computed from the global vertex index, so it does not depend on the brick.
            let (x_lo, x_hi) = clipped(g[0], grid.support, first[0], last[0]);
            if x_lo > x_hi {
                continue;
            }
            self.dx2.clear();
            self.dx2.extend((x_lo..=x_hi).map(|ix| {
                let dx = ix as f64 - g[0];
                (dx * dx) as f32
            }));
            let x_offset = (x_lo - first[0]) as usize;
            let (z0, z1) = clipped(g[2], grid.support, first[2], last[2]);
            for iz in z0..=z1 {
                let dz = iz as f64 - g[2];
                let rz = h2 - dz * dz;
                if rz <= 0.0 {
                    continue;
                }
                let (y0, y1) = clipped(g[1], rz.sqrt(), first[1], last[1]);
                for iy in y0..=y1 {
                    let dy = iy as f64 - g[1];
                    let ry = rz - dy * dy;
                    if ry <= 0.0 {
                        continue;
                    }
                    let ry = ry as f32;
                    let row = ((iz - first[2]) as usize * side + (iy - first[1]) as usize) * side;
                    let start = row + x_offset;
                    let cells = &mut self.values[start..start + self.dx2.len()];
                    for (value, &d2) in cells.iter_mut().zip(&self.dx2) {
                        let t = (ry - d2).max(0.0);
                        *value += t * t * t;
                    }
                }
            }
        }
    }
}

/// Colour field (unscaled) at a coarse subset of a brick's vertices, every `stride` cells
/// (`stride` divides the brick size), for classifying deep-interior bricks cheaply: a particle
/// touches about `(h / (stride · cell))³ · 4` samples instead of `(h / cell)³ · 4` vertices.
pub struct CoarseField {
    stride: i64,
    side: usize,
    values: Vec<f32>,
}

impl CoarseField {
    pub fn new(brick: i64, stride: i64) -> Self {
        let side = (brick / stride) as usize + 1;
        CoarseField {
            stride,
            side,
            values: vec![0.0; side * side * side],
        }
    }

    /// The smallest and largest sampled values over brick `b`'s closed box (its own vertices
    /// `bB ..= bB + B`).
    pub fn range_over_brick(
        &mut self,
        grid: &Grid,
        b: [i64; 3],
        members: &[u32],
        grid_positions: &[[f64; 3]],
    ) -> (f32, f32) {
        self.values.fill(0.0);
        let base = b.map(|x| x * grid.brick);
        let (k, side) = (self.stride, self.side as i64);
        let h2 = grid.support * grid.support;
        // Sample indices j (global vertex base + j k) within r of g.
        let range = |g: f64, r: f64, base: i64| -> (i64, i64) {
            let lo = ((g - r - base as f64) / k as f64).ceil() as i64;
            let hi = ((g + r - base as f64) / k as f64).floor() as i64;
            (lo.max(0), hi.min(side - 1))
        };
        for &particle in members {
            let g = grid_positions[particle as usize];
            // The particle's whole x range of samples, for every row (as in `BrickField`).
            let (x0, x1) = range(g[0], grid.support, base[0]);
            let (z0, z1) = range(g[2], grid.support, base[2]);
            for jz in z0..=z1 {
                let dz = (base[2] + jz * k) as f64 - g[2];
                let rz = h2 - dz * dz;
                if rz <= 0.0 {
                    continue;
                }
                let (y0, y1) = range(g[1], rz.sqrt(), base[1]);
                for jy in y0..=y1 {
                    let dy = (base[1] + jy * k) as f64 - g[1];
                    let ry = rz - dy * dy;
                    if ry <= 0.0 {
                        continue;
                    }
                    let row = ((jz * side + jy) * side) as usize;
                    for jx in x0..=x1 {
                        let dx = (base[0] + jx * k) as f64 - g[0];
                        let t = (ry - dx * dx).max(0.0);
                        self.values[row + jx as usize] += (t * t * t) as f32;
                    }
                }
            }
        }
        self.values
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }
}

/// Integer vertex range `[ceil(g − r), floor(g + r)]` cut to `[first, last]` (computed in global
/// coordinates, so that every brick agrees on which vertices a particle reaches).
#[inline]
fn clipped(g: f64, r: f64, first: i64, last: i64) -> (i64, i64) {
    let lo = ((g - r).ceil() as i64).max(first);
    let hi = ((g + r).floor() as i64).min(last);
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_integral_integrates_to_one() {
        // Midpoint rule with 20 000 intervals on a degree-8 polynomial: error far below 1e-8.
        let h = 0.3;
        let n = 20_000;
        let dz = 2.0 * h / n as f64;
        let total: f64 = (0..n)
            .map(|i| poly6_plane_integral(-h + (i as f64 + 0.5) * dz, h) * dz)
            .sum();
        assert!((total - 1.0).abs() < 1e-8, "{total}");
    }

    #[test]
    fn plane_integral_matches_direct_lattice_sum() {
        // A fine lateral quadrature of the kernel (an independent computation): a 2-D midpoint
        // rule at 1/400 of h, accurate to ~1e-5 relative for this smooth integrand.
        let (h, d) = (1.0f64, 0.37f64);
        let n = 800;
        let step = 2.0 * h / n as f64;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let x = -h + (i as f64 + 0.5) * step;
                let y = -h + (j as f64 + 0.5) * step;
                let r2 = x * x + y * y + d * d;
                if r2 < h * h {
                    sum += 315.0 / (64.0 * PI * h.powi(9)) * (h * h - r2).powi(3) * step * step;
                }
            }
        }
        let exact = poly6_plane_integral(d, h);
        assert!((sum - exact).abs() < 1e-4 * exact, "{sum} vs {exact}");
    }

    #[test]
    fn iso_level_is_about_half_the_interior_value() {
        let (s, h) = (0.1, 0.2);
        let iso = flat_face_iso_level(s, h, s * s * s);
        // Interior: layers at distances k s from the evaluation point.
        let interior: f64 = (-3i32..=3)
            .map(|k| poly6_plane_integral(k as f64 * s, h) * s)
            .sum();
        assert!((iso - 0.4978).abs() < 1e-3, "{iso}");
        assert!((interior - 1.004).abs() < 1e-3, "{interior}");
    }

    #[test]
    fn brick_field_matches_direct_kernel_sums() {
        // Random particles around brick (1, 1, 1); the brick's values (scaled) against the
        // poly6 sum computed directly in metres: equal to f32 precision (1e-6 relative).
        let grid = Grid {
            origin: Vec3::new(-0.3, 0.2, 0.1),
            cell: 0.05,
            support: 4.0,
            brick: 16,
        };
        let h = grid.support * grid.cell;
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        // About 40 particles per support ball, over cells 10..40 (the brick spans 15..=34).
        let positions: Vec<Vec3> = (0..4000)
            .map(|_| {
                grid.origin
                    + (Vec3::repeat(10.0) + Vec3::new(next(), next(), next()) * 30.0) * grid.cell
            })
            .collect();
        let grid_positions: Vec<[f64; 3]> = positions.iter().map(|p| grid.to_grid(p)).collect();
        let members: Vec<u32> = (0..positions.len() as u32).collect();
        let mut field = BrickField::new(grid.brick);
        field.splat(&grid, [1, 1, 1], &members, &grid_positions);
        let volume = 1e-3;
        let scale = FieldScale::new(volume, h, grid.cell).factor;
        let w = |r2: f64| 315.0 / (64.0 * PI * h.powi(9)) * (h * h - r2).max(0.0).powi(3);
        for (i, j, k) in [(0, 0, 0), (1, 2, 3), (9, 17, 4), (18, 18, 18), (5, 11, 13)] {
            let global = [i, j, k].map(|x| x as i64 + field.first[0]);
            let x = grid.origin
                + Vec3::new(global[0] as f64, global[1] as f64, global[2] as f64) * grid.cell;
            let direct: f64 = positions
                .iter()
                .map(|p| volume * w((x - p).norm_squared()))
                .sum();
            let ours = field.at([i, j, k]) * scale;
            assert!(
                (ours - direct).abs() <= 1e-6 * direct.max(1e-3),
                "({i},{j},{k}): {ours} vs {direct}"
            );
        }
    }

    #[test]
    fn brick_keys_round_trip() {
        for b in [[0, 0, 0], [1, 2, 3], [65_535, 3, 65_535]] {
            assert_eq!(brick_coords(brick_key(b)), b);
        }
    }
}

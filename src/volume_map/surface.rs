//! The boundary fields of [`super::fields`] at one point, exactly, from the faces of the mesh
//! near it: the volume integrals over the solid turned into integrals over its surface.
//!
//! Why: the fields are integrals of the kernels over `solid ∩ ball(x, h)`, a region bounded by
//! triangles and by the sphere. A volume quadrature of a discontinuous indicator converges at
//! first order; the divergence theorem moves each integral onto the triangles, where it reduces
//! to one-dimensional integrals of smooth functions (Gauss–Legendre, 10 points) and closed forms.
//!
//! For a radial kernel `f` with `C = ∫₀ʰ f(s) s² ds` and `ψ(r) = ∫ᵣʰ f(s) s² ds`, the field
//! `F(y) = (C − ψ(r)) r̂ / r²` (`r = |y − x|`) has divergence `f` and is `C r̂ / r²` beyond `h`,
//! so
//! `∫_S f = 4πC w(x) + Σ_faces z₀ ∫dφ [Ψ(r_max(φ)) − Ψ(|z₀|)]`, with `w` the winding number of
//! `x`, `z₀` the height of `x` above the face's plane, `Ψ' = ψ / r²`, and `φ, ρ` polar
//! coordinates in the plane around the foot point of `x` (`r² = ρ² + z₀²`, `r_max` where the
//! face or the ball ends). `Ψ` is `−C/r` plus a polynomial: the `−C/r` part integrates to the
//! solid angle of the face's part inside the ball (Van Oosterom & Strackee 1983 where the face
//! ends first, a plain angle where the sphere does), the polynomial part by quadrature. The
//! vector and tensor fields come from `∫_S ∇ₓK(x − y) dy = −∮ K n dA` and
//! `∫_S u_i ∂ⱼK = ∮ u_i K n_j dA − δᵢⱼ ∫_S K`; their radial integrals are closed forms.
//!
//! Each face is split into the triangles (foot point, edge): along an edge the integrands are
//! smooth functions of the edge parameter once the sphere's crossings are split out, so the
//! quadrature is accurate even for a point close to the face (tests: 1e-10 against the
//! half-space closed forms, 1e-5 against a volume quadrature of a box's corner).
//!
//! Exact for a closed (or closure-completed) surface; where the surface has holes the winding
//! number is fractional and the result is the integral weighted by it. What it does not do:
//! find the faces near `x` or the winding number (the volume map's build does), or anything
//! fast enough for a simulation step (about a microsecond per face).

use super::fields::WallFields;
use crate::geometry::Vec3;
use std::f64::consts::PI;

/// Gauss–Legendre nodes and weights on [−1, 1], 10 points.
const GAUSS: [(f64, f64); 10] = [
    (-0.973_906_528_517_171_7, 0.066_671_344_308_688_1),
    (-0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (-0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (-0.433_395_394_129_247_2, 0.269_266_719_309_996_4),
    (-0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (0.433_395_394_129_247_2, 0.269_266_719_309_996_4),
    (0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (0.973_906_528_517_171_7, 0.066_671_344_308_688_1),
];

/// Kernel constants with `h = 1` (lengths are scaled by `h` inside this module).
const POLY6: f64 = 315.0 / (64.0 * PI);
const SPIKY: f64 = 15.0 / PI;
const VISCOSITY: f64 = 45.0 / PI;
/// `C` of each radial kernel (poly6, spiky, viscosity Laplacian), `h = 1`.
const C_POLY6: f64 = 1.0 / (4.0 * PI);
const C_SPIKY: f64 = 1.0 / (4.0 * PI);
const C_VISCOSITY: f64 = VISCOSITY / 12.0;

/// The polynomial parts of `Ψ` (poly6, spiky, viscosity), `h = 1`.
#[inline]
fn psi_regular(r: f64) -> [f64; 3] {
    let r2 = r * r;
    let poly6 = -POLY6 * r2 * (1.0 / 6.0 + r2 * (-3.0 / 20.0 + r2 * (1.0 / 14.0 - r2 / 72.0)));
    let spiky = -SPIKY * r2 * (1.0 / 6.0 + r * (-0.25 + r * (0.15 - r / 30.0)));
    let viscosity = -VISCOSITY * r2 * (1.0 / 6.0 - r / 12.0);
    [poly6, spiky, viscosity]
}

/// `Q(r) = ∫ K_spiky(r) r dr`, `h = 1`.
#[inline]
fn q_spiky(r: f64) -> f64 {
    let r2 = r * r;
    SPIKY * r2 * (0.5 + r * (-1.0 + r * (0.75 - r / 5.0)))
}

/// `∫₀^ρ t² (t² + a²)^{k/2} dt` for k = 1 and 3, closed form, with a series where `ρ ≪ a`
/// (the closed form cancels there).
fn moments_13(rho: f64, a: f64) -> (f64, f64) {
    if rho <= 0.0 {
        return (0.0, 0.0);
    }
    if a > 5.0 * rho {
        // a^k Σ_j binom(k/2, j) ρ^{2j+3} / ((2j+3) a^{2j}), u = ρ²/a² < 0.04.
        let u = rho * rho / (a * a);
        let series = |half: f64| {
            let (mut term, mut coefficient, mut sum) = (1.0, 1.0, 0.0);
            for j in 0..12 {
                sum += coefficient * term / (2 * j + 3) as f64;
                coefficient *= (half - j as f64) / (j + 1) as f64;
                term *= u;
            }
            sum * rho.powi(3)
        };
        return (a * series(0.5), a.powi(3) * series(1.5));
    }
    let r = (rho * rho + a * a).sqrt();
    // asinh(ρ/a) = ln((ρ + r)/a), from the r at hand: std's asinh recomputes it through hypot
    // and ln_1p, a fifth of a volume map's build. Here ρ/a ≥ 0.2 (the series covers the rest),
    // so the argument of ln is at least 1.2 and the two agree to a few ulps.
    let asinh = if a > 0.0 { ((rho + r) / a).ln() } else { 0.0 };
    let a2 = a * a;
    let a4 = a2 * a2;
    let i1 = rho * r * (a2 + 2.0 * rho * rho) / 8.0 - a4 * asinh / 8.0;
    let i3 = rho * r * (3.0 * a4 + 14.0 * a2 * rho * rho + 8.0 * rho.powi(4)) / 48.0
        - a4 * a2 * asinh / 16.0;
    (i1, i3)
}

/// `∫₀^ρ K_spiky(√(t² + a²)) t² dt`, `h = 1`, for `ρ² + a² ≤ 1`.
fn in_plane_radial(rho: f64, a: f64) -> f64 {
    let (i1, i3) = moments_13(rho, a);
    let rho3 = rho.powi(3);
    let i0 = rho3 / 3.0;
    let i2 = rho3 * (a * a / 3.0 + rho * rho / 5.0);
    SPIKY * (i0 - 3.0 * i1 + 3.0 * i2 - i3)
}

/// Signed solid angle of triangle `p1 p2 p3` seen from the origin (Van Oosterom & Strackee):
/// positive when the origin is behind the triangle's counter-clockwise normal.
fn solid_angle(p1: &Vec3, p2: &Vec3, p3: &Vec3) -> f64 {
    let (r1, r2, r3) = (p1.norm(), p2.norm(), p3.norm());
    let numerator = p1.dot(&p2.cross(p3));
    let denominator = r1 * r2 * r3 + p1.dot(p2) * r3 + p1.dot(p3) * r2 + p2.dot(p3) * r1;
    2.0 * numerator.atan2(denominator)
}

#[inline]
fn cross2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// What one face contributes (h = 1, point at the origin).
#[derive(Default)]
struct FaceSums {
    /// Ψ-type integrals (poly6, spiky, viscosity), polynomial parts.
    psi: [f64; 3],
    /// The `−C/r` part's geometric factor (an angle: multiplied by each kernel's `C`).
    singular: f64,
    /// `∫ K_spiky dA` over the face inside the ball.
    q: f64,
    /// `∫ ρ e K_spiky dA`, in the plane's 2-D basis.
    in_plane: [f64; 2],
}

/// Adds the contribution of the polar triangle (foot point, `a`, `b`) of a face, `a` and `b`
/// in the plane's 2-D basis around the foot point; `z0` the point's height above the plane.
fn edge(sums: &mut FaceSums, a: [f64; 2], b: [f64; 2], z0: f64, basis: &[Vec3; 3]) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let cr = cross2(a, d);
    if cr == 0.0 {
        return;
    }
    let abs_z = z0.abs();
    let r0_sq = (1.0 - z0 * z0).max(0.0);
    let at = |s: f64| [a[0] + s * d[0], a[1] + s * d[1]];
    // Where the edge is inside the disc of radius R0 (the ball's cut of the plane).
    let qa = d[0] * d[0] + d[1] * d[1];
    let qb = 2.0 * (a[0] * d[0] + a[1] * d[1]);
    let qc = a[0] * a[0] + a[1] * a[1] - r0_sq;
    let disc = qb * qb - 4.0 * qa * qc;
    let (mut lo, mut hi) = (1.0, 0.0);
    if disc > 0.0 && qa > 0.0 {
        let root = disc.sqrt();
        lo = ((-qb - root) / (2.0 * qa)).max(0.0);
        hi = ((-qb + root) / (2.0 * qa)).min(1.0);
    }
    let psi_edge = psi_regular(abs_z);
    let q_edge = q_spiky(abs_z);
    let clipped = |s0: f64, s1: f64, sums: &mut FaceSums| {
        let (u, v) = (at(s0), at(s1));
        let dphi = cross2(u, v).atan2(u[0] * v[0] + u[1] * v[1]);
        if dphi == 0.0 {
            return;
        }
        let psi_end = psi_regular(1.0);
        for k in 0..3 {
            sums.psi[k] += z0 * (psi_end[k] - psi_edge[k]) * dphi;
        }
        sums.singular += (z0.signum() * (z0 != 0.0) as u8 as f64 - z0) * dphi;
        sums.q += (q_spiky(1.0) - q_edge) * dphi;
        // Lengths of order 1 (h = 1): no overflow for `hypot` to guard, at a third of its cost.
        let (nu, nv) = (
            (u[0] * u[0] + u[1] * u[1]).sqrt(),
            (v[0] * v[0] + v[1] * v[1]).sqrt(),
        );
        let radial = in_plane_radial(r0_sq.sqrt(), abs_z);
        sums.in_plane[0] += radial * (v[1] / nv - u[1] / nu);
        sums.in_plane[1] += radial * (u[0] / nu - v[0] / nv);
    };
    if lo >= hi {
        clipped(0.0, 1.0, sums);
        return;
    }
    if lo > 0.0 {
        clipped(0.0, lo, sums);
    }
    if hi < 1.0 {
        clipped(hi, 1.0, sums);
    }
    // The part of the edge inside the disc: quadrature in the edge parameter.
    let half = 0.5 * (hi - lo);
    let mid = 0.5 * (hi + lo);
    for (node, weight) in GAUSS {
        let p = at(mid + half * node);
        let rho_sq = p[0] * p[0] + p[1] * p[1];
        if rho_sq == 0.0 {
            continue;
        }
        let rho = rho_sq.sqrt();
        let r_max = (rho_sq + z0 * z0).sqrt().min(1.0);
        // dφ = cross(a, d) ds / ρ².
        let w = weight * half * cr / rho_sq;
        let psi = psi_regular(r_max);
        for k in 0..3 {
            sums.psi[k] += z0 * (psi[k] - psi_edge[k]) * w;
        }
        sums.q += (q_spiky(r_max) - q_edge) * w;
        let radial = in_plane_radial(rho, abs_z) / rho;
        sums.in_plane[0] += radial * p[0] * w;
        sums.in_plane[1] += radial * p[1] * w;
    }
    // The −C/r part over the polar triangle (foot, P(lo), P(hi)): minus its solid angle.
    let to3 = |p: [f64; 2]| basis[0] * p[0] + basis[1] * p[1] - basis[2] * z0;
    let foot = -basis[2] * z0;
    sums.singular -= solid_angle(&foot, &to3(at(lo)), &to3(at(hi)));
}

/// The fields at `x` of the solid bounded by `faces` (counter-clockwise seen from outside),
/// given the winding number `winding` of `x` (1 inside a closed solid, 0 outside), for support
/// radius `h`. Faces farther than `h` from `x` contribute nothing and may be left out.
pub fn fields_from_faces<'a>(
    x: &Vec3,
    winding: f64,
    faces: impl IntoIterator<Item = &'a [Vec3; 3]>,
    h: f64,
) -> WallFields {
    fields_from_faces_skipping(x, winding, faces.into_iter().map(|f| (f, [false; 3])), h)
}

/// [`fields_from_faces`] with, per face, edges to leave out: an edge shared with a coplanar
/// neighbour that is also in the list contributes equal and opposite amounts to the two faces,
/// so both may skip it (the tiles of a ground plane then cost only their outer edges).
pub fn fields_from_faces_skipping<'a>(
    x: &Vec3,
    winding: f64,
    faces: impl IntoIterator<Item = (&'a [Vec3; 3], [bool; 3])>,
    h: f64,
) -> WallFields {
    let inv_h = 1.0 / h;
    let mut psi = [0.0; 3];
    let mut singular = 0.0;
    let mut gradient = Vec3::zeros();
    // Σ_f (∫ u K dA) ⊗ n_f, row-major.
    let mut flux = [[0.0; 3]; 3];
    for (face, skip) in faces {
        let [a, b, c] = face.map(|v| (v - x) * inv_h);
        let normal = (b - a).cross(&(c - a));
        let length = normal.norm();
        if length == 0.0 {
            continue;
        }
        let n = normal / length;
        let z0 = -n.dot(&a);
        if z0.abs() >= 1.0 {
            continue;
        }
        let foot = -n * z0;
        let e1 = (b - a).normalize();
        let e2 = n.cross(&e1);
        let basis = [e1, e2, n];
        let flat = |v: &Vec3| [(v - foot).dot(&e1), (v - foot).dot(&e2)];
        let corners = [flat(&a), flat(&b), flat(&c)];
        // A face whose box misses the ball contributes nothing (its polar pieces cancel), but a
        // face with skipped edges must be kept: its coplanar neighbour counts on it.
        let lower = a.inf(&b.inf(&c));
        let upper = a.sup(&b.sup(&c));
        let gap = lower.sup(&(-upper)).sup(&Vec3::zeros());
        if skip == [false; 3] && gap.norm_squared() >= 1.0 {
            continue;
        }
        let mut sums = FaceSums::default();
        for k in 0..3 {
            if !skip[k] {
                edge(&mut sums, corners[k], corners[(k + 1) % 3], z0, &basis);
            }
        }
        for (total, part) in psi.iter_mut().zip(sums.psi) {
            *total += part;
        }
        singular += sums.singular;
        gradient -= n * sums.q;
        let along = -n * (z0 * sums.q) + e1 * sums.in_plane[0] + e2 * sums.in_plane[1];
        for i in 0..3 {
            for j in 0..3 {
                flux[i][j] += along[i] * n[j];
            }
        }
    }
    let volume = winding + psi[0] + C_POLY6 * singular;
    let spiky_volume = winding + psi[1] + C_SPIKY * singular;
    let viscous = 4.0 * PI * C_VISCOSITY * winding + psi[2] + C_VISCOSITY * singular;
    let m = |i: usize, j: usize| {
        let delta = if i == j { spiky_volume } else { 0.0 };
        delta - 0.5 * (flux[i][j] + flux[j][i])
    };
    WallFields {
        volume,
        gradient: gradient * inv_h,
        moment: [m(0, 0), m(1, 1), m(2, 2), m(0, 1), m(0, 2), m(1, 2)],
        viscous: viscous * inv_h * inv_h,
    }
}

#[cfg(test)]
mod tests {
    use super::super::fields::half_space;
    use super::*;
    use crate::kernels::Kernels;

    fn square(half: f64, z: f64) -> Vec<[Vec3; 3]> {
        let p = |x: f64, y: f64| Vec3::new(x, y, z);
        vec![
            [p(-half, -half), p(half, -half), p(half, half)],
            [p(-half, -half), p(half, half), p(-half, half)],
        ]
    }

    fn close(a: &WallFields, b: &WallFields, tol: f64) -> bool {
        a.to_array()
            .iter()
            .zip(b.to_array())
            .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
    }

    /// A large square below the point is a half-space within the ball: the surface integrals
    /// must give the closed forms. Tolerance 1e-10: the only approximations are the 10-point
    /// Gauss rule on smooth integrands and rounding.
    #[test]
    fn a_plane_gives_the_half_space_closed_forms() {
        let h = 0.8;
        let faces = square(50.0, 0.0);
        for &(x, y, z) in &[
            (0.0, 0.0, 0.3),
            (0.13, -0.07, 0.05),
            (1.0, 2.0, 0.79),
            (0.0, 0.0, 1e-7),
            (0.2, 0.1, -0.25),
            (0.0, 0.0, -0.7),
        ] {
            let point = Vec3::new(x, y, z);
            let winding = if z < 0.0 { 1.0 } else { 0.0 };
            let exact = fields_from_faces(&point, winding, &faces, h);
            let closed = half_space(z, &Vec3::z(), h);
            assert!(
                close(&exact, &closed, 1e-10),
                "{point:?}: {exact:?} vs {closed:?}"
            );
        }
    }

    /// The point's foot on the plane exactly on the shared diagonal of the two triangles, or on
    /// a vertex: the polar triangles of zero area drop out and the sum is unchanged.
    #[test]
    fn a_foot_point_on_an_edge_or_a_vertex() {
        let h = 1.0;
        let faces = square(3.0, 0.0);
        for point in [Vec3::new(0.5, 0.5, 0.4), Vec3::new(0.0, 0.0, 0.2)] {
            let exact = fields_from_faces(&point, 0.0, &faces, h);
            let closed = half_space(point.z, &Vec3::z(), h);
            assert!(close(&exact, &closed, 1e-10), "{exact:?} vs {closed:?}");
        }
    }

    /// The cube [0, 2]³ (outward faces), near its corner at the origin: against a direct
    /// volume quadrature of the four integrals over the ball's part inside the cube. The
    /// quadrature (midpoint rule, 160 steps in r, 240 × 480 directions, the inside test exact)
    /// is good to about 1e-4 of each field's scale (first order where the cube's faces cut its
    /// cells), hence the tolerance 1e-3 relative to the field's largest value.
    #[test]
    fn a_cube_corner_against_a_volume_quadrature() {
        let h = 1.0;
        let mesh = crate::mesh::generate::box_mesh(Vec3::zeros(), Vec3::repeat(2.0), 1);
        let faces: Vec<[Vec3; 3]> = (0..mesh.triangles.len())
            .map(|f| mesh.triangle(crate::geometry::FaceId(f as u32)))
            .collect();
        let k = Kernels::new(h);
        let inside = |p: &Vec3| (0..3).all(|a| p[a] > 0.0 && p[a] < 2.0);
        for point in [
            Vec3::new(0.3, 0.4, 0.25),
            Vec3::new(-0.2, 0.3, 0.35),
            Vec3::new(-0.3, -0.25, 0.2),
            Vec3::new(0.5, 1.0, -0.3),
        ] {
            let winding = if inside(&point) { 1.0 } else { 0.0 };
            let exact = fields_from_faces(&point, winding, &faces, h);
            let (nr, nt, np) = (160, 240, 480);
            let mut q = [0.0; 11];
            for i in 0..nr {
                let r = (i as f64 + 0.5) / nr as f64 * h;
                for j in 0..nt {
                    let t = (j as f64 + 0.5) / nt as f64 * PI;
                    for l in 0..np {
                        let p = (l as f64 + 0.5) / np as f64 * 2.0 * PI;
                        let dir = Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
                        let y = point + dir * r;
                        if !inside(&y) {
                            continue;
                        }
                        let dv = r
                            * r
                            * t.sin()
                            * (h / nr as f64)
                            * (PI / nt as f64)
                            * (2.0 * PI / np as f64);
                        let slope = k.spiky_gradient_factor(r) * r;
                        q[0] += k.poly6(r * r) * dv;
                        for a in 0..3 {
                            q[1 + a] += -slope * dir[a] * dv;
                        }
                        let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
                        for (m, (a, b)) in pairs.into_iter().enumerate() {
                            q[4 + m] += -slope * r * dir[a] * dir[b] * dv;
                        }
                        q[10] += k.viscosity_laplacian(r) * dv;
                    }
                }
            }
            let e = exact.to_array();
            let scales = [1.0, 1.5, 1.5, 1.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 15.0];
            for f in 0..11 {
                assert!(
                    (e[f] - q[f]).abs() < 1e-3 * scales[f],
                    "{point:?} field {f}: surface {} vs quadrature {}",
                    e[f],
                    q[f]
                );
            }
        }
    }
}

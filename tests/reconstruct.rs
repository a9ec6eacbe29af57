//! The water surface by marching cubes: geometry against analytic shapes, topology, fitting onto
//! a model, determinism, and PLY read back by trimesh.
mod common;

use floodsph::geometry::{FaceId, SurfaceField, SurfaceQuery, Vec3};
use floodsph::reconstruct::{reconstruct_surface, ReconstructionParameters};
use floodsph::surface_mesh::SurfaceMesh;
use std::collections::HashMap;

const SPACING: f64 = 0.1;
const SUPPORT: f64 = 0.2;

/// Cell-centred lattice points `offset + (i + ½) s` for which `keep` holds, in a cube of side
/// `2 · extent` around the origin.
fn lattice(extent: f64, offset: Vec3, keep: impl Fn(&Vec3) -> bool) -> Vec<Vec3> {
    let n = (extent / SPACING).ceil() as i64 + 1;
    let mut points = Vec::new();
    for k in -n..n {
        for j in -n..n {
            for i in -n..n {
                let p =
                    offset + Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * SPACING;
                if keep(&p) {
                    points.push(p);
                }
            }
        }
    }
    points
}

fn position(mesh: &SurfaceMesh, v: u32) -> Vec3 {
    let p = mesh.positions[v as usize];
    Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Closed and edge-manifold: every undirected edge is used by exactly two triangles, once in each
/// direction (consistent orientation); returns the Euler characteristic V − E + F.
fn closed_manifold_euler(mesh: &SurfaceMesh) -> Result<i64, String> {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(format!("triangle {t:?} repeats a vertex"));
        }
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &directed {
        if n != 1 {
            return Err(format!("directed edge {a}->{b} used {n} times"));
        }
        if !directed.contains_key(&(b, a)) {
            return Err(format!("edge {a}-{b} has one triangle (boundary)"));
        }
    }
    let edges = directed.len() as i64 / 2;
    let used: std::collections::HashSet<u32> = mesh.triangles.iter().flatten().copied().collect();
    if used.len() != mesh.positions.len() {
        return Err(format!(
            "{} of {} vertices unused",
            mesh.positions.len() - used.len(),
            mesh.positions.len()
        ));
    }
    Ok(mesh.positions.len() as i64 - edges + mesh.triangles.len() as i64)
}

/// Enclosed volume by the divergence theorem, `Σ a · (b × c) / 6` (positive for outward winding).
fn enclosed_volume(mesh: &SurfaceMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| position(mesh, v));
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

fn min_triangle_area(mesh: &SurfaceMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| position(mesh, v));
            (b - a).cross(&(c - a)).norm() / 2.0
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn sphere_is_round_closed_and_has_the_right_volume() {
    let radius = 1.0;
    let centre = Vec3::new(0.013, -0.021, 0.034);
    // The lattice is offset from the centre so that no symmetry hides an error.
    let particles = lattice(radius + SPACING, Vec3::zeros(), |p| {
        (p - centre).norm() < radius
    });
    let params = ReconstructionParameters::new(SPACING, SUPPORT);
    let (mesh, stats) = reconstruct_surface(&particles, &params, None).unwrap();
    assert!(stats.triangles > 1000);
    let errors: Vec<f64> = mesh
        .positions
        .iter()
        .enumerate()
        .map(|(v, _)| (position(&mesh, v as u32) - centre).norm() - radius)
        .collect();
    let max = errors.iter().fold(0f64, |m, e| m.max(e.abs()));
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let volume = enclosed_volume(&mesh);
    let exact = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let lattice_volume = particles.len() as f64 * SPACING.powi(3);
    eprintln!(
        "sphere: {} particles, {} vertices, radial error max {max:.4} rms {rms:.4} mean {mean:.4} m; \
         volume {volume:.5} exact {exact:.5} lattice {lattice_volume:.5}; min area {:e}",
        particles.len(),
        mesh.positions.len(),
        min_triangle_area(&mesh)
    );
    // Curvature: on a ball the flat-face iso-level sits inside the true radius by
    // delta = h^2 / (10 R) to leading order (the kernel mass between the tangent plane and the
    // sphere, (1/2R) * integral of rho^2 W over the plane = 315 h / (2560 R), divided by the
    // field's slope at the face P(0) = 315 / (256 h)).
    let delta = SUPPORT * SUPPORT / (10.0 * radius);
    // Max: the particles' cubes (the fluid they stand for) fill the lattice points inside R, so
    // their union lies between the balls of radius R -/+ sqrt(3) s / 2 (half a cube diagonal);
    // the colour field is monotone in the set it smooths, so the surface lies between those two
    // balls' iso-surfaces, shifted by delta. (Measured: 0.036 m.)
    assert!(
        max < 3f64.sqrt() / 2.0 * SPACING + delta,
        "max radial error {max}"
    );
    // RMS: an error spread uniformly over the staircase band [-s/2, s/2] has RMS s / sqrt(12);
    // the smoothing over h = 2 s can only reduce it. (Measured: 0.011 m.)
    assert!(rms < SPACING / 12f64.sqrt(), "rms radial error {rms}");
    // Mean: the curvature shift, within a tenth of a spacing for the lattice's irregularity.
    // (Measured: -0.0034 m, delta = 0.004 m.)
    assert!(
        (mean + delta).abs() < 0.1 * SPACING,
        "mean radial error {mean}"
    );
    // Volume: the particles stand for N s^3 of fluid; the surface shrinks it by the curvature
    // shift, (1 - delta/R)^3. The prediction is first order in (h/R)^2; the next order and the
    // staircase average are well below 0.5 % here (measured agreement: 0.003 %).
    let predicted = lattice_volume * (1.0 - delta / radius).powi(3);
    assert!(
        (volume / predicted - 1.0).abs() < 0.005,
        "volume {volume} vs predicted {predicted}"
    );
    // Against the ball itself: the lattice's count error |N s^3 / V - 1| (0.12 % here) plus the
    // curvature shrinkage 3 delta / R (1.2 %) plus the 0.5 % above. (Measured: -1.07 %.)
    let bound = (lattice_volume / exact - 1.0).abs() + 3.0 * delta / radius + 0.005;
    assert!(
        (volume / exact - 1.0).abs() < bound,
        "volume {volume} vs exact {exact}"
    );
    // Triangles are never degenerate (crossings stay 1e-3 cells from grid corners).
    assert!(min_triangle_area(&mesh) > 0.0);
    assert_eq!(stats.merged_vertices + stats.dropped_triangles, 0);
    // Orientation: the winding (outward by the positive volume above) agrees with the vertex
    // normals (-grad c) on every triangle, and the normals point away from the centre.
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| position(&mesh, v));
        let face = (b - a).cross(&(c - a));
        let normals = t.iter().fold(Vec3::zeros(), |s, &v| {
            let n = mesh.normals[v as usize];
            s + Vec3::new(n[0] as f64, n[1] as f64, n[2] as f64)
        });
        assert!(
            face.dot(&normals) > 0.0,
            "triangle {t:?} wound against its normals"
        );
        assert!(normals.dot(&(a - centre)) > 0.0);
    }
    for n in &mesh.normals {
        let length = Vec3::new(n[0] as f64, n[1] as f64, n[2] as f64).norm();
        assert!((length - 1.0).abs() < 1e-6, "normal of length {length}");
    }
    assert_eq!(closed_manifold_euler(&mesh), Ok(2));
}

/// Vertices of a block's face region: for each vertex farther than `margin` from every edge of
/// the block `[lo, hi]`, its distance to the nearest face plane. Returns the largest.
fn block_face_error(mesh: &SurfaceMesh, lo: Vec3, hi: Vec3, margin: f64) -> (f64, usize) {
    let mut worst = 0f64;
    let mut counted = 0;
    for v in 0..mesh.positions.len() {
        let p = position(mesh, v as u32);
        // Distance to each face plane; the nearest face is the one the vertex belongs to.
        let mut distances: Vec<(f64, usize)> = (0..3)
            .flat_map(|k| [((p[k] - lo[k]).abs(), k), ((p[k] - hi[k]).abs(), k)])
            .collect();
        distances.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (d, axis) = distances[0];
        // Away from edges: the other two coordinates are inside the face by `margin`.
        let inside = (0..3)
            .filter(|&k| k != axis)
            .all(|k| p[k] > lo[k] + margin && p[k] < hi[k] - margin);
        if inside {
            worst = worst.max(d);
            counted += 1;
        }
    }
    (worst, counted)
}

/// Colour field of the half-space lattice `z < 0` (layers at `-(k + 1/2) s`), by direct summation
/// of the poly6 kernel: independent of the library's bricks.
fn half_space_field(x: f64, y: f64, z: f64) -> f64 {
    let c = 315.0 / (64.0 * std::f64::consts::PI * SUPPORT.powi(9));
    let mut sum = 0.0;
    for k in 0..4 {
        for j in -4..4 {
            for i in -4..4 {
                let d = Vec3::new(
                    x - (i as f64 + 0.5) * SPACING,
                    y - (j as f64 + 0.5) * SPACING,
                    z + (k as f64 + 0.5) * SPACING,
                );
                let r2 = d.norm_squared();
                if r2 < SUPPORT * SUPPORT {
                    sum += SPACING.powi(3) * c * (SUPPORT * SUPPORT - r2).powi(3);
                }
            }
        }
    }
    sum
}

/// How far from a flat face marching cubes may put it: the lattice ripple (the exact iso-surface
/// of the half-space lattice field, found by bisection, wanders around the face because the
/// iso-level is the field's *lateral average*) plus linear interpolation along a cell edge,
/// `cell^2 / 8 * max|c''| / min|c'|` near the face.
fn flat_face_bound(iso: f64, cell: f64) -> f64 {
    let (mut ripple, mut curvature, mut slope) = (0f64, 0f64, f64::INFINITY);
    let n = 12;
    for a in 0..n {
        for b in 0..n {
            let (x, y) = (a as f64 / n as f64 * SPACING, b as f64 / n as f64 * SPACING);
            let (mut lo, mut hi) = (-SPACING / 2.0, SPACING / 2.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if half_space_field(x, y, mid) > iso {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            ripple = ripple.max(lo.abs());
            let e = 1e-4;
            for step in -4..=4 {
                let z = step as f64 / 4.0 * cell;
                let f = |z| half_space_field(x, y, z);
                slope = slope.min(((f(z + e) - f(z - e)) / (2.0 * e)).abs());
                curvature = curvature.max(((f(z + e) - 2.0 * f(z) + f(z - e)) / (e * e)).abs());
            }
        }
    }
    ripple + cell * cell / 8.0 * curvature / slope
}

#[test]
fn block_at_rest_reconstructs_at_its_true_boundary() {
    let params = ReconstructionParameters::new(SPACING, SUPPORT);
    // + 1e-6 m: rounding to f32 at 1 m (6e-8) with margin.
    let bound = flat_face_bound(params.effective_iso_level(), params.cell_size) + 1e-6;
    // Aligned with the grid (faces on grid planes: corners at the iso-level, the degenerate case)
    // and offset from it.
    for offset in [Vec3::zeros(), Vec3::new(0.0137, 0.0261, 0.0311)] {
        let (lo, hi) = (offset, offset + Vec3::repeat(1.0));
        let particles = lattice(1.2, offset, |p| {
            (0..3).all(|k| p[k] > lo[k] && p[k] < hi[k])
        });
        assert_eq!(particles.len(), 1000);
        let (mesh, stats) = reconstruct_surface(&particles, &params, None).unwrap();
        // Away from edges by h, the kernel sees a half-space: the bound applies.
        let (worst, counted) = block_face_error(&mesh, lo, hi, SUPPORT);
        eprintln!("block offset {offset:?}: face error {worst:.5} m (bound {bound:.5}) over {counted} vertices");
        assert!(counted > 500);
        assert!(worst < bound, "face error {worst} beyond {bound}");
        assert_eq!(closed_manifold_euler(&mesh), Ok(2));
        assert!(min_triangle_area(&mesh) > 0.0);
        assert_eq!(stats.merged_vertices + stats.dropped_triangles, 0);
    }
}

/// The inside of an axis-aligned box as a model: walls all round, fluid side inside
/// (outward normals of the model point into the box).
struct BoxInterior {
    lo: Vec3,
    hi: Vec3,
}

impl SurfaceField for BoxInterior {
    fn query(&self, x: &Vec3) -> Option<SurfaceQuery> {
        let inside = (0..3).all(|k| x[k] >= self.lo[k] && x[k] <= self.hi[k]);
        if inside {
            // Nearest wall plane; the projection onto it lies within that wall.
            let mut best = (f64::INFINITY, 0, 0.0, 1.0);
            for k in 0..3 {
                for (plane, sign) in [(self.lo[k], 1.0), (self.hi[k], -1.0)] {
                    let d = (x[k] - plane).abs();
                    if d < best.0 {
                        best = (d, k, plane, sign);
                    }
                }
            }
            let (d, k, plane, sign) = best;
            let mut closest = *x;
            closest[k] = plane;
            let mut normal = Vec3::zeros();
            normal[k] = sign;
            Some(SurfaceQuery {
                distance: d,
                signed_distance: d,
                normal,
                closest_point: closest,
                face: FaceId(k as u32),
            })
        } else {
            // Behind the walls: the closest point is the clamp onto the box.
            let closest = Vec3::from_fn(|k, _| x[k].clamp(self.lo[k], self.hi[k]));
            let d = (x - closest).norm();
            let normal = (closest - x) / d;
            Some(SurfaceQuery {
                distance: d,
                signed_distance: -d,
                normal,
                closest_point: closest,
                face: FaceId(0),
            })
        }
    }
}

#[test]
fn block_in_a_box_is_fitted_onto_the_walls() {
    let model = BoxInterior {
        lo: Vec3::zeros(),
        hi: Vec3::new(1.0, 1.0, 2.0),
    };
    let particles = lattice(1.2, Vec3::zeros(), |p| {
        p.x > 0.0 && p.x < 1.0 && p.y > 0.0 && p.y < 1.0 && p.z > 0.0 && p.z < 0.5
    });
    let params = ReconstructionParameters::new(SPACING, SUPPORT);
    let (mesh, stats) = reconstruct_surface(&particles, &params, Some(&model)).unwrap();
    let d_s = params.effective_fit_distance();
    let mut on_wall = 0;
    for v in 0..mesh.positions.len() {
        let q = model.query(&position(&mesh, v as u32)).unwrap();
        assert!(
            q.signed_distance > -1e-5,
            "vertex {v} inside the model by {}",
            -q.signed_distance
        );
        assert!(
            q.distance < 1e-5 || q.distance >= d_s - 1e-6,
            "vertex {v} at {} from a wall, not fitted",
            q.distance
        );
        on_wall += (q.distance < 1e-5) as usize;
    }
    eprintln!("box: {stats:?}, {on_wall} on walls");
    assert!(on_wall > mesh.positions.len() / 2);
}

#[test]
fn thread_count_does_not_change_the_mesh() {
    // An irregular cloud (splash-like): deterministic pseudo-random positions.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let particles: Vec<Vec3> = (0..20_000)
        .map(|_| Vec3::new(next() * 2.0, next() * 1.5, next() * next()))
        .collect();
    let params = ReconstructionParameters {
        smoothing_iterations: 2,
        ..ReconstructionParameters::new(SPACING, SUPPORT)
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| reconstruct_surface(&particles, &params, None).unwrap().0)
    };
    let (one, two) = (run(1), run(2));
    assert!(!one.is_empty());
    let bits = |m: &SurfaceMesh| {
        (
            m.positions
                .iter()
                .flatten()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>(),
            m.normals
                .iter()
                .flatten()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>(),
            m.triangles.clone(),
        )
    };
    assert!(
        bits(&one) == bits(&two),
        "1 and 2 threads gave different meshes"
    );
    // A random cloud exercises every ambiguous case: still closed and manifold.
    closed_manifold_euler(&one).unwrap();
}

#[test]
fn no_particles_give_an_empty_mesh() {
    let params = ReconstructionParameters::new(SPACING, SUPPORT);
    let (mesh, stats) = reconstruct_surface(&[], &params, None).unwrap();
    assert!(mesh.is_empty() && mesh.positions.is_empty());
    assert_eq!(stats.triangles, 0);
}

#[test]
fn cavity_inside_a_large_block_is_found_and_interior_is_skipped() {
    // A 4 m block (deep interior bricks exist) with a spherical cavity of radius 0.4 m.
    let centre = Vec3::new(2.3, 1.7, 2.1);
    let cavity = 0.4;
    let particles = lattice(4.2, Vec3::zeros(), |p| {
        (0..3).all(|k| p[k] > 0.0 && p[k] < 4.0) && (p - centre).norm() > cavity
    });
    let params = ReconstructionParameters::new(SPACING, SUPPORT);
    let (mesh, stats) = reconstruct_surface(&particles, &params, None).unwrap();
    assert!(stats.interior_bricks > 0, "{stats:?}");
    // Two closed surfaces (outer box, cavity): Euler characteristic 2 + 2.
    assert_eq!(closed_manifold_euler(&mesh), Ok(4));
    // The cavity's surface: within the sphere-test bound of its radius (see above), facing in.
    let mut cavity_vertices = 0;
    for v in 0..mesh.positions.len() {
        let p = position(&mesh, v as u32);
        if (p - centre).norm() < 1.0 {
            cavity_vertices += 1;
            assert!(
                ((p - centre).norm() - cavity).abs()
                    < 3f64.sqrt() / 2.0 * SPACING + SUPPORT * SUPPORT / (10.0 * cavity)
            );
            let n = mesh.normals[v];
            // The fluid's outward normal on a cavity points towards the cavity's centre.
            assert!(Vec3::new(n[0] as f64, n[1] as f64, n[2] as f64).dot(&(centre - p)) > 0.0);
        }
    }
    assert!(cavity_vertices > 100);
}

#[test]
fn smoothing_keeps_the_sphere_and_fitted_vertices_on_the_walls() {
    let radius = 1.0;
    let particles = lattice(radius + SPACING, Vec3::zeros(), |p| p.norm() < radius);
    let rms = |mesh: &SurfaceMesh| {
        let sum: f64 = (0..mesh.positions.len())
            .map(|v| (position(mesh, v as u32).norm() - radius).powi(2))
            .sum();
        (sum / mesh.positions.len() as f64).sqrt()
    };
    let plain = ReconstructionParameters::new(SPACING, SUPPORT);
    let smooth = ReconstructionParameters {
        smoothing_iterations: 5,
        ..plain.clone()
    };
    let (raw, _) = reconstruct_surface(&particles, &plain, None).unwrap();
    let (smoothed, _) = reconstruct_surface(&particles, &smooth, None).unwrap();
    eprintln!(
        "sphere rms radial error: raw {:.5} m, Taubin x5 {:.5} m",
        rms(&raw),
        rms(&smoothed)
    );
    // Taubin is a low-pass filter: the lattice staircase (the error's high frequencies) is damped,
    // and its lambda/mu pair does not shrink the sphere, so the error can only go down.
    assert!(rms(&smoothed) < rms(&raw));
    assert_eq!(closed_manifold_euler(&smoothed), Ok(2));

    let model = BoxInterior {
        lo: Vec3::zeros(),
        hi: Vec3::new(1.0, 1.0, 2.0),
    };
    let block = lattice(1.2, Vec3::zeros(), |p| {
        p.x > 0.0 && p.x < 1.0 && p.y > 0.0 && p.y < 1.0 && p.z > 0.0 && p.z < 0.5
    });
    let (fitted, _) = reconstruct_surface(&block, &plain, Some(&model)).unwrap();
    let (both, _) = reconstruct_surface(&block, &smooth, Some(&model)).unwrap();
    let on_walls = |mesh: &SurfaceMesh| {
        (0..mesh.positions.len())
            .filter(|&v| model.query(&position(mesh, v as u32)).unwrap().distance < 1e-5)
            .count()
    };
    for v in 0..both.positions.len() {
        assert!(
            model
                .query(&position(&both, v as u32))
                .unwrap()
                .signed_distance
                > -1e-5
        );
    }
    // Fitted vertices are projected back after every step: as many stay on the walls (up to the
    // few that merge when several land on one point).
    assert!(
        on_walls(&both) as f64 > 0.95 * on_walls(&fitted) as f64,
        "{} vs {}",
        on_walls(&both),
        on_walls(&fitted)
    );
}

#[test]
fn bad_parameters_and_positions_are_refused_with_the_field_named() {
    let too_small = ReconstructionParameters::new(SPACING, SPACING);
    let e = reconstruct_surface(&[], &too_small, None)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "support_radius = 0.1: expected more than particle_spacing (2 x spacing is typical)"
    );
    let params = ReconstructionParameters {
        cell_size: -1.0,
        ..ReconstructionParameters::new(SPACING, SUPPORT)
    };
    let e = reconstruct_surface(&[], &params, None)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("cell_size = -1: expected"), "{e}");
    let params = ReconstructionParameters::new(SPACING, SUPPORT);
    let e = reconstruct_surface(
        &[Vec3::zeros(), Vec3::new(f64::NAN, 0.0, 0.0)],
        &params,
        None,
    )
    .unwrap_err()
    .to_string();
    assert_eq!(e, "particle 1: position (NaN, 0, 0) is not finite");
    let e = reconstruct_surface(&[Vec3::zeros(), Vec3::new(1e9, 0.0, 0.0)], &params, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("the particles span 1000000000 m along x"),
        "{e}"
    );
}

#[test]
fn a_one_layer_sheet_and_a_small_droplet_are_kept_closed() {
    // A single layer of particles (field 0.615 on the layer, above the iso-level) and, far from
    // it, a droplet of 2 x 2 x 2 particles: the fringe skip must keep both, each closed.
    let mut particles: Vec<Vec3> = (0..20)
        .flat_map(|j| {
            (0..20).map(move |i| Vec3::new(i as f64 + 0.5, j as f64 + 0.5, 0.5) * SPACING)
        })
        .collect();
    let droplet = Vec3::new(5.0, 5.0, 5.0);
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                particles.push(droplet + Vec3::new(i as f64, j as f64, k as f64) * SPACING);
            }
        }
    }
    let params = ReconstructionParameters::new(SPACING, SUPPORT);
    let (mesh, _) = reconstruct_surface(&particles, &params, None).unwrap();
    assert_eq!(closed_manifold_euler(&mesh), Ok(4));
    let near_droplet = (0..mesh.positions.len())
        .filter(|&v| (position(&mesh, v as u32) - droplet).norm() < 1.0)
        .count();
    assert!(near_droplet > 10);
    // The sheet's surface stays within a spacing of its layer (z = s/2).
    for v in 0..mesh.positions.len() {
        let p = position(&mesh, v as u32);
        if (p - droplet).norm() > 1.0 {
            assert!((p.z - 0.05).abs() < SPACING, "sheet vertex at z = {}", p.z);
        }
    }
}

//! The water surface of a particle frame: marching cubes over the SPH colour field, welded,
//! fitted onto the model and optionally smoothed (METHOD.md section 4).
//!
//! Pipeline of [`reconstruct_surface`]:
//! 1. [`density_field`]: particles are binned by the brick (16³ or more grid cells) they lie in;
//!    only bricks their support reaches exist. Each is classified on a coarse sample (one point
//!    per particle spacing): deep-interior bricks are skipped (see `evaluate_bricks` for why the
//!    mesh stays closed); the others get the colour field `c(x) = Σ_j m/ρ0 W(x − x_j, h)` at
//!    every vertex (poly6, Eq 12 with `ρ_j = ρ0`: ≈ 1 inside the fluid, 0 outside). Cost grows
//!    with the fluid's surface, not with the domain or the fluid's volume.
//! 2. [`extract`]: marching cubes per brick, one vertex per crossed grid edge, outward normals
//!    `−∇c`; bricks run in parallel.
//! 3. [`weld`]: bricks merged by global edge key (deterministic numbering).
//! 4. [`fitting`] (Eq 21, only with a model): vertices within `d_s` of the model moved onto it.
//! 5. [`smoothing`] (optional, off by default): Taubin λ/μ iterations.
//! 6. Positions rounded to f32 (the output type), then coincident vertices merged and degenerate
//!    triangles dropped (a no-op unless fitting or f32 rounding made vertices coincide).
//!
//! Defaults and why:
//! - cell size `0.5 s` (`s` the particle spacing): two cells per particle resolve the lattice
//!   blur of the field; halving it costs 8× and changes the sphere test's error little.
//! - iso-level: the colour field of a lattice block at rest at its true face, half a spacing
//!   beyond its outermost particles ([`density_field::flat_face_iso_level`], computed exactly
//!   from the kernel; 0.498 for `h = 2s`). A block at rest therefore reconstructs at its true
//!   boundary; on a sphere of radius `R` the surface sits about `0.1 h²/R` inside (curvature).
//! - `d_s = h` (the paper's choice).
//!
//! Without a model the mesh is closed and edge-manifold (the grid border is always outside the
//! fluid; ambiguous cube faces are resolved by one fixed rule). It does not read frames or write
//! files: the `reconstruct` binary does, with [`crate::ply`].

pub mod density_field;
pub mod extract;
pub mod fitting;
pub mod run;
pub mod smoothing;
pub mod weld;

use crate::cli::{Classify, ExitKind};
use crate::geometry::{SurfaceField, Vec3};
use crate::surface_mesh::SurfaceMesh;
use density_field::{
    brick_coords, brick_key, BrickField, CoarseField, FieldScale, Grid, MAX_GRID_INDEX,
};
use extract::{BrickMesh, EdgeSlots};
use rayon::prelude::*;

/// The default cell size as a fraction of the particle spacing.
pub const DEFAULT_CELL_FRACTION: f64 = 0.5;

/// What [`reconstruct_surface`] needs to know about the fluid and the grid. Units: m, kg, kg/m³.
#[derive(Clone, Debug, PartialEq)]
pub struct ReconstructionParameters {
    /// Initial lattice spacing of the particles `s`, m.
    pub particle_spacing: f64,
    /// SPH support radius `h`, m (must exceed `particle_spacing`; `2 s` is typical).
    pub support_radius: f64,
    /// Mass of one particle `m`, kg.
    pub particle_mass: f64,
    /// Rest density `ρ0`, kg/m³ (`m / ρ0` is a particle's volume in the colour field).
    pub rest_density: f64,
    /// Marching-cubes cell edge, m (default `0.5 s`).
    pub cell_size: f64,
    /// Iso-level of the colour field (dimensionless); `None`: the flat-face level (see module
    /// doc).
    pub iso_level: Option<f64>,
    /// Fitting distance `d_s`, m; `None`: `h`. Ignored without a model.
    pub fit_distance: Option<f64>,
    /// Taubin smoothing iterations (default 0: off).
    pub smoothing_iterations: usize,
}

impl ReconstructionParameters {
    /// Defaults for a fluid sampled at spacing `s` with support radius `h`: water (`ρ0 = 1000`),
    /// `m = ρ0 s³`, cell `0.5 s`, flat-face iso-level, `d_s = h`, no smoothing.
    pub fn new(particle_spacing: f64, support_radius: f64) -> Self {
        let rest_density = 1000.0;
        ReconstructionParameters {
            particle_spacing,
            support_radius,
            particle_mass: rest_density * particle_spacing.powi(3),
            rest_density,
            cell_size: DEFAULT_CELL_FRACTION * particle_spacing,
            iso_level: None,
            fit_distance: None,
            smoothing_iterations: 0,
        }
    }

    /// `m / ρ0`, m³.
    pub fn particle_volume(&self) -> f64 {
        self.particle_mass / self.rest_density
    }

    /// The iso-level actually used.
    pub fn effective_iso_level(&self) -> f64 {
        self.iso_level.unwrap_or_else(|| {
            density_field::flat_face_iso_level(
                self.particle_spacing,
                self.support_radius,
                self.particle_volume(),
            )
        })
    }

    /// `d_s` actually used, m.
    pub fn effective_fit_distance(&self) -> f64 {
        self.fit_distance.unwrap_or(self.support_radius)
    }

    /// Checks every field; the error names the field, its value and what was expected.
    pub fn validate(&self) -> Result<(), ReconstructError> {
        let check = |name: &'static str, value: f64, ok: bool, expected: &'static str| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(ReconstructError::InvalidParameter {
                    name,
                    value,
                    expected,
                })
            }
        };
        let (s, h) = (self.particle_spacing, self.support_radius);
        check("particle_spacing", s, s > 0.0, "a positive length in m")?;
        check(
            "support_radius",
            h,
            h > s,
            "more than particle_spacing (2 x spacing is typical)",
        )?;
        check(
            "particle_mass",
            self.particle_mass,
            self.particle_mass > 0.0,
            "a positive mass in kg",
        )?;
        check(
            "rest_density",
            self.rest_density,
            self.rest_density > 0.0,
            "a positive density in kg/m3",
        )?;
        check(
            "cell_size",
            self.cell_size,
            self.cell_size > 0.0 && self.cell_size <= h && h / self.cell_size <= 32.0,
            "a length between support_radius / 32 and support_radius",
        )?;
        if let Some(iso) = self.iso_level {
            check(
                "iso_level",
                iso,
                iso > 0.0,
                "a positive colour-field value (about 0.5)",
            )?;
        }
        if let Some(d) = self.fit_distance {
            check("fit_distance", d, d >= 0.0, "a non-negative length in m")?;
        }
        Ok(())
    }
}

/// Why a surface could not be reconstructed (all are bad input).
#[derive(Debug, thiserror::Error)]
pub enum ReconstructError {
    #[error("{name} = {value}: expected {expected}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("particle {index}: position ({x}, {y}, {z}) is not finite")]
    NonFinitePosition {
        index: usize,
        x: f64,
        y: f64,
        z: f64,
    },
    #[error("{count} particles: at most {} can be reconstructed at once", u32::MAX)]
    TooManyParticles { count: usize },
    #[error(
        "the particles span {extent} m along {axis}, more than {max_cells} cells of {cell_size} m: \
         use a larger cell size or remove stray particles"
    )]
    DomainTooLarge {
        axis: char,
        extent: f64,
        max_cells: i64,
        cell_size: f64,
    },
}

impl Classify for ReconstructError {
    fn exit_kind(&self) -> ExitKind {
        ExitKind::BadInput
    }
}

/// Figures of one reconstruction, for the binary's summary line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReconstructionStats {
    pub particles: usize,
    pub cell_size: f64,
    pub iso_level: f64,
    /// Bricks evaluated and the grid vertices they hold (the field's cost).
    pub bricks: usize,
    /// Bricks skipped as deep interior or as the outer fringe of the particles' support (no
    /// surface crosses them).
    pub interior_bricks: usize,
    pub exterior_bricks: usize,
    pub grid_vertices: usize,
    pub vertices: usize,
    pub triangles: usize,
    /// Vertices moved onto the model by fitting.
    pub fitted_vertices: usize,
    /// Vertices merged and triangles dropped by the final cleanup (non-zero only when fitting or
    /// rounding to f32 made vertices coincide).
    pub merged_vertices: usize,
    pub dropped_triangles: usize,
}

/// The water surface of particles at `positions` (m): closed where it does not touch `obstacle`,
/// fitted onto `obstacle` where it comes within `d_s`. No particles: an empty mesh.
pub fn reconstruct_surface(
    positions: &[Vec3],
    params: &ReconstructionParameters,
    obstacle: Option<&dyn SurfaceField>,
) -> Result<(SurfaceMesh, ReconstructionStats), ReconstructError> {
    params.validate()?;
    let iso = params.effective_iso_level();
    let mut stats = ReconstructionStats {
        particles: positions.len(),
        cell_size: params.cell_size,
        iso_level: iso,
        ..Default::default()
    };
    if let Some(index) = positions
        .iter()
        .position(|p| !p.iter().all(|x| x.is_finite()))
    {
        let p = positions[index];
        return Err(ReconstructError::NonFinitePosition {
            index,
            x: p.x,
            y: p.y,
            z: p.z,
        });
    }
    if positions.len() > u32::MAX as usize {
        return Err(ReconstructError::TooManyParticles {
            count: positions.len(),
        });
    }
    if positions.is_empty() {
        return Ok((SurfaceMesh::default(), stats));
    }

    let grid = make_grid(positions, params)?;
    let grid_positions: Vec<[f64; 3]> = positions.par_iter().map(|p| grid.to_grid(p)).collect();
    let bins = Bins::new(&grid, &grid_positions);
    let scale = FieldScale::new(params.particle_volume(), params.support_radius, grid.cell);
    let (bricks, interior, exterior) =
        evaluate_bricks(&grid, &bins, &grid_positions, params, iso, scale);
    stats.bricks = bricks.len();
    stats.interior_bricks = interior;
    stats.exterior_bricks = exterior;
    stats.grid_vertices = bricks.len() * (grid.brick as usize + 3).pow(3);
    let bricks: Vec<BrickMesh> = bricks.into_iter().map(|(_, mesh)| mesh).collect();
    let mut mesh = weld::weld(bricks);

    let mut fitted = vec![false; mesh.positions.len()];
    if let Some(model) = obstacle {
        fitted = fitting::fit_to_model(&mut mesh.positions, model, params.effective_fit_distance());
        stats.fitted_vertices = fitted.iter().filter(|&&f| f).count();
    }
    smoothing::taubin(&mut mesh, params.smoothing_iterations, &fitted, obstacle);

    for p in &mut mesh.positions {
        *p = p.map(|x| x as f32 as f64);
    }
    // Distinct marching-cubes vertices are at least sqrt(2) CORNER_CLEARANCE cells apart (they
    // lie on distinct edges, away from corners); rounding to f32 moves each by at most
    // sqrt(3) |x|max 2^-24. Only fitting, smoothing or huge coordinates can make them coincide.
    let largest = mesh
        .positions
        .par_iter()
        .map(|p| p.amax())
        .reduce(|| 0.0, f64::max);
    let rounding_may_merge = 2.0 * 3f64.sqrt() * largest * 2f64.powi(-24)
        >= 2f64.sqrt() * extract::CORNER_CLEARANCE * grid.cell;
    let merge = obstacle.is_some() || params.smoothing_iterations > 0 || rounding_may_merge;
    let cleanup = weld::clean(&mut mesh, &mut fitted, merge);
    stats.merged_vertices = cleanup.merged_vertices;
    stats.dropped_triangles = cleanup.dropped_triangles;

    // The f64 positions are freed as soon as their f32 copy exists (the normals are f32 from
    // the bricks on).
    drop(fitted);
    let weld::WorkMesh {
        positions,
        normals,
        triangles,
    } = mesh;
    let positions = positions.iter().map(|v| v.cast::<f32>().into()).collect();
    let surface = SurfaceMesh {
        positions,
        normals,
        triangles,
    };
    stats.vertices = surface.positions.len();
    stats.triangles = surface.triangles.len();
    Ok((surface, stats))
}

/// The grid: origin a multiple of the cell size, far enough below the particles that no
/// particle's support reaches brick coordinate 0's ghost layer; brick size the smallest power of
/// two of at least `h + 2` cells (so a particle reaches only its own brick and the 26 around it),
/// at least 16 (so the ghost layer and the shared faces stay a modest share of the work).
fn make_grid(
    positions: &[Vec3],
    params: &ReconstructionParameters,
) -> Result<Grid, ReconstructError> {
    let (min, max) = positions
        .par_iter()
        .fold(
            || (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        )
        .reduce(
            || (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(a, b), (c, d)| (a.inf(&c), b.sup(&d)),
        );
    let cell = params.cell_size;
    let support = params.support_radius / cell;
    let brick = (support.ceil() as u64 + 2)
        .next_power_of_two()
        .clamp(16, 64) as i64;
    let pad = support.ceil() as i64 + 2 + brick;
    let mut origin = Vec3::zeros();
    for axis in 0..3 {
        let first = (min[axis] / cell).floor() as i64 - pad;
        origin[axis] = first as f64 * cell;
        let cells = ((max[axis] - origin[axis]) / cell).ceil() as i64 + pad + 2 * brick;
        if cells > MAX_GRID_INDEX {
            return Err(ReconstructError::DomainTooLarge {
                axis: ['x', 'y', 'z'][axis],
                extent: max[axis] - min[axis],
                max_cells: MAX_GRID_INDEX - 2 * (pad + 2 * brick),
                cell_size: cell,
            });
        }
    }
    Ok(Grid {
        origin,
        cell,
        support,
        brick,
    })
}

/// Particles binned by the brick they lie in ("home" brick), and the bricks their support
/// reaches. Since a brick is at least `h + 2` cells wide, a particle only reaches its home brick
/// and the 26 around it.
struct Bins {
    home_keys: Vec<u64>,
    home_ranges: Vec<(u32, u32)>,
    /// Particle indices ordered by (home brick key, index): a global order that every brick
    /// gathering from its 27 home bricks in ascending key order respects, which is what makes
    /// shared vertices bit-identical.
    home_members: Vec<u32>,
    /// Keys of the bricks some particle's home brick may reach (ascending).
    active: Vec<u64>,
}

impl Bins {
    fn new(grid: &Grid, grid_positions: &[[f64; 3]]) -> Self {
        let brick = grid.brick as f64;
        let home = |g: &[f64; 3]| brick_key(g.map(|x| (x / brick).floor() as i64));
        let mut pairs: Vec<(u64, u32)> = grid_positions
            .par_iter()
            .enumerate()
            .map(|(i, g)| (home(g), i as u32))
            .collect();
        pairs.par_sort_unstable();
        let mut home_keys = Vec::new();
        let mut home_ranges = Vec::new();
        let mut start = 0usize;
        for i in 1..=pairs.len() {
            if i == pairs.len() || pairs[i].0 != pairs[start].0 {
                home_keys.push(pairs[start].0);
                home_ranges.push((start as u32, i as u32));
                start = i;
            }
        }
        let home_members: Vec<u32> = pairs.into_iter().map(|(_, i)| i).collect();
        let mut active: Vec<u64> = home_ranges
            .par_iter()
            .flat_map_iter(|&(a, b)| {
                let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
                for &p in &home_members[a as usize..b as usize] {
                    let g = grid_positions[p as usize];
                    for k in 0..3 {
                        lo[k] = lo[k].min(g[k]);
                        hi[k] = hi[k].max(g[k]);
                    }
                }
                let r = [0, 1, 2].map(|k| (grid.brick_range(lo[k]).0, grid.brick_range(hi[k]).1));
                (r[2].0..=r[2].1).flat_map(move |z| {
                    (r[1].0..=r[1].1)
                        .flat_map(move |y| (r[0].0..=r[0].1).map(move |x| brick_key([x, y, z])))
                })
            })
            .collect();
        active.par_sort_unstable();
        active.dedup();
        Bins {
            home_keys,
            home_ranges,
            home_members,
            active,
        }
    }

    /// The particles whose support reaches brick `b`, in the global (home key, index) order.
    fn gather(&self, grid: &Grid, b: [i64; 3], grid_positions: &[[f64; 3]], out: &mut Vec<u32>) {
        out.clear();
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let n = [b[0] + dx, b[1] + dy, b[2] + dz];
                    if n.iter().any(|&c| c < 0) {
                        continue;
                    }
                    let Ok(h) = self.home_keys.binary_search(&brick_key(n)) else {
                        continue;
                    };
                    let (lo, hi) = self.home_ranges[h];
                    out.extend(
                        self.home_members[lo as usize..hi as usize]
                            .iter()
                            .filter(|&&p| {
                                let g = grid_positions[p as usize];
                                (0..3).all(|k| {
                                    let (first, last) = grid.brick_range(g[k]);
                                    first <= b[k] && b[k] <= last
                                })
                            }),
                    );
                }
            }
        }
    }
}

/// Classifies bricks and runs marching cubes on those the surface may cross; returns them (with
/// their index in `keys`, ascending) and the numbers of interior and exterior bricks skipped.
///
/// Skips: a brick whose field, sampled about every particle spacing, is everywhere above
/// `iso + ½ (c_interior − iso)` (≈ 0.75 for `h = 2s`: deep interior) or everywhere below
/// `iso / 2` (≈ 0.25: the fringe of the particles' support outside the fluid) is not evaluated.
/// To keep the mesh closed whatever the classification, any skipped brick next to an evaluated
/// brick whose common face has both an inside and an outside vertex is evaluated too, until none
/// is left: a cell face with a sign change lies in a brick face and has both, so no surface edge
/// is cut. What can be lost is only a closed component lying wholly inside one skipped brick,
/// where no sample a particle spacing apart comes near the iso-level: a void or a droplet of
/// about one particle (a single particle's peak, 0.196 for `h = 2s`, is below the iso-level
/// anyway).
#[allow(clippy::too_many_arguments)]
fn evaluate_bricks(
    grid: &Grid,
    bins: &Bins,
    grid_positions: &[[f64; 3]],
    params: &ReconstructionParameters,
    iso: f64,
    scale: FieldScale,
) -> (Vec<(usize, BrickMesh)>, usize, usize) {
    let iso_raw = iso / scale.factor;
    let interior = density_field::lattice_interior_colour(
        params.particle_spacing,
        params.support_radius,
        params.particle_volume(),
    );
    let inside_threshold = ((iso + 0.5 * (interior - iso)) / scale.factor) as f32;
    let outside_threshold = (0.5 * iso / scale.factor) as f32;
    // Largest power-of-two stride (dividing the brick size) of at most one particle spacing.
    let stride = {
        let cells_per_spacing = (params.particle_spacing / grid.cell).floor().max(1.0) as u64;
        (1u64 << (63 - cells_per_spacing.leading_zeros())).min(grid.brick as u64) as i64
    };
    let keys = &bins.active;
    // Surface: evaluate; Interior, Exterior: skipped unless a neighbour needs it; Empty: no
    // particle reaches it (field 0, outside): never evaluated.
    #[derive(Copy, Clone, PartialEq)]
    enum Class {
        Surface,
        Interior,
        Exterior,
        Empty,
    }
    let mut class: Vec<Class> = (0..keys.len())
        .into_par_iter()
        .map_init(
            || (CoarseField::new(grid.brick, stride), Vec::new()),
            |(coarse, members), i| {
                let b = brick_coords(keys[i]);
                bins.gather(grid, b, grid_positions, members);
                if members.is_empty() {
                    Class::Empty
                } else {
                    let (lo, hi) = coarse.range_over_brick(grid, b, members, grid_positions);
                    if lo > inside_threshold {
                        Class::Interior
                    } else if hi < outside_threshold {
                        Class::Exterior
                    } else {
                        Class::Surface
                    }
                }
            },
        )
        .collect();
    let mut pending: Vec<usize> = (0..keys.len())
        .filter(|&i| class[i] == Class::Surface)
        .collect();
    let mut done: Vec<(usize, BrickMesh)> = Vec::with_capacity(pending.len());
    while !pending.is_empty() {
        let round: Vec<(usize, BrickMesh, [extract::FaceSigns; 6])> = pending
            .par_iter()
            .map_init(
                || {
                    (
                        BrickField::new(grid.brick),
                        EdgeSlots::new(grid.brick),
                        Vec::new(),
                    )
                },
                |(field, slots, members), &i| {
                    let b = brick_coords(keys[i]);
                    bins.gather(grid, b, grid_positions, members);
                    field.splat(grid, b, members, grid_positions);
                    let mut out = BrickMesh::default();
                    extract::extract_brick(grid, field, iso_raw, slots, &mut out);
                    // The bricks are all alive until welded: without their growth slack (up
                    // to half of each buffer) they hold about a third less.
                    out.shrink_to_fit();
                    (i, out, extract::face_signs(grid, field, iso_raw))
                },
            )
            .collect();
        let mut next = Vec::new();
        for (i, mesh, faces) in round {
            let b = brick_coords(keys[i]);
            for (face, signs) in faces.iter().enumerate() {
                let mut n = b;
                n[face / 2] += if face % 2 == 0 { -1 } else { 1 };
                if !(signs.outside && signs.inside) || n[face / 2] < 0 {
                    continue;
                }
                if let Ok(j) = keys.binary_search(&brick_key(n)) {
                    if matches!(class[j], Class::Interior | Class::Exterior) {
                        class[j] = Class::Surface;
                        next.push(j);
                    }
                }
            }
            done.push((i, mesh));
        }
        next.sort_unstable();
        pending = next;
    }
    done.sort_unstable_by_key(|(i, _)| *i);
    let count = |which: Class| class.iter().filter(|&&c| c == which).count();
    (done, count(Class::Interior), count(Class::Exterior))
}

//! Building a grid's volume map (see the module doc of [`super`]): per stored brick, in
//! parallel, the proxy planes of every stored cell and, where the proxy is not exact, the
//! residual at the cell's corners from the exact surface integrals.
//!
//! Per cell with centre `c` and half-diagonal `r`:
//! 1. the faces within `h + r` of `c` (all the solid any point of the cell can reach);
//! 2. their distinct planes, nearest first; the first [`MAX_PLANES`] make the proxy;
//! 3. exact (no residual) when there is one plane and its faces cover it within reach (every
//!    edge is shared by two consistently wound faces, or, inside the reach, lies along reversed
//!    collinear edges of others: a ground tiled with T-junctions), or when no face is within
//!    reach (the cell is all fluid or all solid: the winding number at `c` decides);
//! 4. otherwise the residual at 27 nodes: exact fields ([`fields_from_faces_skipping`]) minus the
//!    proxy, each node evaluated once per brick and shared by its cells, from the cell's faces
//!    within `h + r`; dropped when below 1e-6 of each field's scale at all 27 (the proxy was
//!    exact after all), kept at its 8 corners when trilinear interpolation reproduces the
//!    other 19 within 1e-3 of each field's scale.
//!    A map built for one fluid side skips cells wholly inside the solid.
//!
//! Every float is computed by one thread in a fixed order and the results are merged in brick
//! order: the map is byte-identical at any thread count.

use super::surface::fields_from_faces_skipping;
use super::{proxy, CellMap, ResidualOrder, VolumeMap, WallFields, FIELD_COUNT, MAX_PLANES, NONE};
use crate::collision::FluidSide;
use crate::distance_grid::build::Geometry;
use crate::distance_grid::{brick_dims, DistanceGrid, GridError, BRICK, BRICK_CELLS};
use crate::geometry::{distance_squared_to_triangle, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;

/// What a build did, for the summary line.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct MapStats {
    /// Stored cells given a map.
    pub cells: u64,
    /// Of those, cells whose proxy needed a residual (edges, corners, ends of faces),
    /// interpolated trilinearly...
    pub linear_cells: u64,
    /// ... or triquadratically.
    pub quadratic_cells: u64,
    /// Exact evaluations of the fields (nodes).
    pub evaluations: u64,
}

/// The winding number of a point: 1 inside the solid, 0 outside. Given the point and the faces
/// near the brick it lies in (a superset of the faces within `band + 3r` of its cell's centre,
/// so it holds the point's nearest face).
pub type Winding<'a> = dyn Fn(&DistanceGrid, &Vec3, &[u32]) -> f64 + Sync + 'a;

/// The winding number as the grid's sign gives it: 1 behind the surface, 0 in front (the
/// pseudonormal of the nearest face, exact for a closed, consistently wound mesh: Bærentzen &
/// Aanæs 2005; the winding number itself in the grid's cells near unreliable faces).
pub fn pseudonormal_winding(grid: &DistanceGrid, p: &Vec3, near: &[u32]) -> f64 {
    if grid.inside_among(p, near) {
        1.0
    } else {
        0.0
    }
}

/// Builds the volume map of `grid` for support radius `h` (m), which the grid's band must
/// cover, for the fluid on `fluid_side` (`None`: both sides; one side leaves out the residuals
/// of cells wholly in the solid); `progress` is called with (bricks done, bricks).
pub fn build(
    grid: &DistanceGrid,
    h: f64,
    fluid_side: Option<FluidSide>,
    winding: &Winding,
    progress: Option<&(dyn Fn(u64, u64) + Sync)>,
) -> Result<(VolumeMap, MapStats), GridError> {
    let params = *grid.params();
    if !(h.is_finite() && h > 0.0) {
        return Err(GridError::Params(format!(
            "support radius {h} m: expected a positive finite number of metres"
        )));
    }
    if params.band < h {
        return Err(GridError::Params(format!(
            "band {} m is narrower than the support radius {h} m: the volume map needs the band to cover h (use --band {h} or more)",
            params.band
        )));
    }
    let s = params.cell_size;
    let r = params.half_diagonal();
    let dims = grid.dims();
    let geometry = Geometry {
        origin: grid.origin(),
        s,
        dims,
        nb: brick_dims(dims),
    };
    let corners = grid.face_corners();
    let boxes = grid.face_boxes();
    let keys = grid.brick_keys();
    let magnitude =
        grid.origin().abs().max() + (dims.iter().copied().max().unwrap_or(0) as f64) * s;
    let eps = 1e-6 * s + 1e-12 * magnitude;
    let reach = params.band + 3.0 * r + 2.0 * eps;

    // Faces near each stored brick: (brick index, face), sorted.
    let mut pairs: Vec<(u32, u32)> = (0..corners.len())
        .into_par_iter()
        .flat_map_iter(|f| {
            let mut found = Vec::new();
            geometry.bricks_near(&corners[f], &boxes[f], reach, |key| {
                if let Ok(b) = keys.binary_search(&key) {
                    found.push((b as u32, f as u32));
                }
            });
            found
        })
        .collect();
    pairs.par_sort_unstable();
    let mut runs = vec![(0usize, 0usize); keys.len()];
    let mut start = 0;
    while start < pairs.len() {
        let b = pairs[start].0;
        let mut end = start + 1;
        while end < pairs.len() && pairs[end].0 == b {
            end += 1;
        }
        runs[b as usize] = (start, end);
        start = end;
    }
    let neighbours = edge_neighbours(grid);
    let context = Context {
        grid,
        geometry: &geometry,
        h,
        reach_cell: h + r + eps,
        nudge: Vec3::new(0.267_261_2, 0.534_522_5, 0.801_783_7) * (1e-6 * s),
        plane_tolerance: 1e-9,
        length_tolerance: eps,
        neighbours: &neighbours,
        prism_margin: eps,
        linear_tolerance: {
            let mut t = [1e-3; FIELD_COUNT];
            for g in &mut t[1..4] {
                *g = 1.5e-3 / h;
            }
            t[10] = 15e-3 / (h * h);
            t
        },
        winding,
        fluid_side,
        half_diagonal: r,
    };
    let done = std::sync::atomic::AtomicU64::new(0);
    let total = keys.len() as u64;
    let bricks: Vec<BrickMaps> = (0..keys.len())
        .into_par_iter()
        .map(|b| {
            let (start, end) = runs[b];
            let faces: Vec<u32> = pairs[start..end].iter().map(|&(_, f)| f).collect();
            let maps = context.brick(b, keys[b], &faces);
            let finished = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if let Some(progress) = progress {
                if finished % 64 == 0 || finished == total {
                    progress(finished, total);
                }
            }
            maps
        })
        .collect();

    // Merge in brick order; cells without a residual share their map.
    let mut slot_map = vec![NONE; keys.len() * BRICK_CELLS];
    let mut cells: Vec<CellMap> = Vec::new();
    let mut shared: HashMap<CellMap, u32> = HashMap::new();
    let mut values: Vec<f32> = Vec::new();
    let mut stats = MapStats::default();
    for (b, brick) in bricks.into_iter().enumerate() {
        stats.evaluations += brick.evaluations;
        for (local, mut map, residual) in brick.cells {
            stats.cells += 1;
            let index = match residual {
                Some(nodes) => {
                    match map.order {
                        ResidualOrder::Quadratic => stats.quadratic_cells += 1,
                        _ => stats.linear_cells += 1,
                    }
                    map.residual = values.len() as u32;
                    values.extend_from_slice(&nodes);
                    cells.push(map);
                    cells.len() as u32 - 1
                }
                None => *shared.entry(map).or_insert_with(|| {
                    cells.push(map);
                    cells.len() as u32 - 1
                }),
            };
            slot_map[b * BRICK_CELLS + local as usize] = index;
        }
    }
    if values.len() > u32::MAX as usize {
        return Err(GridError::Params(format!(
            "the volume map would hold {} residual values, more than 2^32: use a larger --cell-size",
            values.len()
        )));
    }
    let map = VolumeMap::from_parts(h, fluid_side, slot_map, cells, values, corners.len())
        .expect("the build's indices are in range");
    Ok((map, stats))
}

/// Per face, for each of its edges (`ab`, `bc`, `ca`), the face on the other side if exactly
/// one other face runs along the edge the other way (a consistently wound, manifold edge),
/// [`NONE`] otherwise.
fn edge_neighbours(grid: &DistanceGrid) -> Vec<[u32; 3]> {
    let triangles = grid.triangles();
    let mut edges: Vec<(u32, u32, u32, u8, bool)> = Vec::with_capacity(3 * triangles.len());
    for (f, t) in triangles.iter().enumerate() {
        for slot in 0..3u8 {
            let (i, j) = (t[slot as usize], t[(slot as usize + 1) % 3]);
            edges.push((i.min(j), i.max(j), f as u32, slot, i < j));
        }
    }
    edges.sort_unstable();
    let mut neighbours = vec![[NONE; 3]; triangles.len()];
    let mut start = 0;
    while start < edges.len() {
        let mut end = start + 1;
        while end < edges.len() && edges[end].0 == edges[start].0 && edges[end].1 == edges[start].1
        {
            end += 1;
        }
        if end - start == 2 && edges[start].4 != edges[start + 1].4 {
            let (a, b) = (edges[start], edges[start + 1]);
            neighbours[a.2 as usize][a.3 as usize] = b.2;
            neighbours[b.2 as usize][b.3 as usize] = a.2;
        }
        start = end;
    }
    neighbours
}

/// One brick's results: (local cell, map, residual) in local order.
struct BrickMaps {
    cells: Vec<(u16, CellMap, Option<Vec<f32>>)>,
    evaluations: u64,
}

struct Context<'a> {
    grid: &'a DistanceGrid,
    geometry: &'a Geometry,
    h: f64,
    /// `h + r + ε`: the faces a point of a cell can reach.
    reach_cell: f64,
    /// Added to every evaluated point (see the module doc of `volume_map`).
    nudge: Vec3,
    /// Two unit normals closer than this (each component) are parallel.
    plane_tolerance: f64,
    /// Two plane offsets closer than this are the same plane, m.
    length_tolerance: f64,
    /// Per face and edge, the consistently wound neighbour across it, or [`NONE`].
    neighbours: &'a [[u32; 3]],
    /// Per field, the largest error of the trilinear interpolation at the 19 other nodes for a
    /// cell to keep only its corners.
    linear_tolerance: [f64; FIELD_COUNT],
    /// How far outside a plane's faces a cell centre's foot may lie for the plane to be in the
    /// cell's proxy, m.
    prism_margin: f64,
    winding: &'a Winding<'a>,
    /// The side the map is for (`None`: both).
    fluid_side: Option<FluidSide>,
    half_diagonal: f64,
}

/// Nodes along a brick's edge at half-cell spacing.
const NODES: usize = 2 * BRICK + 1;

impl Context<'_> {
    /// The exact fields at `point`, from the faces within `h` of it: `cell_faces` (ascending)
    /// must hold them all (the faces within `h + r` of the centre of a cell the point lies
    /// in); coplanar neighbours both within `h` skip their shared edge. The sign comes from
    /// the faces within `h` (the nearest face is among them) or, when none is, from the
    /// brick's `faces`.
    fn exact(
        &self,
        point: &Vec3,
        cell_faces: &[u32],
        faces: &[u32],
        within: &mut Vec<u32>,
    ) -> WallFields {
        let grid = self.grid;
        let h = self.h;
        within.clear();
        within.extend(
            cell_faces
                .iter()
                .copied()
                .filter(|&f| grid.face_boxes()[f as usize].distance_squared(point) < h * h),
        );
        let normals = &grid.normals().face;
        let corners = grid.face_corners();
        // Faces are the same whichever list finds them (ties go to the lower index), so the
        // value does not depend on which cell evaluated a shared node.
        let w = if within.is_empty() {
            (self.winding)(grid, point, faces)
        } else {
            (self.winding)(grid, point, within)
        };
        let list: &[u32] = within;
        let items = list.iter().map(|&f| {
            let n = normals[f as usize];
            let skip = self.neighbours[f as usize].map(|g| {
                g != NONE
                    && (normals[g as usize] - n).abs().max() <= self.plane_tolerance
                    && list.binary_search(&g).is_ok()
            });
            (&corners[f as usize], skip)
        });
        fields_from_faces_skipping(point, w, items, h)
    }

    /// Whether the faces of `near` (all on one plane) cover that plane wherever it is within
    /// `reach_cell` of `centre`: every edge without a consistently wound neighbour is, inside
    /// the ball, covered by the reversed collinear edges of other faces of `near` (a ground
    /// tiled with T-junctions, whose edges `edge_neighbours` cannot pair).
    /// `intervals` is scratch.
    fn plane_covered(
        &self,
        centre: &Vec3,
        near: &[(f64, u32)],
        intervals: &mut Vec<(f64, f64)>,
    ) -> bool {
        let corners = self.grid.face_corners();
        let reach2 = self.reach_cell * self.reach_cell;
        for &(_, f) in near {
            for e in 0..3 {
                if self.neighbours[f as usize][e] != NONE {
                    continue;
                }
                let (a, b) = (corners[f as usize][e], corners[f as usize][(e + 1) % 3]);
                let d = b - a;
                let length2 = d.norm_squared();
                if length2 == 0.0 {
                    continue;
                }
                // The part of the edge inside the ball: |a + t d − c|² ≤ R².
                let ac = a - centre;
                let half_b = ac.dot(&d) / length2;
                let disc = half_b * half_b - (ac.norm_squared() - reach2) / length2;
                if disc <= 0.0 {
                    continue;
                }
                let root = disc.sqrt();
                let (t0, t1) = ((-half_b - root).max(0.0), (-half_b + root).min(1.0));
                if t0 >= t1 {
                    continue;
                }
                let length = length2.sqrt();
                let off_line = |p: &Vec3| (p - a).cross(&d).norm() / length;
                intervals.clear();
                for &(_, g) in near {
                    if g == f {
                        continue;
                    }
                    for k in 0..3 {
                        let (p, q) = (corners[g as usize][k], corners[g as usize][(k + 1) % 3]);
                        if (q - p).dot(&d) >= 0.0
                            || off_line(&p) > self.length_tolerance
                            || off_line(&q) > self.length_tolerance
                        {
                            continue;
                        }
                        let (u, v) = ((q - a).dot(&d) / length2, (p - a).dot(&d) / length2);
                        intervals.push((u, v));
                    }
                }
                intervals.sort_by(|x, y| x.0.total_cmp(&y.0));
                let slack = self.length_tolerance / length;
                let mut reached = t0;
                for &(u, v) in intervals.iter() {
                    if u > reached + slack {
                        break;
                    }
                    reached = reached.max(v);
                }
                if reached < t1 - slack {
                    return false;
                }
            }
        }
        true
    }

    fn brick(&self, b: usize, key: u64, faces: &[u32]) -> BrickMaps {
        let grid = self.grid;
        let nb = self.geometry.nb;
        let (bx, by, bz) = (key % nb[0], (key / nb[0]) % nb[1], key / (nb[0] * nb[1]));
        let first = [bx, by, bz].map(|v| v as usize * BRICK);
        let s = self.geometry.s;
        let normals = &grid.normals().face;
        let corners = grid.face_corners();
        let mut nodes: Vec<Option<WallFields>> = vec![None; NODES.pow(3)];
        let mut within: Vec<u32> = Vec::new();
        let mut out = BrickMaps {
            cells: Vec::new(),
            evaluations: 0,
        };
        let mut near: Vec<(f64, u32)> = Vec::new();
        let mut cell_faces: Vec<u32> = Vec::new();
        let mut intervals: Vec<(f64, f64)> = Vec::new();
        let mut planes: Vec<u32> = Vec::new();
        let mut covers: Vec<bool> = Vec::new();
        for local in 0..BRICK_CELLS {
            if grid.slot_candidates(b * BRICK_CELLS + local).is_empty() {
                continue;
            }
            let (lx, ly, lz) = (
                local % BRICK,
                (local / BRICK) % BRICK,
                local / (BRICK * BRICK),
            );
            let cell = [first[0] + lx, first[1] + ly, first[2] + lz];
            let centre = self.geometry.origin
                + Vec3::new(
                    cell[0] as f64 + 0.5,
                    cell[1] as f64 + 0.5,
                    cell[2] as f64 + 0.5,
                ) * s;
            near.clear();
            let reach2 = self.reach_cell * self.reach_cell;
            for &f in faces {
                if grid.face_boxes()[f as usize].distance_squared(&centre) > reach2 {
                    continue;
                }
                let d2 = distance_squared_to_triangle(&centre, &corners[f as usize]);
                if d2 <= reach2 {
                    near.push((d2, f));
                }
            }
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            // Distinct planes, nearest first; `covers[k]`: the cell centre's foot on plane k
            // lies on one of the plane's faces (within `prism_margin`).
            planes.clear();
            covers.clear();
            for &(_, f) in &near {
                let n = normals[f as usize];
                let offset = n.dot(&corners[f as usize][0]);
                let group = planes.iter().position(|&g| {
                    let m = normals[g as usize];
                    (n - m).abs().max() <= self.plane_tolerance
                        && (offset - m.dot(&corners[g as usize][0])).abs() <= self.length_tolerance
                });
                let foot = centre - n * (n.dot(&centre) - offset);
                let on_face = distance_squared_to_triangle(&foot, &corners[f as usize])
                    <= self.prism_margin * self.prism_margin;
                match group {
                    Some(k) => covers[k] |= on_face,
                    None => {
                        planes.push(f);
                        covers.push(on_face);
                    }
                }
            }
            let distinct = planes.len();
            // A plane whose faces the cell does not face is left out of the proxy: its
            // half-space would count solid behind the plane's extension beyond the faces'
            // edges (a building's wall below the ground, seen from under a street), and the
            // residual would have to undo it where it varies fastest.
            let mut kept = 0;
            for k in 0..planes.len() {
                if covers[k] {
                    planes[kept] = planes[k];
                    kept += 1;
                }
            }
            planes.truncate(kept);
            let mut map = CellMap {
                planes: [NONE; MAX_PLANES],
                full: false,
                order: ResidualOrder::None,
                residual: 0,
            };
            for (slot, &f) in map.planes.iter_mut().zip(&planes) {
                *slot = f;
            }
            if near.is_empty() {
                map.full = (self.winding)(grid, &(centre + self.nudge), faces) >= 0.5;
                out.cells.push((local as u16, map, None));
                continue;
            }
            let complete = distinct == 1
                && planes.len() == 1
                && self.plane_covered(&centre, &near, &mut intervals);
            // A cell wholly inside the solid (its centre deeper than its half-diagonal) holds no
            // fluid for a map built for one side: the proxy alone is kept there.
            // The faces a point of the cell can reach, ascending: they hold the nearest face
            // of the centre (and of every node the cell evaluates).
            cell_faces.clear();
            cell_faces.extend(near.iter().map(|&(_, f)| f));
            cell_faces.sort_unstable();
            let solid_cell = self.fluid_side.is_some_and(|side| {
                let inside = (self.winding)(grid, &(centre + self.nudge), &cell_faces) >= 0.5;
                let solid = inside == (side == FluidSide::Outside);
                solid
                    && grid
                        .nearest_among(&centre, cell_faces.iter().copied())
                        .is_none_or(|q| q.distance > self.half_diagonal)
            });
            if complete || solid_cell {
                out.cells.push((local as u16, map, None));
                continue;
            }
            // Exact minus proxy at the 27 nodes at half-cell spacing (each computed once per
            // brick), then the coarsest interpolation that reproduces them.
            let mut residual = [[0.0; FIELD_COUNT]; 27];
            for (n, value) in residual.iter_mut().enumerate() {
                let (i, j, k) = (n % 3, (n / 3) % 3, n / 9);
                let (nx, ny, nz) = (2 * lx + i, 2 * ly + j, 2 * lz + k);
                let point = self.geometry.origin
                    + Vec3::new(
                        (2 * cell[0] + i) as f64,
                        (2 * cell[1] + j) as f64,
                        (2 * cell[2] + k) as f64,
                    ) * (0.5 * s)
                    + self.nudge;
                let slot = nx + NODES * (ny + NODES * nz);
                let exact = *nodes[slot].get_or_insert_with(|| {
                    out.evaluations += 1;
                    self.exact(&point, &cell_faces, faces, &mut within)
                });
                *value = (exact - proxy(&map, normals, corners, &point, self.h)).to_array();
            }
            // A residual below a thousandth of the interpolation's tolerance everywhere (the
            // proxy is exact but the cell's faces did not show it: a plane ending just beyond
            // every node's reach) is dropped: the cell shares an exact map.
            let negligible = residual
                .iter()
                .all(|v| (0..FIELD_COUNT).all(|f| v[f].abs() <= 1e-3 * self.linear_tolerance[f]));
            if negligible {
                out.cells.push((local as u16, map, None));
                continue;
            }
            let linear_ok = (0..27).all(|n| {
                let (i, j, k) = (n % 3, (n / 3) % 3, n / 9);
                let t = [i as f64 * 0.5, j as f64 * 0.5, k as f64 * 0.5];
                let corner =
                    |c: usize| residual[(c & 1) * 2 + ((c >> 1) & 1) * 6 + ((c >> 2) & 1) * 18];
                let mut linear = [0.0; FIELD_COUNT];
                for c in 0..8 {
                    let w: f64 = (0..3)
                        .map(|a| if c >> a & 1 == 1 { t[a] } else { 1.0 - t[a] })
                        .product();
                    let v = corner(c);
                    for f in 0..FIELD_COUNT {
                        linear[f] += w * v[f];
                    }
                }
                (0..FIELD_COUNT)
                    .all(|f| (linear[f] - residual[n][f]).abs() <= self.linear_tolerance[f])
            });
            let values: Vec<f32> = if linear_ok {
                map.order = ResidualOrder::Linear;
                (0..8)
                    .flat_map(|c| residual[(c & 1) * 2 + ((c >> 1) & 1) * 6 + ((c >> 2) & 1) * 18])
                    .map(|v| v as f32)
                    .collect()
            } else {
                map.order = ResidualOrder::Quadratic;
                residual.iter().flatten().map(|&v| v as f32).collect()
            };
            out.cells.push((local as u16, map, Some(values)));
        }
        out
    }
}

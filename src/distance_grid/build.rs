//! Building the nearest-face grid, in parallel, touching only each face's neighbourhood.
//!
//! The rule (statement and proof in docs/formats.md, "Why the answer is exact"): a cell with
//! centre `c` and half-diagonal `r = (√3/2)·s` is stored iff `d_c = min_f dist(c, f) ≤ band + r`;
//! its candidates are `g`, the face nearest to `c`, and every face `f` near the cell whose lower
//! bound `LB_f` over the cell does not exceed the upper bound `UB = max over the cell's corners
//! of dist(corner, g)`. A face nearest to some point `p` of the cell has
//! `dist(c, f) ≤ dist(p, f) + r ≤ UB + r ≤ d_c + 2r ≤ band + 3r`, so only faces within
//! `R = band + 3r` of a cell centre need considering, found from each face's neighbourhood:
//!
//! 1. per face (parallel): the bricks (8³ cells) whose cell centres can lie within `R` of it;
//! 2. the (brick, face) pairs, sorted: each brick's face list;
//! 3. per brick (parallel, results collected in brick order): pass 1 finds `d_c` and `g` of
//!    every cell centre within `band + r`; then `UB` per stored cell; pass 2 keeps the
//!    candidates (two cheap box tests, no distance evaluation), `g` first and the others by the
//!    distance from the centre to their bounding box (ties by index), so that a query usually
//!    finds the answer first and skips the rest by their boxes;
//! 4. concatenation into the CSR table.
//!
//! Every float is computed by one thread in a fixed order: the result is byte-identical at
//! any thread count. A slack `ε = 1e-6·s` (plus 1e-12 of the coordinates' magnitude) is added to
//! every threshold: it only adds candidates, so rounding can never drop the face a brute-force
//! search finds.

use super::{brick_dims, DistanceGrid, GridError, GridParams, Pseudonormals, BRICK, BRICK_CELLS};
use crate::geometry::{distance_squared_to_triangle, Aabb, Vec3};
use crate::mesh::TriMesh;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Limits and reporting of a build.
pub struct BuildOptions<'a> {
    /// Refuse a grid whose structure would exceed this many bytes.
    pub max_memory: u64,
    /// Called with (work done, total work) as bricks complete, from any thread.
    pub progress: Option<&'a (dyn Fn(u64, u64) + Sync)>,
}

impl Default for BuildOptions<'_> {
    fn default() -> Self {
        BuildOptions {
            max_memory: 4 << 30,
            progress: None,
        }
    }
}

/// What the build did, for its summary line.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BuildStats {
    /// (brick, face) pairs examined.
    pub brick_face_pairs: u64,
    /// Bricks touched by some face (stored or not).
    pub bricks_touched: u64,
    /// Exact point–triangle distances evaluated.
    pub distance_evaluations: u64,
}

/// Builds the grid (see the module doc).
pub fn build(
    mesh: TriMesh,
    params: &GridParams,
    options: &BuildOptions,
) -> Result<(DistanceGrid, BuildStats), GridError> {
    params.validate()?;
    let bounds = mesh
        .bounds()
        .ok_or_else(|| GridError::Params("the mesh has no triangles".into()))?;
    let s = params.cell_size;
    let r = params.half_diagonal();
    let magnitude = bounds.min.abs().max().max(bounds.max.abs().max()) + params.band;
    let eps = 1e-6 * s + 1e-12 * magnitude;
    let reach = params.band + 3.0 * r + 2.0 * eps;

    // Grid over the bounds grown by the band; a point exactly on the far face is inside.
    let grown = bounds.expanded(params.band);
    let origin = grown.min;
    let mut dims = [0u32; 3];
    for k in 0..3 {
        let n = ((grown.max[k] - origin[k]) / s).floor() + 1.0;
        if n >= u32::MAX as f64 {
            return Err(GridError::Params(format!(
                "cell size {s} m is too small for a {:.1} m wide mesh (more than 2^32 cells along an axis)",
                grown.max[k] - grown.min[k]
            )));
        }
        dims[k] = n as u32;
    }
    let nb = brick_dims(dims);
    if super::total_bricks(dims).is_none() {
        return Err(GridError::Params(format!(
            "cell size {s} m is too small for a mesh spanning {:.1} × {:.1} × {:.1} m (the grid's box would have more than 2^71 cells)",
            grown.max.x - grown.min.x,
            grown.max.y - grown.min.y,
            grown.max.z - grown.min.z
        )));
    }
    let base_bytes = mesh.vertices.len() as u64 * 48 + mesh.triangles.len() as u64 * 228;
    let too_large = |needed: u64, exact: bool| GridError::TooLarge {
        needed,
        limit: options.max_memory,
        exact,
    };
    if base_bytes > options.max_memory {
        return Err(too_large(base_bytes, true));
    }

    // First, from the band volume alone (O(faces)): cells ≈ area · 2(band + r) / s³, each with
    // a 4-byte offset and at least one 4-byte candidate.
    let area = mesh.area();
    let band_cells = (area * 2.0 * (params.band + r) / (s * s * s)).ceil();
    let volume_estimate = base_bytes as f64 + 8.0 * band_cells;
    if volume_estimate > options.max_memory as f64 {
        return Err(too_large(
            volume_estimate.min(u64::MAX as f64) as u64,
            false,
        ));
    }
    let band_cells = band_cells as u64;

    let (corners, boxes) = super::face_corners(&mesh);
    let geometry = Geometry {
        origin,
        s,
        dims,
        nb,
    };

    // 1. Bricks near each face: counted first, so that their list is refused before allocating.
    let pair_count: u64 = (0..corners.len())
        .into_par_iter()
        .map(|f| {
            let mut n = 0u64;
            geometry.bricks_near(&corners[f], &boxes[f], reach, |_| n += 1);
            n
        })
        .sum();
    let pairs_bytes = pair_count * 16;
    if base_bytes + pairs_bytes > options.max_memory {
        return Err(too_large(base_bytes + pairs_bytes, false));
    }
    let mut pairs: Vec<(u64, u32)> = (0..corners.len())
        .into_par_iter()
        .flat_map_iter(|f| {
            let mut keys = Vec::new();
            geometry.bricks_near(&corners[f], &boxes[f], reach, |key| {
                keys.push((key, f as u32))
            });
            keys
        })
        .collect();
    // Pairs are unique, so the unstable sort is deterministic.
    pairs.par_sort_unstable();

    // 2. Each brick's face list is a run of `pairs`.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut start = 0;
    while start < pairs.len() {
        let key = pairs[start].0;
        let mut end = start + 1;
        while end < pairs.len() && pairs[end].0 == key {
            end += 1;
        }
        runs.push((start, end));
        start = end;
    }

    // Before any cell is computed: the table of the touched bricks (an upper bound of the stored
    // ones) plus one candidate per cell of the band volume (a lower bound of the candidates).
    let table_bytes = runs.len() as u64 * (8 + 4 * BRICK_CELLS as u64);
    let cells_estimate = band_cells.min(runs.len() as u64 * BRICK_CELLS as u64);
    let estimate = base_bytes + table_bytes + 4 * cells_estimate;
    if estimate > options.max_memory {
        return Err(too_large(estimate, false));
    }

    // 3. Per brick, with the candidates' bytes counted as they are produced: the build stops
    // as soon as the running total passes the limit, and reports the extrapolated total.
    let thresholds = Thresholds {
        store2: (params.band + r + eps).powi(2),
        slack: eps,
    };
    let planes = corners
        .iter()
        .map(|[a, b, c]| {
            let n = (b - a).cross(&(c - a)).normalize();
            (n, n.dot(a), 0.5 * s * n.abs().sum())
        })
        .collect();
    let face_data = FaceData {
        corners,
        boxes,
        planes,
    };
    let produced = AtomicU64::new(base_bytes + table_bytes);
    let done = AtomicU64::new(0);
    let evaluations = AtomicU64::new(0);
    let over = AtomicBool::new(false);
    let total_runs = runs.len() as u64;
    let results: Vec<Option<BrickCells>> = runs
        .par_iter()
        .map_init(Scratch::default, |scratch, &(start, end)| {
            if over.load(Ordering::Relaxed) {
                return None;
            }
            let key = pairs[start].0;
            scratch.faces.clear();
            scratch
                .faces
                .extend(pairs[start..end].iter().map(|&(_, f)| f));
            let faces = std::mem::take(&mut scratch.faces);
            let (cells, evaluated) =
                geometry.brick_cells(key, &faces, &face_data, &thresholds, scratch);
            scratch.faces = faces;
            evaluations.fetch_add(evaluated, Ordering::Relaxed);
            let bytes = cells.as_ref().map_or(0, |c| c.faces.len() as u64 * 4);
            let total = produced.fetch_add(bytes, Ordering::Relaxed) + bytes;
            if total > options.max_memory {
                over.store(true, Ordering::Relaxed);
            }
            let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(progress) = options.progress {
                if finished % 256 == 0 || finished == total_runs {
                    progress(finished, total_runs);
                }
            }
            cells
        })
        .collect();
    if over.load(Ordering::Relaxed) {
        let finished = done.load(Ordering::Relaxed).max(1);
        let so_far = produced.load(Ordering::Relaxed) - base_bytes - table_bytes;
        let extrapolated = base_bytes + table_bytes + so_far / finished * total_runs;
        return Err(too_large(extrapolated.max(options.max_memory + 1), false));
    }
    let stats = BuildStats {
        brick_face_pairs: pairs.len() as u64,
        bricks_touched: runs.len() as u64,
        distance_evaluations: evaluations.load(Ordering::Relaxed),
    };
    drop(pairs);

    // 4. Concatenation, in brick order.
    let stored = results.iter().filter(|r| r.is_some()).count();
    let total_candidates: usize = results.iter().flatten().map(|c| c.faces.len()).sum();
    if total_candidates > u32::MAX as usize {
        return Err(too_large(total_candidates as u64 * 4, true));
    }
    let mut brick_keys = Vec::with_capacity(stored);
    let mut cell_start = Vec::with_capacity(stored * BRICK_CELLS + 1);
    let mut candidates = Vec::with_capacity(total_candidates);
    for cells in results.into_iter().flatten() {
        brick_keys.push(cells.key);
        let base = candidates.len() as u32;
        cell_start.extend(cells.starts.iter().map(|&o| base + o));
        candidates.extend_from_slice(&cells.faces);
    }
    cell_start.push(candidates.len() as u32);
    let normals = Pseudonormals::of(&mesh);
    let grid = DistanceGrid {
        params: *params,
        origin,
        dims,
        mesh_hash: mesh.hash(),
        mesh,
        normals,
        brick_lookup: super::BrickLookup::new(
            &brick_keys,
            super::total_bricks(dims).unwrap_or(u64::MAX),
        ),
        brick_keys,
        cell_start,
        candidates,
        corners: face_data.corners,
        boxes: face_data.boxes,
        volume_map: None,
        mesh_report: None,
        winding_sign: None,
    };
    Ok((grid, stats))
}

/// The grid's lattice: where cells and bricks are.
pub(crate) struct Geometry {
    pub origin: Vec3,
    pub s: f64,
    pub dims: [u32; 3],
    pub nb: [u64; 3],
}

struct Thresholds {
    /// Squared storage threshold `(band + r + ε)²`.
    store2: f64,
    /// `ε`, added to upper bounds.
    slack: f64,
}

/// Per-face data of the build.
struct FaceData {
    corners: Vec<[Vec3; 3]>,
    boxes: Vec<Aabb>,
    /// Unit normal `n`, offset `n·a` and the half-cell's support `(s/2)(|n_x| + |n_y| + |n_z|)`:
    /// a cell box with centre `c` is at least `|n·c − offset| − support` from the plane.
    planes: Vec<(Vec3, f64, f64)>,
}

/// Squared distance between two boxes (0 if they overlap).
fn box_gap_squared(a: &Aabb, b: &Aabb) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let gap = (b.min[k] - a.max[k]).max(a.min[k] - b.max[k]).max(0.0);
        d2 += gap * gap;
    }
    d2
}

/// One brick's cells: offsets (relative to its first candidate) and candidates.
struct BrickCells {
    key: u64,
    starts: Vec<u32>,
    faces: Vec<u32>,
}

/// Per-thread buffers reused across bricks.
#[derive(Default)]
struct Scratch {
    /// (local cell, candidate face, squared distance from the centre), in face order.
    pairs: Vec<(u16, u32, f64)>,
    sorted: Vec<(f64, u32)>,
    faces: Vec<u32>,
    counts: Vec<u32>,
    next: Vec<u32>,
    nearest2: Vec<f64>,
    nearest: Vec<u32>,
    upper: Vec<f64>,
}

impl Geometry {
    /// Cell index range `[lo, hi]` along axis `k` of centres within `[min, max]`, clamped to
    /// `[first, last]`. Widened by a tolerance far above rounding (1e-6 of a cell): a centre
    /// that a later exact test would accept is never left out.
    fn centre_range(&self, k: usize, min: f64, max: f64, first: i64, last: i64) -> (i64, i64) {
        let (lo, hi) = (
            (min - self.origin[k]) / self.s - 0.5,
            (max - self.origin[k]) / self.s - 0.5,
        );
        let lo = (lo - 1e-6 - 1e-12 * lo.abs()).ceil() as i64;
        let hi = (hi + 1e-6 + 1e-12 * hi.abs()).floor() as i64;
        (lo.max(first), hi.min(last))
    }

    /// Calls `emit` with the key of every brick with a cell centre possibly within `reach` of the
    /// triangle.
    pub(crate) fn bricks_near(
        &self,
        t: &[Vec3; 3],
        aabb: &Aabb,
        reach: f64,
        mut emit: impl FnMut(u64),
    ) {
        let grown = aabb.expanded(reach);
        let b = BRICK as f64;
        let mut range = [(0i64, 0i64); 3];
        for (k, range) in range.iter_mut().enumerate() {
            let last = self.dims[k] as i64 - 1;
            let (lo, hi) = self.centre_range(k, grown.min[k], grown.max[k], 0, last);
            *range = (lo / BRICK as i64, hi / BRICK as i64);
        }
        // Centres of a brick's cells lie in a box of edge 7s: half-diagonal (√3/2)·7s.
        let half = 0.5 * 3f64.sqrt() * (b - 1.0) * self.s;
        let limit2 = (reach + half).powi(2);
        for bz in range[2].0..=range[2].1 {
            for by in range[1].0..=range[1].1 {
                for bx in range[0].0..=range[0].1 {
                    let centre = self.origin
                        + Vec3::new(bx as f64 + 0.5, by as f64 + 0.5, bz as f64 + 0.5)
                            * (b * self.s);
                    if aabb.distance_squared(&centre) <= limit2
                        && distance_squared_to_triangle(&centre, t) <= limit2
                    {
                        emit((bz as u64 * self.nb[1] + by as u64) * self.nb[0] + bx as u64);
                    }
                }
            }
        }
    }

    /// The stored cells of one brick from its face list (ascending); `None` if none is stored.
    /// Also returns the number of exact distances evaluated.
    ///
    /// Pass 1 finds, for every cell centre within `band + r` of the surface, its distance `d_c`
    /// and nearest face `g`. Pass 2 keeps, for each stored cell, the faces `f` of the brick's
    /// list whose lower bound `LB_f` (the larger of the cell box's distances to `f`'s bounding
    /// box and to `f`'s plane) is at most the upper bound `UB = max over the 8 cell corners of
    /// dist(corner, g)` (distance to a triangle is convex, so its maximum over the box is at a
    /// corner): a face that is nearest at some point `p` of the cell has
    /// `LB_f ≤ dist(p, f) ≤ dist(p, g) ≤ UB`.
    fn brick_cells(
        &self,
        key: u64,
        faces: &[u32],
        mesh: &FaceData,
        th: &Thresholds,
        scratch: &mut Scratch,
    ) -> (Option<BrickCells>, u64) {
        let bx = key % self.nb[0];
        let by = (key / self.nb[0]) % self.nb[1];
        let bz = key / (self.nb[0] * self.nb[1]);
        let first = [bx, by, bz].map(|b| (b * BRICK as u64) as i64);
        let last: [i64; 3] =
            std::array::from_fn(|k| (first[k] + BRICK as i64 - 1).min(self.dims[k] as i64 - 1));
        let half = 0.5 * self.s;
        let centre = |x: i64, y: i64, z: i64| {
            self.origin + Vec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5) * self.s
        };
        let local = |x: i64, y: i64, z: i64| {
            ((z - first[2]) as usize * BRICK + (y - first[1]) as usize) * BRICK
                + (x - first[0]) as usize
        };
        let mut evaluated = 0u64;

        // Pass 1: nearest face of each cell centre within `store` (ties: smallest index).
        let store = th.store2.sqrt();
        scratch.nearest2.clear();
        scratch.nearest2.resize(BRICK_CELLS, f64::INFINITY);
        scratch.nearest.clear();
        scratch.nearest.resize(BRICK_CELLS, u32::MAX);
        for &f in faces {
            let aabb = &mesh.boxes[f as usize];
            let t = &mesh.corners[f as usize];
            let grown = aabb.expanded(store);
            let r: [(i64, i64); 3] = std::array::from_fn(|k| {
                self.centre_range(k, grown.min[k], grown.max[k], first[k], last[k])
            });
            for z in r[2].0..=r[2].1 {
                for y in r[1].0..=r[1].1 {
                    for x in r[0].0..=r[0].1 {
                        let c = centre(x, y, z);
                        let l = local(x, y, z);
                        let bound = aabb.distance_squared(&c);
                        if bound > th.store2 || bound >= scratch.nearest2[l] {
                            continue;
                        }
                        evaluated += 1;
                        let d2 = distance_squared_to_triangle(&c, t);
                        if d2 <= th.store2 && d2 < scratch.nearest2[l] {
                            scratch.nearest2[l] = d2;
                            scratch.nearest[l] = f;
                        }
                    }
                }
            }
        }
        if scratch.nearest.iter().all(|&g| g == u32::MAX) {
            return (None, evaluated);
        }

        // Upper bound of the distance to the surface over each stored cell.
        scratch.upper.clear();
        scratch.upper.resize(BRICK_CELLS, f64::NEG_INFINITY);
        let mut upper_max = 0.0f64;
        for z in first[2]..=last[2] {
            for y in first[1]..=last[1] {
                for x in first[0]..=last[0] {
                    let l = local(x, y, z);
                    let g = scratch.nearest[l];
                    if g == u32::MAX {
                        continue;
                    }
                    let c = centre(x, y, z);
                    let t = &mesh.corners[g as usize];
                    let mut worst = 0.0f64;
                    for corner in 0..8 {
                        let offset = Vec3::new(
                            if corner & 1 == 0 { -half } else { half },
                            if corner & 2 == 0 { -half } else { half },
                            if corner & 4 == 0 { -half } else { half },
                        );
                        worst = worst.max(distance_squared_to_triangle(&(c + offset), t));
                    }
                    evaluated += 8;
                    let ub = worst.sqrt() + th.slack;
                    scratch.upper[l] = ub;
                    upper_max = upper_max.max(ub);
                }
            }
        }

        // Pass 2: candidates, pushed in face order (then stably grouped by cell).
        scratch.pairs.clear();
        let extent = Vec3::repeat(half);
        for &f in faces {
            let aabb = &mesh.boxes[f as usize];
            let (normal, offset, support) = mesh.planes[f as usize];
            let grown = aabb.expanded(upper_max + half);
            let r: [(i64, i64); 3] = std::array::from_fn(|k| {
                self.centre_range(k, grown.min[k], grown.max[k], first[k], last[k])
            });
            for z in r[2].0..=r[2].1 {
                for y in r[1].0..=r[1].1 {
                    for x in r[0].0..=r[0].1 {
                        let l = local(x, y, z);
                        let ub = scratch.upper[l];
                        if ub < 0.0 {
                            continue;
                        }
                        // The nearest face of the centre is always a candidate.
                        // Sort key: the nearest face of the centre first, then by the
                        // distance from the centre to the face's box (ties by index).
                        let mut key = -1.0;
                        if scratch.nearest[l] != f {
                            let c = centre(x, y, z);
                            let cell = Aabb {
                                min: c - extent,
                                max: c + extent,
                            };
                            if box_gap_squared(&cell, aabb) > ub * ub
                                || (normal.dot(&c) - offset).abs() - support > ub
                            {
                                continue;
                            }
                            key = aabb.distance_squared(&c);
                        }
                        scratch.pairs.push((l as u16, f, key));
                    }
                }
            }
        }
        // Counting sort by cell, stable: faces stay ascending within a cell.
        scratch.counts.clear();
        scratch.counts.resize(BRICK_CELLS + 1, 0);
        for &(l, _, _) in &scratch.pairs {
            scratch.counts[l as usize + 1] += 1;
        }
        for k in 0..BRICK_CELLS {
            scratch.counts[k + 1] += scratch.counts[k];
        }
        scratch.sorted.clear();
        scratch.sorted.resize(scratch.pairs.len(), (0.0, 0));
        scratch.next.clear();
        scratch
            .next
            .extend_from_slice(&scratch.counts[..BRICK_CELLS]);
        for &(l, f, d2) in &scratch.pairs {
            scratch.sorted[scratch.next[l as usize] as usize] = (d2, f);
            scratch.next[l as usize] += 1;
        }
        // Within a cell: nearest to the centre first (ties by index; no NaN here).
        for k in 0..BRICK_CELLS {
            let cell =
                &mut scratch.sorted[scratch.counts[k] as usize..scratch.counts[k + 1] as usize];
            cell.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        let out: Vec<u32> = scratch.sorted.iter().map(|&(_, f)| f).collect();
        (
            Some(BrickCells {
                key,
                starts: scratch.counts[..BRICK_CELLS].to_vec(),
                faces: out,
            }),
            evaluated,
        )
    }
}

//! Bounding-volume hierarchy over a static triangle mesh, for segment queries.
//!
//! Why it exists: the intersection method of collision (METHOD.md 4.1, Eq 19) intersects every
//! particle's step segment with the model; a loop over all faces would cost O(faces) per particle.
//! The BVH answers "first triangle hit by `origin + t·dir`, `t ∈ [t_min, t_max]`" in about
//! O(log faces).
//!
//! Construction: binned surface-area heuristic (16 bins on each axis, leaves of at most 4
//! triangles), sequential and deterministic (0.22 s for 118 k triangles, 28 ms for the 22 k of
//! the benchmark city, one thread of the shared 2-core machine: `cargo bench --bench collision`). Nodes are flattened in depth-first order (left child follows its
//! parent), triangles are stored in leaf order with precomputed edges and unit normals.
//!
//! Triangle test: Möller–Trumbore in f64 with a "watertight-ish" epsilon policy: barycentric
//! coordinates are accepted down to `−1e-9` (and `u + v` up to `1 + 1e-9`), so a segment through a
//! shared edge or vertex hits at least one of the adjacent triangles (possibly several: the first
//! hit is the smallest `t`, ties broken by the smallest [`FaceId`], so the answer is unique and
//! equals [`Bvh::first_hit_brute_force`]). Node boxes are padded to cover that tolerance. A
//! segment parallel to a triangle's plane (|det| below `1e-14` of its scale) never hits it.
//!
//! Degenerate triangles (zero area, e.g. collapsed faces of an OBJ export) cannot be hit and are
//! skipped at build; [`Bvh::skipped_degenerate`] counts them.
//!
//! Not here: closest-point queries, refitting (the model is static), a parallel build.

use crate::geometry::{FaceId, Vec3};

/// Barycentric tolerance of the triangle test (see the module docs).
const BARY_EPS: f64 = 1e-9;
/// Triangles per leaf.
const LEAF_SIZE: usize = 4;
/// Bins of the SAH sweep.
const BINS: usize = 16;
/// Deeper nodes become leaves; keeps the traversal stack fixed-size.
const MAX_DEPTH: usize = 60;

/// A bad triangle list.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BvhError {
    #[error("triangle {face} refers to vertex {index}, but the mesh has {vertex_count} vertices")]
    IndexOutOfRange {
        face: usize,
        index: u32,
        vertex_count: usize,
    },
    #[error("vertex {index} has a non-finite coordinate")]
    NonFiniteVertex { index: usize },
}

/// A segment's first hit.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct SegmentHit {
    /// Parameter along the query: the hit point is `origin + t·dir`.
    pub t: f64,
    /// The triangle hit (index in the input triangle list).
    pub face: FaceId,
    /// Unit geometric normal of the triangle, from its winding (outward for an outward-wound mesh).
    pub normal: Vec3,
}

#[derive(Copy, Clone, Debug)]
struct Node {
    min: [f64; 3],
    max: [f64; 3],
    /// Leaf: first triangle; interior: index of the right child (the left one is `self + 1`).
    offset: u32,
    /// Triangles in the leaf; 0 for an interior node.
    count: u32,
}

#[derive(Copy, Clone, Debug)]
struct Tri {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    normal: Vec3,
    /// |e1 × e2|, the scale of the parallel test.
    double_area: f64,
    face: FaceId,
}

/// The hierarchy; immutable once built, shared by all threads.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Tri>,
    skipped: usize,
}

/// Möller–Trumbore: `Some((t, u, v))` when `origin + t·dir` hits the triangle `v0, v0+e1, v0+e2`
/// with `t ∈ [t_min, t_max]`, under the module's barycentric tolerance.
#[inline]
pub fn intersect_triangle(
    origin: &Vec3,
    dir: &Vec3,
    v0: &Vec3,
    e1: &Vec3,
    e2: &Vec3,
    t_min: f64,
    t_max: f64,
) -> Option<(f64, f64, f64)> {
    let pvec = dir.cross(e2);
    let det = e1.dot(&pvec);
    let scale = e1.cross(e2).norm() * dir.norm();
    tri_hit(origin, dir, v0, e1, e2, pvec, det, scale, t_min, t_max)
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn tri_hit(
    origin: &Vec3,
    dir: &Vec3,
    v0: &Vec3,
    e1: &Vec3,
    e2: &Vec3,
    pvec: Vec3,
    det: f64,
    scale: f64,
    t_min: f64,
    t_max: f64,
) -> Option<(f64, f64, f64)> {
    // Parallel (or degenerate) within roundoff: a segment in the plane does not enter the face.
    if det.is_nan() || det.abs() <= 1e-14 * scale {
        return None;
    }
    let inv_det = 1.0 / det;
    let tvec = origin - v0;
    let u = tvec.dot(&pvec) * inv_det;
    if !(-BARY_EPS..=1.0 + BARY_EPS).contains(&u) {
        return None;
    }
    let qvec = tvec.cross(e1);
    let v = dir.dot(&qvec) * inv_det;
    if v < -BARY_EPS || u + v > 1.0 + BARY_EPS {
        return None;
    }
    let t = e2.dot(&qvec) * inv_det;
    if t < t_min || t > t_max {
        return None;
    }
    Some((t, u, v))
}

impl Tri {
    #[inline]
    fn hit(&self, origin: &Vec3, dir: &Vec3, dir_norm: f64, t_min: f64, t_max: f64) -> Option<f64> {
        let pvec = dir.cross(&self.e2);
        let det = self.e1.dot(&pvec);
        tri_hit(
            origin,
            dir,
            &self.v0,
            &self.e1,
            &self.e2,
            pvec,
            det,
            self.double_area * dir_norm,
            t_min,
            t_max,
        )
        .map(|(t, _, _)| t)
    }
}

struct BuildItem {
    min: Vec3,
    max: Vec3,
    centroid: Vec3,
    tri: Tri,
}

impl Bvh {
    /// Builds the hierarchy over `triangles` (indices into `vertices`). Errors on an index out of
    /// range or a non-finite vertex; skips zero-area triangles.
    pub fn build(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Result<Bvh, BvhError> {
        if let Some(index) = vertices
            .iter()
            .position(|v| !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite()))
        {
            return Err(BvhError::NonFiniteVertex { index });
        }
        let mut items = Vec::with_capacity(triangles.len());
        let mut skipped = 0;
        for (face, tri) in triangles.iter().enumerate() {
            let mut p = [Vec3::zeros(); 3];
            for (k, &index) in tri.iter().enumerate() {
                p[k] = *vertices
                    .get(index as usize)
                    .ok_or(BvhError::IndexOutOfRange {
                        face,
                        index,
                        vertex_count: vertices.len(),
                    })?;
            }
            let e1 = p[1] - p[0];
            let e2 = p[2] - p[0];
            let cross = e1.cross(&e2);
            let double_area = cross.norm();
            let longest = e1.norm().max(e2.norm()).max((p[2] - p[1]).norm());
            if double_area.is_nan() || double_area <= 1e-14 * longest * longest {
                skipped += 1;
                continue;
            }
            let min = p[0].inf(&p[1]).inf(&p[2]);
            let max = p[0].sup(&p[1]).sup(&p[2]);
            items.push(BuildItem {
                min,
                max,
                centroid: (min + max) * 0.5,
                tri: Tri {
                    v0: p[0],
                    e1,
                    e2,
                    normal: cross / double_area,
                    double_area,
                    face: FaceId(face as u32),
                },
            });
        }
        let (lo, hi) = items.iter().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), it| (lo.inf(&it.min), hi.sup(&it.max)),
        );
        // Padding covering the barycentric tolerance and roundoff of the slab test.
        let pad = if items.is_empty() {
            0.0
        } else {
            1e-7 * (hi - lo).norm() + 1e-300
        };
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * items.len() / LEAF_SIZE + 1),
            tris: Vec::with_capacity(items.len()),
            skipped,
        };
        if !items.is_empty() {
            bvh.build_node(&mut items, 0, pad);
        }
        Ok(bvh)
    }

    fn build_node(&mut self, items: &mut [BuildItem], depth: usize, pad: f64) {
        let (lo, hi) = items.iter().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), it| (lo.inf(&it.min), hi.sup(&it.max)),
        );
        let index = self.nodes.len();
        self.nodes.push(Node {
            min: [lo.x - pad, lo.y - pad, lo.z - pad],
            max: [hi.x + pad, hi.y + pad, hi.z + pad],
            offset: 0,
            count: 0,
        });
        let split = if items.len() <= LEAF_SIZE || depth >= MAX_DEPTH {
            None
        } else {
            sah_split(items)
        };
        match split {
            None => {
                self.nodes[index].offset = self.tris.len() as u32;
                self.nodes[index].count = items.len() as u32;
                self.tris.extend(items.iter().map(|it| it.tri));
            }
            Some(mid) => {
                let (left, right) = items.split_at_mut(mid);
                self.build_node(left, depth + 1, pad);
                self.nodes[index].offset = self.nodes.len() as u32;
                self.build_node(right, depth + 1, pad);
            }
        }
    }

    /// Number of triangles stored (input triangles minus the degenerate ones).
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Number of zero-area triangles skipped at build.
    pub fn skipped_degenerate(&self) -> usize {
        self.skipped
    }

    /// Number of nodes of the flattened tree.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// First triangle hit by `origin + t·dir`, `t ∈ [t_min, t_max]`, among those whose unit normal
    /// `accept` approves (e.g. "the segment enters the solid through it"). Smallest `t` wins, ties
    /// go to the smallest face id. Allocation-free (fixed-size stack).
    pub fn first_hit(
        &self,
        origin: &Vec3,
        dir: &Vec3,
        t_min: f64,
        t_max: f64,
        accept: impl Fn(&Vec3) -> bool,
    ) -> Option<SegmentHit> {
        if self.nodes.is_empty() {
            return None;
        }
        let dir_norm = dir.norm();
        let inv = [1.0 / dir.x, 1.0 / dir.y, 1.0 / dir.z];
        let o = [origin.x, origin.y, origin.z];
        let mut best: Option<(f64, &Tri)> = None;
        let mut best_t = t_max;
        let mut stack = [0u32; MAX_DEPTH + 4];
        let mut top = 0usize;
        slab(&self.nodes[0], &o, &inv, t_min, best_t)?;
        stack[top] = 0;
        top += 1;
        while top > 0 {
            top -= 1;
            let ni = stack[top] as usize;
            let node = &self.nodes[ni];
            // The box may have been reached before a closer hit was found.
            if slab(node, &o, &inv, t_min, best_t).is_none() {
                continue;
            }
            if node.count > 0 {
                let start = node.offset as usize;
                for tri in &self.tris[start..start + node.count as usize] {
                    if let Some(t) = tri.hit(origin, dir, dir_norm, t_min, best_t) {
                        let better = match best {
                            None => true,
                            Some((bt, bf)) => t < bt || (t == bt && tri.face < bf.face),
                        };
                        if better && accept(&tri.normal) {
                            best = Some((t, tri));
                            best_t = t;
                        }
                    }
                }
            } else {
                let left = ni + 1;
                let right = node.offset as usize;
                let tl = slab(&self.nodes[left], &o, &inv, t_min, best_t);
                let tr = slab(&self.nodes[right], &o, &inv, t_min, best_t);
                // Push the farther child first so the nearer one is visited first.
                let mut push = |i: usize| {
                    stack[top] = i as u32;
                    top += 1;
                };
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        if a <= b {
                            push(right);
                            push(left);
                        } else {
                            push(left);
                            push(right);
                        }
                    }
                    (Some(_), None) => push(left),
                    (None, Some(_)) => push(right),
                    (None, None) => {}
                }
            }
        }
        best.map(|(t, tri)| SegmentHit {
            t,
            face: tri.face,
            normal: tri.normal,
        })
    }

    /// The same answer as [`Bvh::first_hit`] by testing every triangle: the reference of the
    /// tests, O(faces).
    pub fn first_hit_brute_force(
        &self,
        origin: &Vec3,
        dir: &Vec3,
        t_min: f64,
        t_max: f64,
        accept: impl Fn(&Vec3) -> bool,
    ) -> Option<SegmentHit> {
        let dir_norm = dir.norm();
        let mut best: Option<(f64, &Tri)> = None;
        for tri in &self.tris {
            if let Some(t) = tri.hit(origin, dir, dir_norm, t_min, t_max) {
                let better = match best {
                    None => true,
                    Some((bt, bf)) => t < bt || (t == bt && tri.face < bf.face),
                };
                if better && accept(&tri.normal) {
                    best = Some((t, tri));
                }
            }
        }
        best.map(|(t, tri)| SegmentHit {
            t,
            face: tri.face,
            normal: tri.normal,
        })
    }
}

/// Entry parameter of the ray into the node's box within `[t_min, t_max]`, if it meets it.
/// Zero direction components give infinite inverses; `f64::min`/`max` skip the NaN of `0·∞`
/// (origin on a slab plane), which then counts as inside that slab.
#[inline]
fn slab(node: &Node, o: &[f64; 3], inv: &[f64; 3], t_min: f64, t_max: f64) -> Option<f64> {
    let mut near = t_min;
    let mut far = t_max;
    for k in 0..3 {
        let a = (node.min[k] - o[k]) * inv[k];
        let b = (node.max[k] - o[k]) * inv[k];
        near = near.max(a.min(b));
        far = far.min(a.max(b));
    }
    (near <= far).then_some(near)
}

/// Binned SAH over the three axes; partitions `items` in place and returns the split index, or
/// `None` when a leaf is cheaper (or all centroids coincide and the node is small).
fn sah_split(items: &mut [BuildItem]) -> Option<usize> {
    let (clo, chi) = items.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), it| (lo.inf(&it.centroid), hi.sup(&it.centroid)),
    );
    let extent = chi - clo;
    let n = items.len();
    let mut best: Option<(f64, usize, usize)> = None; // (cost, axis, bin boundary)
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let mut count = [0usize; BINS];
        let mut bmin = [Vec3::repeat(f64::INFINITY); BINS];
        let mut bmax = [Vec3::repeat(f64::NEG_INFINITY); BINS];
        let scale = BINS as f64 / extent[axis];
        for it in items.iter() {
            let b = bin_of(it.centroid[axis], clo[axis], scale);
            count[b] += 1;
            bmin[b] = bmin[b].inf(&it.min);
            bmax[b] = bmax[b].sup(&it.max);
        }
        // Sweep from the right to get suffix areas, then from the left.
        let mut right_area = [0.0; BINS];
        let mut right_count = [0usize; BINS];
        let (mut lo, mut hi, mut c) = (
            Vec3::repeat(f64::INFINITY),
            Vec3::repeat(f64::NEG_INFINITY),
            0,
        );
        for b in (1..BINS).rev() {
            lo = lo.inf(&bmin[b]);
            hi = hi.sup(&bmax[b]);
            c += count[b];
            right_area[b] = half_area(&lo, &hi);
            right_count[b] = c;
        }
        let (mut lo, mut hi, mut c) = (
            Vec3::repeat(f64::INFINITY),
            Vec3::repeat(f64::NEG_INFINITY),
            0,
        );
        for b in 0..BINS - 1 {
            lo = lo.inf(&bmin[b]);
            hi = hi.sup(&bmax[b]);
            c += count[b];
            let rc = right_count[b + 1];
            if c == 0 || rc == 0 {
                continue;
            }
            let cost = c as f64 * half_area(&lo, &hi) + rc as f64 * right_area[b + 1];
            if best.is_none_or(|(bc, _, _)| cost < bc) {
                best = Some((cost, axis, b + 1));
            }
        }
    }
    let Some((cost, axis, boundary)) = best else {
        // All centroids coincide: split in the middle if the node is too big for a leaf.
        return (n > 4 * LEAF_SIZE).then_some(n / 2);
    };
    let (lo, hi) = items.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), it| (lo.inf(&it.min), hi.sup(&it.max)),
    );
    // Leaf cost n·A against traversal (≈1 triangle test) + the children.
    let leaf_cost = n as f64 * half_area(&lo, &hi);
    if n <= 4 * LEAF_SIZE && cost + half_area(&lo, &hi) >= leaf_cost {
        return None;
    }
    let scale = BINS as f64 / extent[axis];
    let mut i = 0;
    let mut j = n;
    while i < j {
        if bin_of(items[i].centroid[axis], clo[axis], scale) < boundary {
            i += 1;
        } else {
            j -= 1;
            items.swap(i, j);
        }
    }
    (i > 0 && i < n).then_some(i)
}

#[inline]
fn bin_of(c: f64, lo: f64, scale: f64) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

#[inline]
fn half_area(lo: &Vec3, hi: &Vec3) -> f64 {
    let d = hi - lo;
    d.x * d.y + d.y * d.z + d.z * d.x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        (v, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn segment_through_shared_diagonal_hits_lowest_face() {
        let (v, t) = square();
        let bvh = Bvh::build(&v, &t).unwrap();
        // Through the diagonal (0,0)-(1,1): both triangles are hit at t = 0.5; face 0 wins.
        let o = Vec3::new(0.5, 0.5, 1.0);
        let d = Vec3::new(0.0, 0.0, -2.0);
        let hit = bvh.first_hit(&o, &d, 0.0, 1.0, |_| true).unwrap();
        assert_eq!(hit.face, FaceId(0));
        assert_eq!(hit.t, 0.5);
        assert_eq!(hit.normal, Vec3::new(0.0, 0.0, 1.0));
        // Through a vertex.
        let o = Vec3::new(0.0, 0.0, 1.0);
        assert!(bvh.first_hit(&o, &d, 0.0, 1.0, |_| true).is_some());
        // In the plane: no hit, no NaN.
        let o = Vec3::new(-1.0, 0.5, 0.0);
        let d = Vec3::new(3.0, 0.0, 0.0);
        assert!(bvh.first_hit(&o, &d, 0.0, 1.0, |_| true).is_none());
    }

    #[test]
    fn bad_meshes_are_refused_or_skipped() {
        let (v, _) = square();
        assert_eq!(
            Bvh::build(&v, &[[0, 1, 7]]).unwrap_err(),
            BvhError::IndexOutOfRange {
                face: 0,
                index: 7,
                vertex_count: 4
            }
        );
        let bvh = Bvh::build(&v, &[[0, 1, 1], [0, 1, 2]]).unwrap();
        assert_eq!((bvh.triangle_count(), bvh.skipped_degenerate()), (1, 1));
        let mut nan = v.clone();
        nan[2].y = f64::NAN;
        assert!(Bvh::build(&nan, &[[0, 1, 2]]).is_err());
        let empty = Bvh::build(&[], &[]).unwrap();
        assert!(empty
            .first_hit(&Vec3::zeros(), &Vec3::x(), 0.0, 1.0, |_| true)
            .is_none());
    }
}

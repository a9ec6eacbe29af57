//! The generalised winding number of a triangle soup: exact, and fast by a tree of dipoles.
//!
//! Why it exists: the sign of the nearest feature's pseudonormal is wrong next to flipped faces,
//! inside overlapping closed shells (the nearest face may be another shell's buried wall) and
//! near holes. The winding number (Jacobson, Kavan & Sorkine-Hornung 2013, "Robust inside-outside
//! segmentation using generalized winding numbers") is 1 inside a closed, outward-wound surface
//! and 0 outside, adds up over overlapping shells (2 where two solids overlap), and degrades
//! gracefully at holes (fractional values, ½ across the middle of a hole): inside is
//! `w ≥ ½`.
//!
//! - Exact: `w(p) = Σ_f Ω_f(p) / 4π`, with the signed solid angle of each triangle by
//!   Van Oosterom & Strackee (1983): `tan(Ω/2) = a·(b × c) / (|a||b||c| + (a·b)|c| + (b·c)|a|
//!   + (c·a)|b|)`, `a, b, c` the corners relative to `p`, evaluated with `atan2` so that every
//!   angle up to ±2π comes out right. [`WindingTree::brute_force`] sums it in face order, O(F).
//! - Fast (Barill, Dickson, Schmidt, Levin & Jacobson 2018, "Fast winding numbers for soups and
//!   clouds"): a binary tree over the triangles (median splits of the longest axis, leaves of at
//!   most [`LEAF_SIZE`]); each node stores its area-weighted centroid `c`, the radius `r` of the
//!   ball about `c` holding its triangles, its area vector `N = Σ aₙ nₙ` and the first moment
//!   `T = Σ aₙ nₙ (x̄ₙ − c)ᵀ`. A node farther than `β·r` from `p` contributes its Taylor
//!   expansion to second order, `(N·K(y) + J(y) : T) / 4π` with `y = c − p`, `K(y) = y/|y|³`,
//!   `J(y) = (I − 3ŷŷᵀ)/|y|³` (exact for the linear term, since ∫ₙ (x − c) dA = aₙ (x̄ₙ − c)); a
//!   nearer node is opened, and leaves are summed exactly. β = [`DEFAULT_BETA`] = 2, the value
//!   the paper recommends. Measured (`tests/winding_number.rs`): largest error 0.040 in the
//!   city's grid band, 0.072 at the centre of a sphere, where every node is at the same
//!   distance and their truncation errors add up with one sign; 0.0008 and 0.0026 there at
//!   β = 10. The cost grows about as β²: about 60 k calls/s on one core at β = 2 in the city's
//!   grid band (leaves of 4 triangles: 1.8 times faster than 8, as fast as 2).
//! - [`WindingTree::inside`] is the inside test preprocess can call per grid cell: the fast
//!   value decides unless it is within [`FAST_MARGIN`] of ½; then a value at β =
//!   [`ACCURATE_BETA`] decides unless it is within [`ACCURATE_MARGIN`] of ½; then the exact sum
//!   (only points near the middle of a hole or of an open bottom get that far). It agrees with
//!   `brute_force(p) ≥ ½` wherever each value's error is below its margin (the margins are
//!   twice and four times the largest errors measured, see the constants) and the exact value
//!   is not within rounding (≈1e-12) of ½.
//!
//! Deterministic: the tree is built sequentially with a total order, and each query visits it in
//! a fixed order, so a point's value is the same bits whatever the thread count. The tree is
//! immutable and `Sync`: queries run in parallel over points. Not here: the orientation of the
//! faces (use the repaired mesh of [`super::topology`]), the closure of open models
//! ([`super::closure`]), point clouds.

use super::closure::Closure;
use super::TriMesh;
use crate::geometry::Vec3;

/// Opening parameter β of the fast evaluation: nodes nearer than β times their radius are opened.
pub const DEFAULT_BETA: f64 = 2.0;
/// Triangles per leaf.
pub const LEAF_SIZE: usize = 4;
/// [`WindingTree::inside`] trusts the fast value when it is farther than this from ½: twice the
/// largest error of the fast value measured in `tests/winding_number.rs` (0.072, at the centre
/// of a sphere, where the truncation errors of all the surrounding nodes add up; 0.040 in the
/// city's band; far smaller at most points).
pub const FAST_MARGIN: f64 = 0.15;
/// Else it evaluates again with this opening parameter...
pub const ACCURATE_BETA: f64 = 10.0;
/// ...and trusts that value when it is farther than this from ½ (more than twice the largest
/// error measured at β = 10, 0.0026 at the sphere's centre); else it sums exactly.
pub const ACCURATE_MARGIN: f64 = 0.01;

const FOUR_PI: f64 = 4.0 * std::f64::consts::PI;

/// Signed solid angle of triangle `t` seen from `p` (Van Oosterom & Strackee 1983), in
/// `[−2π, 2π]`: positive when `p` is behind the triangle (its counter-clockwise side faces away).
#[inline]
pub fn solid_angle(p: &Vec3, t: &[Vec3; 3]) -> f64 {
    let a = t[0] - p;
    let b = t[1] - p;
    let c = t[2] - p;
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let numerator = a.dot(&b.cross(&c));
    let denominator = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
    2.0 * numerator.atan2(denominator)
}

#[derive(Copy, Clone, Debug)]
struct Node {
    centre: Vec3,
    radius: f64,
    /// Σ aₙ nₙ.
    area_vector: Vec3,
    /// Σ aₙ nₙ (x̄ₙ − c)ᵀ, row-major.
    moment: [[f64; 3]; 3],
    /// Leaf: first triangle; interior: index of the right child (the left one is `self + 1`).
    offset: u32,
    /// Triangles in the leaf; 0 for an interior node.
    count: u32,
}

/// Which evaluation decided [`WindingTree::classify`].
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Evaluation {
    /// The fast value, β = [`DEFAULT_BETA`] (or the tree's β).
    Fast,
    /// The value at β = [`ACCURATE_BETA`].
    Accurate,
    /// The exact sum over every triangle.
    Exact,
}

/// The tree of [`WindingTree::winding_number`]; immutable once built.
#[derive(Clone, Debug)]
pub struct WindingTree {
    nodes: Vec<Node>,
    /// Triangles in leaf order.
    triangles: Vec<[Vec3; 3]>,
    /// Triangles in input order, for [`WindingTree::brute_force`].
    input: Vec<[Vec3; 3]>,
    beta: f64,
}

/// A triangle while building: corners, area vector, centroid.
struct Item {
    corners: [Vec3; 3],
    area_vector: Vec3,
    centroid: Vec3,
}

impl WindingTree {
    /// The tree of a model: `mesh` with the windings the repair chose (`flipped`, per face; empty
    /// for none) plus the closure's faces, with β = [`DEFAULT_BETA`].
    pub fn of_model(mesh: &TriMesh, flipped: &[bool], closure: Option<&Closure>) -> WindingTree {
        let mut triangles: Vec<[Vec3; 3]> = (0..mesh.triangles.len())
            .map(|f| {
                let [a, b, c] = mesh.triangles[f].map(|i| mesh.vertices[i as usize]);
                if flipped.get(f).copied().unwrap_or(false) {
                    [a, c, b]
                } else {
                    [a, b, c]
                }
            })
            .collect();
        if let Some(closure) = closure {
            triangles.extend_from_slice(&closure.triangles);
        }
        WindingTree::new(triangles, DEFAULT_BETA)
    }

    /// The tree over `triangles` (oriented as given) with opening parameter `beta` (clamped to at
    /// least 1: a node must not contain the point it is expanded for).
    pub fn new(triangles: Vec<[Vec3; 3]>, beta: f64) -> WindingTree {
        let mut items: Vec<Item> = triangles
            .iter()
            .map(|t| Item {
                corners: *t,
                area_vector: 0.5 * (t[1] - t[0]).cross(&(t[2] - t[0])),
                centroid: (t[0] + t[1] + t[2]) / 3.0,
            })
            .collect();
        let mut tree = WindingTree {
            nodes: Vec::with_capacity(2 * items.len() / LEAF_SIZE + 2),
            triangles: Vec::with_capacity(items.len()),
            input: triangles,
            beta: if beta.is_finite() {
                beta.max(1.0)
            } else {
                DEFAULT_BETA
            },
        };
        if !items.is_empty() {
            tree.build(&mut items);
        }
        tree
    }

    fn build(&mut self, items: &mut [Item]) {
        let index = self.nodes.len();
        // Area-weighted centroid (plain centroid of the corners if the node has no area).
        let area: f64 = items.iter().map(|it| it.area_vector.norm()).sum();
        let centre = if area > 0.0 {
            items
                .iter()
                .map(|it| it.centroid * it.area_vector.norm())
                .sum::<Vec3>()
                / area
        } else {
            items.iter().map(|it| it.centroid).sum::<Vec3>() / items.len() as f64
        };
        let mut radius: f64 = 0.0;
        let mut area_vector = Vec3::zeros();
        let mut moment = [[0.0; 3]; 3];
        for it in items.iter() {
            for corner in &it.corners {
                radius = radius.max((corner - centre).norm());
            }
            area_vector += it.area_vector;
            let d = it.centroid - centre;
            for (i, row) in moment.iter_mut().enumerate() {
                for (j, m) in row.iter_mut().enumerate() {
                    *m += it.area_vector[i] * d[j];
                }
            }
        }
        self.nodes.push(Node {
            centre,
            radius,
            area_vector,
            moment,
            offset: 0,
            count: 0,
        });
        if items.len() <= LEAF_SIZE {
            self.nodes[index].offset = self.triangles.len() as u32;
            self.nodes[index].count = items.len() as u32;
            self.triangles.extend(items.iter().map(|it| it.corners));
            return;
        }
        let (lo, hi) = items.iter().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), it| (lo.inf(&it.centroid), hi.sup(&it.centroid)),
        );
        let extent = hi - lo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = items.len() / 2;
        // A total order (ties by the other coordinates) keeps the split deterministic.
        items.select_nth_unstable_by(mid, |a, b| {
            let key = |it: &Item| {
                [
                    it.centroid[axis],
                    it.centroid[(axis + 1) % 3],
                    it.centroid[(axis + 2) % 3],
                ]
            };
            let (ka, kb) = (key(a), key(b));
            ka[0]
                .total_cmp(&kb[0])
                .then(ka[1].total_cmp(&kb[1]))
                .then(ka[2].total_cmp(&kb[2]))
        });
        let (left, right) = items.split_at_mut(mid);
        self.build(left);
        self.nodes[index].offset = self.nodes.len() as u32;
        self.build(right);
    }

    /// Number of triangles (mesh and closure).
    pub fn triangle_count(&self) -> usize {
        self.input.len()
    }

    /// The opening parameter β.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// The fast winding number at `p` (see the module doc).
    pub fn winding_number(&self, p: &Vec3) -> f64 {
        self.evaluate(p, self.beta)
    }

    /// The winding number at `p` summed exactly over every triangle, in tree order (equal to
    /// [`WindingTree::brute_force`] up to the rounding of the sum's order).
    pub fn exact(&self, p: &Vec3) -> f64 {
        self.triangles
            .iter()
            .map(|t| solid_angle(p, t))
            .sum::<f64>()
            / FOUR_PI
    }

    /// The reference: the exact sum over the triangles in input order, O(F).
    pub fn brute_force(&self, p: &Vec3) -> f64 {
        self.input.iter().map(|t| solid_angle(p, t)).sum::<f64>() / FOUR_PI
    }

    /// Whether `p` is inside (`w ≥ ½`): see [`WindingTree::classify`].
    pub fn inside(&self, p: &Vec3) -> bool {
        self.classify(p).0
    }

    /// Whether `p` is inside (`w ≥ ½`), and which evaluation decided: the fast value unless it
    /// is within [`FAST_MARGIN`] of ½, then the value at β = [`ACCURATE_BETA`] unless it is
    /// within [`ACCURATE_MARGIN`] of ½, then the exact sum (see the module doc for the
    /// guarantee).
    pub fn classify(&self, p: &Vec3) -> (bool, Evaluation) {
        let w = self.winding_number(p);
        if (w - 0.5).abs() > FAST_MARGIN {
            return (w >= 0.5, Evaluation::Fast);
        }
        let w = self.evaluate(p, ACCURATE_BETA.max(self.beta));
        if (w - 0.5).abs() > ACCURATE_MARGIN {
            return (w >= 0.5, Evaluation::Accurate);
        }
        (self.exact(p) >= 0.5, Evaluation::Exact)
    }

    /// [`WindingTree::inside`] of every point, in parallel (the same answers whatever the
    /// thread count: each point is evaluated alone).
    pub fn inside_all(&self, points: &[Vec3]) -> Vec<bool> {
        use rayon::prelude::*;
        points.par_iter().map(|p| self.inside(p)).collect()
    }

    /// The fast evaluation with another opening parameter (at least 1).
    pub fn winding_number_with(&self, p: &Vec3, beta: f64) -> f64 {
        self.evaluate(p, beta.max(1.0))
    }

    /// The fast evaluation with opening parameter `beta`.
    fn evaluate(&self, p: &Vec3, beta: f64) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0;
        // Depth ≤ log2(F / LEAF_SIZE) + 1 with median splits: 64 levels are never reached.
        let mut stack = [0u32; 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let y = node.centre - p;
            let distance = y.norm();
            if distance > beta * node.radius {
                sum += far_field(node, &y, distance);
            } else if node.count > 0 {
                let start = node.offset as usize;
                for t in &self.triangles[start..start + node.count as usize] {
                    sum += solid_angle(p, t) / FOUR_PI;
                }
            } else {
                let index = stack[top] as usize;
                stack[top] = node.offset;
                stack[top + 1] = (index + 1) as u32;
                top += 2;
            }
        }
        sum
    }
}

/// A node's second-order expansion at `y = c − p`, `|y| = distance` (see the module doc).
#[inline]
fn far_field(node: &Node, y: &Vec3, distance: f64) -> f64 {
    let inv = 1.0 / distance;
    let inv3 = inv * inv * inv;
    let u = y * inv;
    let dipole = node.area_vector.dot(y) * inv3;
    let m = &node.moment;
    let trace = m[0][0] + m[1][1] + m[2][2];
    let mut quadratic = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            quadratic += u[i] * m[i][j] * u[j];
        }
    }
    (dipole + (trace - 3.0 * quadratic) * inv3) / FOUR_PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::box_mesh;

    #[test]
    fn box_is_one_inside_zero_outside() {
        let mesh = box_mesh(Vec3::zeros(), Vec3::new(1.0, 2.0, 3.0), 4);
        let tree = WindingTree::of_model(&mesh, &[], None);
        let inside = Vec3::new(0.3, 1.2, 2.9);
        let outside = Vec3::new(1.3, 1.2, 2.9);
        assert!((tree.brute_force(&inside) - 1.0).abs() < 1e-12);
        assert!(tree.brute_force(&outside).abs() < 1e-12);
        assert!((tree.exact(&inside) - 1.0).abs() < 1e-12);
        assert!(tree.inside(&inside) && !tree.inside(&outside));
        // Far away, the expansion alone answers.
        assert!(tree.winding_number(&Vec3::new(50.0, 0.0, 0.0)).abs() < 1e-6);
        // A single triangle seen from its back side: positive.
        let t = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        assert!(solid_angle(&Vec3::new(0.1, 0.1, -1.0), &t) > 0.0);
        assert!(solid_angle(&Vec3::new(0.1, 0.1, 1.0), &t) < 0.0);
        // Just behind the middle of a large triangle: close to 2π.
        let big = [
            Vec3::new(-1e3, -1e3, 0.0),
            Vec3::new(1e3, -1e3, 0.0),
            Vec3::new(0.0, 1e3, 0.0),
        ];
        let omega = solid_angle(&Vec3::new(0.0, 0.0, -1e-3), &big);
        assert!((omega - std::f64::consts::TAU).abs() < 1e-5, "{omega}");
    }
}

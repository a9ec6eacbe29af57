//! Vectors and small geometric helpers shared by every stage.
//!
//! World convention: right-handed, metres, Z up.

/// A point or vector in the world, in metres (f64: kilometre-sized cities keep millimetre
/// resolution).
pub type Vec3 = nalgebra::Vector3<f64>;

/// Index of a triangle in a mesh's triangulated order (the order `preprocess` reports).
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FaceId(pub u32);

/// The answer to "where is the model's surface, seen from this point".
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct SurfaceQuery {
    /// Unsigned distance to the closest point of the surface, m.
    pub distance: f64,
    /// `distance` with the sign of the side: positive where the outward normals point,
    /// negative behind them (inside a closed mesh).
    pub signed_distance: f64,
    /// Outward unit normal at the closest point (angle-weighted pseudonormal of the feature the
    /// closest point lies on: face, edge or vertex).
    pub normal: Vec3,
    /// The closest point of the surface, m.
    pub closest_point: Vec3,
    /// The triangle the closest point lies on.
    pub face: FaceId,
}

/// Anything that answers distance queries to the model (the nearest-face grid, or an analytic
/// surface in tests). `None` means "farther than the field's band": no collision possible.
pub trait SurfaceField: Sync {
    fn query(&self, point: &Vec3) -> Option<SurfaceQuery>;
}

/// An axis-aligned box, m.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The box around `points` (`None` when there are none).
    pub fn around<'a>(points: impl IntoIterator<Item = &'a Vec3>) -> Option<Aabb> {
        let mut points = points.into_iter();
        let first = *points.next()?;
        let mut aabb = Aabb {
            min: first,
            max: first,
        };
        for p in points {
            aabb.min = aabb.min.inf(p);
            aabb.max = aabb.max.sup(p);
        }
        Some(aabb)
    }

    /// The box grown by `margin` on every side.
    pub fn expanded(&self, margin: f64) -> Aabb {
        let m = Vec3::repeat(margin);
        Aabb {
            min: self.min - m,
            max: self.max + m,
        }
    }

    /// Squared Euclidean distance from `p` to the box (0 inside): a cheap lower bound of the
    /// distance to anything inside the box.
    pub fn distance_squared(&self, p: &Vec3) -> f64 {
        let mut d2 = 0.0;
        for k in 0..3 {
            let excess = (self.min[k] - p[k]).max(p[k] - self.max[k]).max(0.0);
            d2 += excess * excess;
        }
        d2
    }
}

/// The feature of a triangle `[a, b, c]` a closest point lies on. Edges are numbered by their
/// first vertex: edge 0 is `ab`, 1 is `bc`, 2 is `ca`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum TriangleFeature {
    /// Vertex 0, 1 or 2 of the triangle.
    Vertex(u8),
    /// Edge 0 (`ab`), 1 (`bc`) or 2 (`ca`).
    Edge(u8),
    /// The open interior of the face.
    Face,
}

/// The point of triangle `[a, b, c]` closest to `p`, and the feature it lies on.
///
/// Voronoi-region walk (Ericson, *Real-Time Collision Detection*, 5.1.5): exact up to rounding,
/// no square root, no division except for the final barycentric weights. Used both by the grid
/// build and by queries, so both see the same rounded distances.
#[inline]
pub fn closest_point_on_triangle(p: &Vec3, t: &[Vec3; 3]) -> (Vec3, TriangleFeature) {
    let [a, b, c] = t;
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, TriangleFeature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, TriangleFeature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, TriangleFeature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, TriangleFeature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, TriangleFeature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, TriangleFeature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, TriangleFeature::Face)
}

/// Squared distance from `p` to triangle `t` (see [`closest_point_on_triangle`]).
#[inline]
pub fn distance_squared_to_triangle(p: &Vec3, t: &[Vec3; 3]) -> f64 {
    (closest_point_on_triangle(p, t).0 - p).norm_squared()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> [Vec3; 3] {
        [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]
    }

    #[test]
    fn closest_point_regions() {
        let t = tri();
        let (q, f) = closest_point_on_triangle(&Vec3::new(0.2, 0.2, 3.0), &t);
        assert_eq!(f, TriangleFeature::Face);
        assert!((q - Vec3::new(0.2, 0.2, 0.0)).norm() < 1e-15);
        let (q, f) = closest_point_on_triangle(&Vec3::new(-1.0, -1.0, 0.5), &t);
        assert_eq!((q, f), (t[0], TriangleFeature::Vertex(0)));
        let (q, f) = closest_point_on_triangle(&Vec3::new(2.0, -0.1, 0.0), &t);
        assert_eq!((q, f), (t[1], TriangleFeature::Vertex(1)));
        let (q, f) = closest_point_on_triangle(&Vec3::new(-0.1, 3.0, 0.0), &t);
        assert_eq!((q, f), (t[2], TriangleFeature::Vertex(2)));
        let (q, f) = closest_point_on_triangle(&Vec3::new(0.5, -1.0, 1.0), &t);
        assert_eq!(f, TriangleFeature::Edge(0));
        assert!((q - Vec3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
        let (q, f) = closest_point_on_triangle(&Vec3::new(1.0, 1.0, 0.0), &t);
        assert_eq!(f, TriangleFeature::Edge(1));
        assert!((q - Vec3::new(0.5, 0.5, 0.0)).norm() < 1e-15);
        let (q, f) = closest_point_on_triangle(&Vec3::new(-2.0, 0.5, 0.0), &t);
        assert_eq!(f, TriangleFeature::Edge(2));
        assert!((q - Vec3::new(0.0, 0.5, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn aabb_distance_is_a_lower_bound() {
        let t = tri();
        let aabb = Aabb::around(&t).unwrap();
        for p in [
            Vec3::new(3.0, 2.0, 1.0),
            Vec3::new(0.9, 0.9, 0.0),
            Vec3::new(-0.5, 0.3, -2.0),
        ] {
            assert!(aabb.distance_squared(&p) <= distance_squared_to_triangle(&p, &t));
        }
    }
}

//! Whether two triangles meet, and how: crossing, or only touching.
//!
//! Why it exists: the mesh report ([`super::report`]) names closed shells that overlap (a union
//! of solids modelled as separate closed boxes), where the nearest face of a point may be
//! another shell's buried wall. Two shells overlap when a face of one crosses a face of the
//! other, touch when faces only meet (a shared vertex or edge, coplanar faces in contact).
//!
//! Method: Möller (1997), "A fast triangle-triangle intersection test": each triangle's corners
//! are classified against the other's plane with a tolerance ([`PLANE_TOLERANCE`] of the
//! triangles' size); if one triangle lies on one side, they do not meet; if the corners of
//! both straddle the other's plane, their segments on the planes' common line are compared; if
//! they are coplanar, a 2D edge-crossing and containment test decides. Meeting only at the
//! tolerance (a corner on the other's plane, coplanar faces) is touching. Not here: the
//! intersection curve itself, exact predicates.

use crate::geometry::Vec3;

/// Distance to a plane, relative to the triangles' largest edge, below which a corner is on it.
pub const PLANE_TOLERANCE: f64 = 1e-9;

/// How two triangles meet.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Contact {
    /// Not at all.
    None,
    /// At a point, along an edge, or coplanar and overlapping: surfaces in contact, not crossing.
    Touching,
    /// Each passes through the other along a segment of positive length.
    Crossing,
}

/// How triangles `p` and `q` meet (see the module doc).
pub fn triangle_contact(p: &[Vec3; 3], q: &[Vec3; 3]) -> Contact {
    let size = p
        .iter()
        .chain(q.iter())
        .flat_map(|a| p.iter().chain(q.iter()).map(move |b| (a - b).norm()))
        .fold(0.0, f64::max);
    if size == 0.0 {
        return Contact::Touching;
    }
    let eps = PLANE_TOLERANCE * size;
    let np = (p[1] - p[0]).cross(&(p[2] - p[0]));
    let nq = (q[1] - q[0]).cross(&(q[2] - q[0]));
    if np.norm() == 0.0 || nq.norm() == 0.0 {
        return Contact::None;
    }
    let (np, nq) = (np.normalize(), nq.normalize());
    let dq = q.map(|c| np.dot(&(c - p[0])));
    let dp = p.map(|c| nq.dot(&(c - q[0])));
    let sign = |d: f64| {
        if d > eps {
            1
        } else if d < -eps {
            -1
        } else {
            0
        }
    };
    let (sq, sp) = (dq.map(sign), dp.map(sign));
    let one_side = |s: &[i32; 3]| s.iter().all(|&x| x > 0) || s.iter().all(|&x| x < 0);
    if one_side(&sq) || one_side(&sp) {
        return Contact::None;
    }
    if sq.iter().all(|&x| x == 0) {
        return coplanar_contact(p, q, &np, eps);
    }
    // Both meet the common line of the planes: compare their intervals on it.
    let direction = np.cross(&nq);
    let (Some(ip), Some(iq)) = (
        line_interval(p, &dp, &sp, &direction),
        line_interval(q, &dq, &sq, &direction),
    ) else {
        return Contact::None;
    };
    let scale = direction.norm().max(1e-300);
    let overlap = (ip.1.min(iq.1) - ip.0.max(iq.0)) / scale;
    let straddles = |s: &[i32; 3]| s.contains(&1) && s.contains(&-1);
    if overlap < -eps {
        Contact::None
    } else if overlap > eps && straddles(&sp) && straddles(&sq) {
        Contact::Crossing
    } else {
        Contact::Touching
    }
}

/// The interval, along `direction`, of the part of triangle `t` on the other triangle's plane
/// (`d` the corners' signed distances to it, `s` their signs).
fn line_interval(
    t: &[Vec3; 3],
    d: &[f64; 3],
    s: &[i32; 3],
    direction: &Vec3,
) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut add = |x: &Vec3| {
        let v = direction.dot(x);
        lo = lo.min(v);
        hi = hi.max(v);
    };
    for k in 0..3 {
        let (i, j) = (k, (k + 1) % 3);
        if s[i] == 0 {
            add(&t[i]);
        }
        if s[i] * s[j] < 0 {
            let w = d[i] / (d[i] - d[j]);
            add(&(t[i] + (t[j] - t[i]) * w));
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Coplanar triangles: touching if they overlap (an edge crossing, or one inside the other).
fn coplanar_contact(p: &[Vec3; 3], q: &[Vec3; 3], normal: &Vec3, eps: f64) -> Contact {
    // Drop the normal's largest axis.
    let axis = if normal.x.abs() >= normal.y.abs() && normal.x.abs() >= normal.z.abs() {
        0
    } else if normal.y.abs() >= normal.z.abs() {
        1
    } else {
        2
    };
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let flat = |t: &[Vec3; 3]| t.map(|c| [c[u], c[v]]);
    let (a, b) = (flat(p), flat(q));
    let size = p
        .iter()
        .chain(q.iter())
        .map(|c| (c - p[0]).norm())
        .fold(0.0, f64::max);
    // Orientation tolerance: an area, a length tolerance times the size.
    let tol = eps * size.max(1e-300);
    for i in 0..3 {
        for j in 0..3 {
            if segments_meet(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3], tol, eps) {
                return Contact::Touching;
            }
        }
    }
    if inside_2d(&a, b[0], tol) || inside_2d(&b, a[0], tol) {
        Contact::Touching
    } else {
        Contact::None
    }
}

/// Twice the signed area of `o x y`.
fn orient(o: [f64; 2], x: [f64; 2], y: [f64; 2]) -> f64 {
    (x[0] - o[0]) * (y[1] - o[1]) - (x[1] - o[1]) * (y[0] - o[0])
}

fn sign(x: f64, tol: f64) -> i32 {
    if x > tol {
        1
    } else if x < -tol {
        -1
    } else {
        0
    }
}

/// Whether segments `a0 a1` and `b0 b1` meet (crossing, or touching within the tolerances).
fn segments_meet(
    a0: [f64; 2],
    a1: [f64; 2],
    b0: [f64; 2],
    b1: [f64; 2],
    tol: f64,
    eps: f64,
) -> bool {
    let s1 = sign(orient(b0, b1, a0), tol);
    let s2 = sign(orient(b0, b1, a1), tol);
    let s3 = sign(orient(a0, a1, b0), tol);
    let s4 = sign(orient(a0, a1, b1), tol);
    if s1 * s2 < 0 && s3 * s4 < 0 {
        return true;
    }
    // Within the box of the segment: on it, given the orientation is zero.
    let on = |x: [f64; 2], y: [f64; 2], r: [f64; 2]| {
        (0..2).all(|k| r[k] >= x[k].min(y[k]) - eps && r[k] <= x[k].max(y[k]) + eps)
    };
    (s1 == 0 && on(b0, b1, a0))
        || (s2 == 0 && on(b0, b1, a1))
        || (s3 == 0 && on(a0, a1, b0))
        || (s4 == 0 && on(a0, a1, b1))
}

/// Whether `x` lies inside (or on) triangle `t`.
fn inside_2d(t: &[[f64; 2]; 3], x: [f64; 2], tol: f64) -> bool {
    let s = [
        sign(orient(t[0], t[1], x), tol),
        sign(orient(t[1], t[2], x), tol),
        sign(orient(t[2], t[0], x), tol),
    ];
    s.iter().all(|&c| c >= 0) || s.iter().all(|&c| c <= 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [Vec3; 3] {
        [a, b, c].map(|x| Vec3::new(x[0], x[1], x[2]))
    }

    #[test]
    fn crossing_touching_and_apart() {
        let floor = t([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]);
        let through = t([0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [1.5, -0.5, 0.0]);
        assert_eq!(triangle_contact(&floor, &through), Contact::Crossing);
        let above = t([0.5, 0.5, 0.1], [0.6, 0.5, 1.0], [0.5, 0.6, 1.0]);
        assert_eq!(triangle_contact(&floor, &above), Contact::None);
        // A corner resting on the floor.
        let resting = t([0.5, 0.5, 0.0], [0.6, 0.5, 1.0], [0.5, 0.6, 1.0]);
        assert_eq!(triangle_contact(&floor, &resting), Contact::Touching);
        // Coplanar and overlapping, coplanar and apart.
        let shifted = t([0.5, 0.5, 0.0], [2.5, 0.5, 0.0], [0.5, 2.5, 0.0]);
        assert_eq!(triangle_contact(&floor, &shifted), Contact::Touching);
        let far = t([5.0, 5.0, 0.0], [6.0, 5.0, 0.0], [5.0, 6.0, 0.0]);
        assert_eq!(triangle_contact(&floor, &far), Contact::None);
        // Coplanar, one inside the other without edge crossings.
        let small = t([0.2, 0.2, 0.0], [0.4, 0.2, 0.0], [0.2, 0.4, 0.0]);
        assert_eq!(triangle_contact(&floor, &small), Contact::Touching);
        // Sharing an edge at a right angle (two box faces).
        let wall = t([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]);
        assert_eq!(triangle_contact(&floor, &wall), Contact::Touching);
    }
}

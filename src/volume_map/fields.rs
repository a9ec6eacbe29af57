//! The boundary fields a wall contributes to a particle's SPH sums (METHOD.md section 1, Eqs 4,
//! 14 and 15, with the model's solid in place of boundary particles), and their closed form for a
//! single plane.
//!
//! For a point `x` and the solid `S` (the model's inside, or its outside for a container),
//! with `h` the support radius and `u = y − x`:
//! - `volume` `Λ(x) = ∫_S W_poly6(|u|) dy`, dimensionless in [0, 1]: the wall's share of the
//!   density kernel (the wall's density contribution is `ρ0 Λ`);
//! - `gradient` `G(x) = ∫_S ∇ₓW_spiky(x − y) dy`, 1/m, pointing into the wall: `G = ∇Λ_spiky`,
//!   the gradient of the boundary volume seen through the pressure kernel;
//! - `moment` `M(x) = ∫_S u ⊗ ∇ₓW_spiky(x − y) dy`, dimensionless, symmetric (the identity over
//!   a whole ball): the first moment that carries a pressure varying across the wall;
//! - `viscous` `L(x) = ∫_S ∇²W_visc(|u|) dy`, 1/m² (`15 / h²` over a whole ball).
//!
//! [`half_space`] is their exact value when `S ∩ ball(x, h)` is a half-space: polynomials in the
//! signed distance (derived by integrating the kernels over plane slices of the ball; the tests
//! check them against a direct quadrature). Over a whole ball they are [`WallFields::full`].
//!
//! What it does not do: decide where the solid is (the grid's sign does), or use the fields
//! (the wall model in `walls` does).

use crate::geometry::Vec3;

/// Number of scalars in [`WallFields`]: volume, gradient (3), moment (6), viscous.
pub const FIELD_COUNT: usize = 11;

/// The boundary integrals at one point (see the module doc for their definitions and units).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct WallFields {
    /// `Λ`, dimensionless.
    pub volume: f64,
    /// `G`, 1/m.
    pub gradient: Vec3,
    /// `M` as `[xx, yy, zz, xy, xz, yz]`, dimensionless.
    pub moment: [f64; 6],
    /// `L`, 1/m².
    pub viscous: f64,
}

impl WallFields {
    /// The fields of a whole ball of solid around the point (deep inside the wall).
    pub fn full(support_radius: f64) -> WallFields {
        WallFields {
            volume: 1.0,
            gradient: Vec3::zeros(),
            moment: [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
            viscous: 15.0 / (support_radius * support_radius),
        }
    }

    /// The scalars in a fixed order (the grid file's order).
    pub fn to_array(&self) -> [f64; FIELD_COUNT] {
        let g = &self.gradient;
        let m = &self.moment;
        [
            self.volume,
            g.x,
            g.y,
            g.z,
            m[0],
            m[1],
            m[2],
            m[3],
            m[4],
            m[5],
            self.viscous,
        ]
    }

    pub fn from_array(a: &[f64; FIELD_COUNT]) -> WallFields {
        WallFields {
            volume: a[0],
            gradient: Vec3::new(a[1], a[2], a[3]),
            moment: [a[4], a[5], a[6], a[7], a[8], a[9]],
            viscous: a[10],
        }
    }

    /// `M v`.
    #[inline]
    pub fn moment_times(&self, v: &Vec3) -> Vec3 {
        let m = &self.moment;
        Vec3::new(
            m[0] * v.x + m[3] * v.y + m[4] * v.z,
            m[3] * v.x + m[1] * v.y + m[5] * v.z,
            m[4] * v.x + m[5] * v.y + m[2] * v.z,
        )
    }

    /// The fields of the complement of the solid within the ball: `full − self`.
    pub fn complement(&self, support_radius: f64) -> WallFields {
        let full = WallFields::full(support_radius);
        full - *self
    }

    /// True when every scalar is zero (no wall within reach).
    pub fn is_zero(&self) -> bool {
        self.to_array().iter().all(|&v| v == 0.0)
    }
}

impl std::ops::Add for WallFields {
    type Output = WallFields;
    fn add(self, o: WallFields) -> WallFields {
        let (a, b) = (self.to_array(), o.to_array());
        WallFields::from_array(&std::array::from_fn(|k| a[k] + b[k]))
    }
}

impl std::ops::Sub for WallFields {
    type Output = WallFields;
    fn sub(self, o: WallFields) -> WallFields {
        let (a, b) = (self.to_array(), o.to_array());
        WallFields::from_array(&std::array::from_fn(|k| a[k] - b[k]))
    }
}

impl std::ops::Mul<f64> for WallFields {
    type Output = WallFields;
    fn mul(self, s: f64) -> WallFields {
        let a = self.to_array();
        WallFields::from_array(&std::array::from_fn(|k| a[k] * s))
    }
}

/// The fields of the half-space solid behind a plane, at a point whose signed distance from the
/// plane is `distance` (m, positive outside the solid) with `normal` the plane's unit normal
/// pointing out of the solid, for support radius `h`.
///
/// With `a = |distance| / h` and the solid on the far side (`distance ≥ 0`):
/// `Λ = (1 − a)⁵ (35a⁴ + 175a³ + 345a² + 325a + 128) / 256`,
/// `G = −(3 / 2h) (1 − a)⁴ (4a + 1) n`,
/// `M = m_n n⊗n + m_t (I − n⊗n)` with `m_n = (1 − a)⁴ (10a² + 4a + 1) / 2`,
/// `m_t = (1 − a)⁵ (2a + 1) / 2`, and `L = (15 / 2h²) (1 − a)³ (1 + a)`; behind the plane
/// (`distance < 0`) the solid is the rest of the ball: `full − fields(|distance|)`, except `G`,
/// which is even in the distance. All vanish at `a ≥ 1`.
pub fn half_space(distance: f64, normal: &Vec3, h: f64) -> WallFields {
    let a = (distance.abs() / h).min(1.0);
    let b = 1.0 - a;
    let b2 = b * b;
    let b3 = b2 * b;
    let b4 = b2 * b2;
    let b5 = b4 * b;
    let volume = b5 * ((((35.0 * a + 175.0) * a + 345.0) * a + 325.0) * a + 128.0) / 256.0;
    let gradient_magnitude = 1.5 / h * b4 * (4.0 * a + 1.0);
    let m_n = 0.5 * b4 * ((10.0 * a + 4.0) * a + 1.0);
    let m_t = 0.5 * b5 * (2.0 * a + 1.0);
    let viscous = 7.5 / (h * h) * b3 * (1.0 + a);
    let n = normal;
    let tensor = |mn: f64, mt: f64| {
        let d = mn - mt;
        [
            mt + d * n.x * n.x,
            mt + d * n.y * n.y,
            mt + d * n.z * n.z,
            d * n.x * n.y,
            d * n.x * n.z,
            d * n.y * n.z,
        ]
    };
    let outside = WallFields {
        volume,
        gradient: -gradient_magnitude * n,
        moment: tensor(m_n, m_t),
        viscous,
    };
    if distance >= 0.0 {
        outside
    } else {
        let mut inside = outside.complement(h);
        inside.gradient = outside.gradient;
        inside
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::Kernels;

    /// A direct quadrature of the four integrals over the half-space `z < −d` of the ball
    /// (spherical coordinates, midpoint rule in r and polar angle): an independent check of the
    /// closed forms. Tolerance 5e-4 of each field's largest value: the midpoint rule with
    /// 1 200 × 1 200 cells converges as the square of the cell (about 1e-6 here), but the plane
    /// cuts cells, which costs first order in the polar step (π/1 200 ≈ 3e-3, times the small
    /// share of the integral in the cut cells).
    fn quadrature(d: f64, h: f64) -> [f64; 5] {
        let k = Kernels::new(h);
        let (nr, nt) = (1200, 1200);
        let mut out = [0.0; 5];
        for i in 0..nr {
            let r = (i as f64 + 0.5) * h / nr as f64;
            let dr = h / nr as f64;
            for j in 0..nt {
                let theta = (j as f64 + 0.5) * std::f64::consts::PI / nt as f64;
                let dt = std::f64::consts::PI / nt as f64;
                let z = r * theta.cos();
                if z >= -d {
                    continue;
                }
                let dv = 2.0 * std::f64::consts::PI * r * r * theta.sin() * dr * dt;
                // ∇ₓW(x − y) = −W'(r) û, û the direction from x to y (cos θ along z).
                let slope = k.spiky_gradient_factor(r) * r; // W'(r) < 0
                out[0] += k.poly6(r * r) * dv;
                out[1] += -slope * theta.cos() * dv;
                // M = ∫ u ⊗ (−W' û): zz = −W' r cos²θ, xx = −W' r sin²θ cos²φ (mean over φ: ½).
                out[2] += -slope * r * theta.cos().powi(2) * dv;
                out[3] += -slope * r * 0.5 * theta.sin().powi(2) * dv;
                out[4] += k.viscosity_laplacian(r) * dv;
            }
        }
        out
    }

    #[test]
    fn closed_forms_match_a_direct_quadrature() {
        let h = 0.7;
        for &d in &[-0.9, -0.5, -0.2, 0.0, 0.1, 0.35, 0.6, 0.69] {
            let q = quadrature(d * h / 0.7, h);
            let f = half_space(d * h / 0.7, &Vec3::z(), h);
            let checks = [
                (f.volume, q[0], 1.0),
                (f.gradient.z, q[1], 1.5 / h),
                (f.moment[2], q[2], 1.0),
                (f.moment[0], q[3], 1.0),
                (f.viscous, q[4], 15.0 / (h * h)),
            ];
            for (k, (closed, quad, scale)) in checks.into_iter().enumerate() {
                assert!(
                    (closed - quad).abs() < 5e-4 * scale,
                    "d = {d}, field {k}: closed {closed}, quadrature {quad}"
                );
            }
            assert!(f.gradient.x == 0.0 && f.moment[3] == 0.0);
        }
    }

    #[test]
    fn half_of_the_ball_on_the_plane_and_all_of_it_deep_inside() {
        let h = 1.3;
        let n = Vec3::new(0.6, 0.0, 0.8);
        let on = half_space(0.0, &n, h);
        assert!((on.volume - 0.5).abs() < 1e-15);
        assert!((on.viscous - 7.5 / (h * h)).abs() < 1e-12);
        let deep = half_space(-2.0 * h, &n, h);
        assert_eq!(deep, WallFields::full(h));
        assert!(half_space(h, &n, h).is_zero());
        // Continuity across the plane (the gradient is even, the others meet at half).
        let above = half_space(1e-9, &n, h);
        let below = half_space(-1e-9, &n, h);
        for (a, b) in above.to_array().iter().zip(below.to_array()) {
            assert!((a - b).abs() < 1e-7, "{a} vs {b}");
        }
    }
}

//! The smoothing kernels of Müller et al. 2003 (METHOD.md section 1).
//!
//! What it does: evaluates, for a support radius `h` (m) and a distance `r < h` (or its square),
//! - poly6 `W(r,h) = 315 / (64 π h⁹) (h² − r²)³` (density, Eq 4, and the colour field, Eq 12),
//!   its gradient `∇W = −945 / (32 π h⁹) (h² − r²)² r⃗` and its Laplacian
//!   `∇²W = −945 / (32 π h⁹) (h² − r²)(3h² − 7r²)` (surface normal and curvature, Eqs 16–17);
//! - the spiky gradient `∇W = −45 / (π h⁶) (h − r)² r̂` (pressure, Eq 14);
//! - the viscosity Laplacian `∇²W = 45 / (π h⁶) (h − r)` (viscosity, Eq 15);
//! - the cubic spline (Monaghan 1992, in the support-radius form of Bender & Koschier's DFSPH
//!   and SPlisHSPlasH), `q = r / h`, `σ = 8 / (π h³)`: `W = σ (6 q³ − 6 q² + 1)` for
//!   `q ≤ 1/2`, `W = 2 σ (1 − q)³` for `1/2 < q ≤ 1`, and its gradient. It is not among the
//!   paper's kernels: DFSPH uses it (src/solver/bender2015/mod.rs explains why).
//!
//! Every coefficient depends only on `h`, so [`Kernels`] computes them once. Units: `W` in 1/m³,
//! gradients in 1/m⁴, Laplacians in 1/m⁵.
//!
//! What it does not do: test `r < h`. Callers only pass neighbours, which the neighbour search
//! already restricted to `r < h` (METHOD.md section 2); the formulas are not zero beyond `h`.

use crate::geometry::Vec3;
use std::f64::consts::PI;

/// The kernel coefficients for one support radius.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Kernels {
    /// Support radius `h`, m.
    pub support_radius: f64,
    /// `h²`, m².
    pub support_radius_sq: f64,
    poly6: f64,
    poly6_gradient: f64,
    spiky_gradient: f64,
    viscosity_laplacian: f64,
    cubic_spline: f64,
}

impl Kernels {
    pub fn new(support_radius: f64) -> Self {
        let h = support_radius;
        let h6 = h.powi(6);
        let h9 = h.powi(9);
        Kernels {
            support_radius: h,
            support_radius_sq: h * h,
            poly6: 315.0 / (64.0 * PI * h9),
            poly6_gradient: 945.0 / (32.0 * PI * h9),
            spiky_gradient: 45.0 / (PI * h6),
            viscosity_laplacian: 45.0 / (PI * h6),
            cubic_spline: 8.0 / (PI * h * h * h),
        }
    }

    /// poly6 `W` from the squared distance `r²` (no square root needed).
    #[inline(always)]
    pub fn poly6(&self, r_sq: f64) -> f64 {
        let d = self.support_radius_sq - r_sq;
        self.poly6 * d * d * d
    }

    /// poly6 gradient with respect to `x_i`, for `r⃗ = x_i − x_j` and `r² = |r⃗|²`.
    #[inline(always)]
    pub fn poly6_gradient(&self, r: &Vec3, r_sq: f64) -> Vec3 {
        let d = self.support_radius_sq - r_sq;
        r * (-self.poly6_gradient * d * d)
    }

    /// poly6 Laplacian from `r²`.
    #[inline(always)]
    pub fn poly6_laplacian(&self, r_sq: f64) -> f64 {
        let d = self.support_radius_sq - r_sq;
        -self.poly6_gradient * d * (3.0 * self.support_radius_sq - 7.0 * r_sq)
    }

    /// The scalar factor `s` of the spiky gradient, `∇W = s · r⃗` for `r⃗ = x_i − x_j` at
    /// distance `r > 0`: `s = −45 / (π h⁶) (h − r)² / r`. Callers that need both the spiky
    /// gradient and the viscosity Laplacian share one square root this way.
    #[inline(always)]
    pub fn spiky_gradient_factor(&self, r: f64) -> f64 {
        let d = self.support_radius - r;
        -self.spiky_gradient * d * d / r
    }

    /// [`spiky_gradient_factor`](Self::spiky_gradient_factor) for a caller that already has
    /// `1/r`.
    #[inline(always)]
    pub fn spiky_gradient_factor_with_inverse(&self, r: f64, inverse_r: f64) -> f64 {
        let d = self.support_radius - r;
        -self.spiky_gradient * d * d * inverse_r
    }

    /// Spiky gradient with respect to `x_i`, for `r⃗ = x_i − x_j` at distance `r > 0`.
    #[inline(always)]
    pub fn spiky_gradient(&self, r_vec: &Vec3, r: f64) -> Vec3 {
        r_vec * self.spiky_gradient_factor(r)
    }

    /// `945 / (32 π h⁹)`, 1/m⁹: the poly6 gradient is `−c (h² − r²)² r⃗` (for lanes of pairs).
    pub fn poly6_gradient_coefficient(&self) -> f64 {
        self.poly6_gradient
    }

    /// `45 / (π h⁶)`, 1/m⁶: the spiky gradient factor is `−c (h − r)² / r`.
    pub fn spiky_gradient_coefficient(&self) -> f64 {
        self.spiky_gradient
    }

    /// `45 / (π h⁶)`, 1/m⁶: the viscosity Laplacian is `c (h − r)`.
    pub fn viscosity_laplacian_coefficient(&self) -> f64 {
        self.viscosity_laplacian
    }

    /// Viscosity-kernel Laplacian at distance `r`.
    #[inline(always)]
    pub fn viscosity_laplacian(&self, r: f64) -> f64 {
        self.viscosity_laplacian * (self.support_radius - r)
    }

    /// The cubic spline `W` at distance `r ≤ h`.
    #[inline(always)]
    pub fn cubic_spline(&self, r: f64) -> f64 {
        let q = r / self.support_radius;
        if q <= 0.5 {
            self.cubic_spline * (6.0 * q * q * (q - 1.0) + 1.0)
        } else {
            let d = 1.0 - q;
            2.0 * self.cubic_spline * d * d * d
        }
    }

    /// The cubic spline `W` and its gradient's factor `f` (`∇W = f r⃗`, zero gradient at
    /// `r = 0`) at `r² ≤ h²` in one evaluation, the same values as [`cubic_spline`] and
    /// [`cubic_spline_gradient`]: one square root, and both pieces evaluated and one chosen
    /// (the piece of a pair is random, so a branch on it mispredicts about half the time).
    ///
    /// [`cubic_spline`]: Self::cubic_spline
    /// [`cubic_spline_gradient`]: Self::cubic_spline_gradient
    #[inline(always)]
    pub fn cubic_spline_and_gradient_factor(&self, r_sq: f64) -> (f64, f64) {
        let r = r_sq.sqrt();
        let h = self.support_radius;
        let q = r / h;
        let d = 1.0 - q;
        let sigma = self.cubic_spline;
        let (inner_w, outer_w) = (
            sigma * (6.0 * q * q * (q - 1.0) + 1.0),
            2.0 * sigma * d * d * d,
        );
        let inner_f = 6.0 * sigma * (3.0 * q - 2.0) / (h * h);
        // Infinite at r = 0, where the inner piece is chosen.
        let outer_f = -6.0 * sigma * d * d / (h * r);
        let inner = q <= 0.5;
        (
            if inner { inner_w } else { outer_w },
            if inner { inner_f } else { outer_f },
        )
    }

    /// The cubic spline's gradient with respect to `x_i`, for `r⃗ = x_i − x_j` and
    /// `r² = |r⃗|² ≤ h²`; zero at `r = 0`.
    #[inline(always)]
    pub fn cubic_spline_gradient(&self, r_vec: &Vec3, r_sq: f64) -> Vec3 {
        if r_sq == 0.0 {
            return Vec3::zeros();
        }
        let r = r_sq.sqrt();
        let h = self.support_radius;
        let q = r / h;
        // dW/dr / r: σ (18 q² − 12 q) / (h r) = 6 σ (3 q − 2) / h², and −6 σ (1 − q)² / (h r).
        let factor = if q <= 0.5 {
            6.0 * self.cubic_spline * (3.0 * q - 2.0) / (h * h)
        } else {
            let d = 1.0 - q;
            -6.0 * self.cubic_spline * d * d / (h * r)
        };
        r_vec * factor
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ f(r) 4π r² dr over [0, h] by the composite Simpson rule (spherical shells).
    fn shell_integral(h: f64, f: impl Fn(f64) -> f64) -> f64 {
        let n = 2000;
        let dr = h / n as f64;
        let mut sum = 0.0;
        for k in 0..=n {
            let r = k as f64 * dr;
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += w * f(r) * 4.0 * PI * r * r;
        }
        sum * dr / 3.0
    }

    // Simpson with 2000 intervals on polynomials of degree ≤ 8 errs by ~1e-13; the finite
    // differences below err by O(δ²) ≈ 1e-8 relative.
    const QUADRATURE: f64 = 1e-9;
    const FINITE_DIFFERENCE: f64 = 1e-5;

    #[test]
    fn poly6_integrates_to_one() {
        for h in [0.1, 1.0, 2.5] {
            let k = Kernels::new(h);
            let integral = shell_integral(h, |r| k.poly6(r * r));
            assert!((integral - 1.0).abs() < QUADRATURE, "h {h}: {integral}");
        }
    }

    /// The spiky kernel W = 15/(π h⁶)(h − r)³ integrates to 1 and its gradient's magnitude is
    /// −dW/dr: the gradient we use is the gradient of a normalised kernel.
    #[test]
    fn spiky_gradient_is_the_gradient_of_a_normalised_kernel() {
        let h = 0.7;
        let k = Kernels::new(h);
        let spiky = |r: f64| 15.0 / (PI * h.powi(6)) * (h - r).powi(3);
        assert!((shell_integral(h, spiky) - 1.0).abs() < QUADRATURE);
        let delta = 1e-6 * h;
        for frac in [0.1, 0.3, 0.5, 0.9] {
            let r = frac * h;
            let derivative = (spiky(r + delta) - spiky(r - delta)) / (2.0 * delta);
            let gradient = k.spiky_gradient(&Vec3::new(r, 0.0, 0.0), r);
            assert!(
                (gradient.x - derivative).abs() < FINITE_DIFFERENCE * derivative.abs(),
                "r {r}: {} vs {derivative}",
                gradient.x
            );
        }
    }

    /// The cubic spline integrates to 1 (Simpson's nodes fall on its knot at h/2, so each
    /// piece is a cubic integrated exactly), is continuous at the knot, and its gradient
    /// matches central differences.
    #[test]
    fn cubic_spline_is_normalised_and_its_gradient_is_its_derivative() {
        for h in [0.04, 1.0, 2.5] {
            let k = Kernels::new(h);
            let integral = shell_integral(h, |r| k.cubic_spline(r));
            assert!((integral - 1.0).abs() < QUADRATURE, "h {h}: {integral}");
            let knot = 0.5 * h;
            let jump = k.cubic_spline(knot * (1.0 + 1e-12)) - k.cubic_spline(knot);
            assert!(
                jump.abs() < 1e-9 * k.cubic_spline(knot),
                "h {h}: jump {jump}"
            );
            let delta = 1e-6 * h;
            for frac in [0.1, 0.3, 0.5, 0.7, 0.95] {
                let r = frac * h;
                let derivative =
                    (k.cubic_spline(r + delta) - k.cubic_spline(r - delta)) / (2.0 * delta);
                let gradient = k.cubic_spline_gradient(&Vec3::new(0.0, r, 0.0), r * r);
                assert!(
                    (gradient.y - derivative).abs() < FINITE_DIFFERENCE * derivative.abs(),
                    "h {h}, r {r}: {} vs {derivative}",
                    gradient.y
                );
            }
        }
    }

    /// Müller's viscosity kernel W = 15/(2π h³)(−r³/2h³ + r²/h² + h/2r − 1) integrates to 1 and
    /// its Laplacian (W'' + 2W'/r, away from the r = 0 singularity) is the one we use.
    #[test]
    fn viscosity_laplacian_is_the_laplacian_of_a_normalised_kernel() {
        let h = 1.3;
        let k = Kernels::new(h);
        let w = |r: f64| {
            15.0 / (2.0 * PI * h.powi(3))
                * (-r.powi(3) / (2.0 * h.powi(3)) + r * r / (h * h) + h / (2.0 * r) - 1.0)
        };
        // The integrand w·r² is finite at 0 (w ~ 1/r); start just off zero.
        let integral = shell_integral(h, |r| if r == 0.0 { 0.0 } else { w(r) });
        assert!((integral - 1.0).abs() < 1e-6, "{integral}");
        let delta = 1e-4 * h;
        for frac in [0.2, 0.5, 0.8] {
            let r = frac * h;
            let d1 = (w(r + delta) - w(r - delta)) / (2.0 * delta);
            let d2 = (w(r + delta) - 2.0 * w(r) + w(r - delta)) / (delta * delta);
            let laplacian = d2 + 2.0 * d1 / r;
            let ours = k.viscosity_laplacian(r);
            assert!(
                (ours - laplacian).abs() < 1e-4 * ours.abs(),
                "r {r}: {ours} vs {laplacian}"
            );
        }
    }

    /// The poly6 gradient and Laplacian match central differences of poly6 in 3-D, the
    /// Laplacian integrates to zero over the support (divergence theorem: ∇W(h) = 0).
    #[test]
    fn poly6_derivatives_match_finite_differences() {
        let h = 0.9;
        let k = Kernels::new(h);
        let w = |x: Vec3| k.poly6(x.norm_squared());
        let delta = 1e-5 * h;
        for x in [
            Vec3::new(0.1, 0.2, -0.3),
            Vec3::new(-0.5, 0.05, 0.4),
            Vec3::new(0.0, 0.0, 0.7),
        ] {
            let gradient = k.poly6_gradient(&x, x.norm_squared());
            let mut laplacian = 0.0;
            for axis in 0..3 {
                let mut e = Vec3::zeros();
                e[axis] = delta;
                let numerical = (w(x + e) - w(x - e)) / (2.0 * delta);
                let scale = gradient.norm();
                assert!((gradient[axis] - numerical).abs() < FINITE_DIFFERENCE * scale);
                laplacian += (w(x + e) - 2.0 * w(x) + w(x - e)) / (delta * delta);
            }
            let ours = k.poly6_laplacian(x.norm_squared());
            // Second differences lose ~8 digits to cancellation at δ = 1e-5 h.
            assert!(
                (ours - laplacian).abs() < 1e-4 * ours.abs().max(1.0),
                "{ours} {laplacian}"
            );
        }
        let integral = shell_integral(h, |r| k.poly6_laplacian(r * r));
        let scale = shell_integral(h, |r| k.poly6_laplacian(r * r).abs());
        assert!(integral.abs() < QUADRATURE * scale, "{integral}");
    }

    #[test]
    fn gradients_are_odd() {
        let k = Kernels::new(1.0);
        for x in [Vec3::new(0.1, 0.2, -0.3), Vec3::new(-0.5, 0.05, 0.4)] {
            let r = x.norm();
            assert_eq!(k.spiky_gradient(&-x, r), -k.spiky_gradient(&x, r));
            assert_eq!(
                k.poly6_gradient(&-x, x.norm_squared()),
                -k.poly6_gradient(&x, x.norm_squared())
            );
        }
    }

    /// The fused evaluation gives exactly the separate functions' values (the frames' bytes do
    /// not depend on which a pass calls), on both pieces, at the join and at `r = 0`.
    #[test]
    fn the_fused_cubic_spline_matches_the_separate_functions() {
        let k = Kernels::new(0.04);
        for q in [0.0, 0.1, 0.25, 0.5, 0.5000001, 0.7, 0.99, 1.0] {
            let x = Vec3::new(0.6, -0.48, 0.64) * (q * 0.04);
            let r_sq = x.norm_squared();
            let (w, factor) = k.cubic_spline_and_gradient_factor(r_sq);
            assert_eq!(w, k.cubic_spline(r_sq.sqrt()), "q {q}");
            assert_eq!(x * factor, k.cubic_spline_gradient(&x, r_sq), "q {q}");
        }
    }
}

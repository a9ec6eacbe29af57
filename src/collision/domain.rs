//! The simulation domain box, and the deterministic "who left it" test the solver removes by.
//!
//! Why it exists: the colliders keep particles out of the model only. A particle that leaves the
//! domain (water running off the edge of the city tile) is removed by the solver; this module
//! gives it the flags for [`Particles::retain`](crate::particles::Particles::retain). The box is
//! closed on both ends: a particle exactly on a face is inside.
//!
//! Not here: reflecting walls at the domain faces (a scene that wants walls models them as a
//! container mesh, [`FluidSide::Inside`](super::FluidSide::Inside)).

use super::{check, CollisionError};
use crate::geometry::Vec3;
use rayon::prelude::*;

/// An axis-aligned box, m.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct DomainBox {
    pub min: Vec3,
    pub max: Vec3,
}

impl DomainBox {
    /// Errors when a coordinate is not finite or `min > max` on an axis.
    pub fn new(min: Vec3, max: Vec3) -> Result<Self, CollisionError> {
        for k in 0..3 {
            check(
                "domain.min",
                min[k],
                min[k] <= max[k],
                "finite and at most domain.max on every axis",
            )?;
            check("domain.max", max[k], true, "finite")?;
        }
        Ok(DomainBox { min, max })
    }

    /// Whether `p` is inside or on the box (a NaN position is outside).
    #[inline]
    pub fn contains(&self, p: &Vec3) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    /// Writes `keep[i] = contains(positions[i])` in parallel and returns how many left the box.
    pub fn mark_inside(&self, positions: &[Vec3], keep: &mut [bool]) -> usize {
        assert_eq!(
            positions.len(),
            keep.len(),
            "positions/keep differ in length"
        );
        keep.par_iter_mut()
            .zip(positions.par_iter())
            .map(|(k, p)| {
                *k = self.contains(p);
                usize::from(!*k)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_is_inside_nan_is_outside() {
        let b = DomainBox::new(Vec3::zeros(), Vec3::repeat(1.0)).unwrap();
        let p = [
            Vec3::new(0.0, 0.5, 1.0),
            Vec3::new(1.0 + 1e-12, 0.5, 0.5),
            Vec3::new(f64::NAN, 0.5, 0.5),
        ];
        let mut keep = [false; 3];
        assert_eq!(b.mark_inside(&p, &mut keep), 2);
        assert_eq!(keep, [true, false, false]);
        assert!(DomainBox::new(Vec3::repeat(1.0), Vec3::zeros()).is_err());
    }
}

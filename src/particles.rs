//! The fluid's particles as a structure of arrays.
//!
//! Why it exists: every stage touches particles (the solver updates them, collision corrects them,
//! the frame writer stores them, reconstruction reads them). Structure-of-arrays keeps each hot
//! loop reading only the fields it needs, contiguously; the neighbour search reorders all arrays
//! together into cell order (METHOD.md section 2) so that neighbours are close in memory.
//!
//! Units: positions in m, velocities in m/s, density in kg/m³, pressure in Pa. World is Z-up.

use crate::geometry::Vec3;

/// A particle's stable identity across frames (its index in the initial fluid blocks).
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ParticleId(pub u32);

/// All particles of the fluid, one array per quantity, all of the same length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    pub id: Vec<ParticleId>,
    pub position: Vec<Vec3>,
    pub velocity: Vec<Vec3>,
    /// Derived each step from the positions (Eq 4).
    pub density: Vec<f64>,
    /// Derived each step from the density by the equation of state (Eq 13 or Tait).
    pub pressure: Vec<f64>,
}

impl Particles {
    /// Particles at rest at the given positions, numbered in order; density and pressure are
    /// filled in by the solver's first density pass.
    pub fn at_rest(positions: Vec<Vec3>, rest_density: f64) -> Self {
        let n = positions.len();
        Particles {
            id: (0..n as u32).map(ParticleId).collect(),
            velocity: vec![Vec3::zeros(); n],
            density: vec![rest_density; n],
            pressure: vec![0.0; n],
            position: positions,
        }
    }

    /// No particles, room for `n`.
    pub fn with_capacity(n: usize) -> Self {
        Particles {
            id: Vec::with_capacity(n),
            position: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
            density: Vec::with_capacity(n),
            pressure: Vec::with_capacity(n),
        }
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Keeps only the particles for which `keep` is true, preserving order.
    pub fn retain(&mut self, keep: &[bool]) {
        retain_marked(&mut self.id, keep);
        retain_marked(&mut self.position, keep);
        retain_marked(&mut self.velocity, keep);
        retain_marked(&mut self.density, keep);
        retain_marked(&mut self.pressure, keep);
    }

    /// Reorders every array so that new index `i` holds old index `order[i]`; `scratch` buffers
    /// are reused across calls so the hot loop allocates nothing after the first step.
    pub fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch) {
        debug_assert_eq!(order.len(), self.len());
        fn gather<T: Copy>(values: &mut Vec<T>, order: &[u32], buffer: &mut Vec<T>) {
            buffer.clear();
            buffer.extend(order.iter().map(|&i| values[i as usize]));
            std::mem::swap(values, buffer);
        }
        gather(&mut self.id, order, &mut scratch.ids);
        gather(&mut self.position, order, &mut scratch.vectors);
        gather(&mut self.velocity, order, &mut scratch.vectors);
        gather(&mut self.density, order, &mut scratch.scalars);
        gather(&mut self.pressure, order, &mut scratch.scalars);
    }
}

/// Reused buffers for [`Particles::permute`].
/// Keeps the values whose `keep` is true, in order (a per-particle array beside
/// [`Particles::retain`]; values past the end of `keep` are kept).
pub(crate) fn retain_marked<T>(values: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter();
    values.retain(|_| *k.next().unwrap_or(&true));
}

#[derive(Default, Debug)]
pub struct PermuteScratch {
    ids: Vec<ParticleId>,
    vectors: Vec<Vec3>,
    scalars: Vec<f64>,
}

impl PermuteScratch {
    /// The vector buffer, lent between permutations (its contents are only meaningful to the
    /// borrower; [`Particles::permute`] overwrites it): the solver keeps the positions of the
    /// start of a step's drift in it instead of in a buffer of its own.
    pub fn vectors(&mut self) -> &mut Vec<Vec3> {
        &mut self.vectors
    }
}

/// Particles of the given ids, each with values that a lossy encoding would change (tests).
#[cfg(test)]
pub(crate) fn sample(ids: impl IntoIterator<Item = u32>) -> Particles {
    let mut p = Particles::default();
    for i in ids {
        let x = f64::from(i) * 1e-3;
        p.id.push(ParticleId(i));
        p.position.push(Vec3::new(x, -0.5 * x, x.sin()));
        p.velocity.push(Vec3::new(1.0 / (x + 1.0), -x, -0.0));
        p.density.push(1000.0 + x);
        p.pressure.push(x * x);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_and_retain_keep_fields_together() {
        let mut p = Particles::at_rest(
            (0..4).map(|i| Vec3::new(i as f64, 0.0, 0.0)).collect(),
            1000.0,
        );
        p.density = vec![10.0, 11.0, 12.0, 13.0];
        let mut scratch = PermuteScratch::default();
        p.permute(&[3, 1, 0, 2], &mut scratch);
        assert_eq!(p.id[0], ParticleId(3));
        assert_eq!(p.position[0].x, 3.0);
        assert_eq!(p.density[0], 13.0);
        p.retain(&[true, false, true, false]);
        assert_eq!(p.id, vec![ParticleId(3), ParticleId(0)]);
        assert_eq!(p.density, vec![13.0, 10.0]);
    }
}

//! How much memory a scene's run needs, estimated from its particle count before any particle
//! is made, so that `simulate` refuses a scene too large for `--max-memory` (exit 2, the size
//! it would need and the limit) instead of aborting in the allocator.
//!
//! The estimate is the initial particle count ([`Scene::particle_count`], counted from the fluid
//! blocks without making them) times the bytes each particle holds in the arrays a run keeps
//! for its whole length: a run only loses particles (they leave the domain), so its start is its
//! largest. The constants below are the rows of the table in `docs/simulate.md` ("Memory"),
//! which also gives a measured peak against the estimate; keep the two in step. Not counted:
//! the model's mesh and grid (`preprocess` checks their size), the volume-map walls' samples
//! (only the particles next to a wall) and the gauges (a few values).

use crate::scene::{GradientCorrection, Scene};
use crate::solver::DensityModel;

/// What a scene's run needs, estimated (see the module doc).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// Particles at the start (the most the run ever holds).
    pub particles: u64,
    pub bytes_per_particle: u64,
    /// `particles × bytes_per_particle`, saturating.
    pub bytes: u64,
}

// Bytes per particle, by owner (docs/simulate.md, "Memory").
/// `Particles`: id u32; position, velocity 3 × f64; density, pressure f64.
const PARTICLES: u64 = 4 + 24 + 24 + 8 + 8;
/// `PermuteScratch`: one id, one vector and one scalar buffer.
const PERMUTE_SCRATCH: u64 = 4 + 24 + 8;
/// `Solver`: accelerations (3 × f64), keep flag, inverse density (f64). (A step's positions
/// before the drift live in the permutation scratch.)
const SOLVER: u64 = 24 + 1 + 8;
/// The cell-index search: keys and radix scratch (u64); order, cell of each particle, lower
/// offsets and cursor, upper offsets (u32); cell codes and starts (at most one cell per
/// particle, u64 + u32); sorted positions (3 × f64).
const SEARCH: u64 = 8 + 8 + 4 + 4 + 4 + 4 + 4 + 12 + 24;
/// The frame writer: row order (u32). Its Arrow columns are built a slice of rows at a time and
/// its encoded pages held a row group (262 144 rows) at a time: a few MiB, not per particle.
/// (The checkpoint streams the particles and the solver's arrays through a small buffer.)
const FRAME_WRITER: u64 = 4;
/// The continuity equation's dρ/dt (f64).
const CONTINUITY: u64 = 8;
/// The kernel correction's 3 × 3 matrix (f64).
const KERNEL_CORRECTION: u64 = 72;
/// DFSPH (`solver/bender2015/`): factor, the three warm starts, increments, residuals, walls'
/// volume, zero pressure and permutation scratch (f64), walls' gradient (3 × f64), the warm
/// starts in the checkpoint (2 × f64), and the conjugate gradients' direction and product
/// (f64), the direction's and the correction's velocities (3 × f64) and the unknowns (bool).
const DFSPH: u64 = 9 * 8 + 24 + 16 + 2 * 8 + 2 * 24 + 1;
/// Neighbour indices (u32, each pair in the lists of both its particles) per neighbour on the
/// initial lattice, with a quarter again for compression and the lists' growth slack (an
/// eighth: `neighbours::ListChunk::reserve`).
const LIST_BYTES_PER_NEIGHBOUR: f64 = 4.0 * 1.25;
/// DFSPH's kernel gradient per pair of the lists (3 × f32), with the lists' allowance.
const DFSPH_BYTES_PER_NEIGHBOUR: f64 = 12.0 * 1.25;

/// The estimate for `scene` (see the module doc for what is counted).
///
/// `n`, the neighbours of a particle on the initial lattice of spacing `s`, is the volume of the
/// support sphere in lattice cells, `(4/3) π (h/s)³` (33.5 at the default `h = 2 s`).
pub fn estimate(scene: &Scene) -> MemoryEstimate {
    let ratio = scene.physics.support_radius / scene.particle_spacing;
    let neighbours = 4.0 / 3.0 * std::f64::consts::PI * ratio.powi(3);
    let lists = (LIST_BYTES_PER_NEIGHBOUR * neighbours).ceil() as u64;
    let continuity = match scene.physics.density {
        DensityModel::Continuity => CONTINUITY,
        _ => 0,
    };
    let correction = match scene.physics.gradient_correction {
        GradientCorrection::Kernel => KERNEL_CORRECTION,
        _ => 0,
    };
    let dfsph = if scene.solver.is_wcsph() {
        0
    } else {
        DFSPH + (DFSPH_BYTES_PER_NEIGHBOUR * neighbours).ceil() as u64
    };
    let fixed = PARTICLES + PERMUTE_SCRATCH + SOLVER + SEARCH + FRAME_WRITER;
    let bytes_per_particle = fixed + lists + continuity + correction + dfsph;
    let particles = scene.particle_count();
    MemoryEstimate {
        particles,
        bytes_per_particle,
        bytes: particles.saturating_mul(bytes_per_particle),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_small_dam_needs_381_bytes_a_particle() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/scenes/validation/small_dam.toml"
        );
        let scene = Scene::load(path).unwrap();
        // 5 × 5 × 10 particles at h = 2 s, summation density, no kernel correction.
        assert_eq!(
            estimate(&scene),
            MemoryEstimate {
                particles: 250,
                bytes_per_particle: 381,
                bytes: 250 * 381,
            }
        );
    }
}

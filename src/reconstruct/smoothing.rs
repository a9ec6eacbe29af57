//! Optional Taubin λ/μ smoothing of the water surface (off by default).
//!
//! Why it exists: marching cubes on a grid of half a particle spacing leaves a faint staircase
//! of the particle lattice; a few Taubin iterations (Taubin 1995: a shrinking Laplacian step
//! `λ = 0.5` followed by an inflating one `μ = −0.53`) remove it without the shrinkage of plain
//! Laplacian smoothing. It is a low-pass filter on the umbrella (uniform-weight) Laplacian: it
//! keeps large features and the volume to first order, but it does not preserve sharp creases.
//!
//! Vertices fitted onto the model stay on it: they are smoothed like the others and projected
//! back onto the model after every step. Each step reads the previous positions only (Jacobi
//! style), so the result does not depend on the thread count. Normals are not recomputed.

use super::fitting;
use super::weld::WorkMesh;
use crate::geometry::{SurfaceField, Vec3};
use rayon::prelude::*;

/// The shrinking step factor.
pub const LAMBDA: f64 = 0.5;
/// The inflating step factor (`1/λ + 1/μ ≈ 0.11`, the pass-band edge Taubin recommends).
pub const MU: f64 = -0.53;

/// Neighbours of each vertex along triangle edges, in compressed rows, sorted.
struct Adjacency {
    start: Vec<usize>,
    neighbours: Vec<u32>,
}

fn adjacency(vertices: usize, triangles: &[[u32; 3]]) -> Adjacency {
    let mut pairs: Vec<(u32, u32)> = triangles
        .par_iter()
        .flat_map_iter(|t| {
            (0..3).flat_map(move |k| {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                [(a, b), (b, a)]
            })
        })
        .collect();
    pairs.par_sort_unstable();
    pairs.dedup();
    let mut start = vec![0usize; vertices + 1];
    for &(a, _) in &pairs {
        start[a as usize + 1] += 1;
    }
    for v in 0..vertices {
        start[v + 1] += start[v];
    }
    Adjacency {
        start,
        neighbours: pairs.into_iter().map(|(_, b)| b).collect(),
    }
}

/// Runs `iterations` Taubin iterations (each a λ step and a μ step).
pub fn taubin(
    mesh: &mut WorkMesh,
    iterations: usize,
    fitted: &[bool],
    model: Option<&dyn SurfaceField>,
) {
    if iterations == 0 || mesh.triangles.is_empty() {
        return;
    }
    let adjacency = adjacency(mesh.positions.len(), &mesh.triangles);
    let mut next = mesh.positions.clone();
    for _ in 0..iterations {
        for factor in [LAMBDA, MU] {
            let current = &mesh.positions;
            next.par_iter_mut().enumerate().for_each(|(v, out)| {
                let row = &adjacency.neighbours[adjacency.start[v]..adjacency.start[v + 1]];
                let x = current[v];
                if row.is_empty() {
                    *out = x;
                    return;
                }
                let mean = row
                    .iter()
                    .fold(Vec3::zeros(), |s, &n| s + current[n as usize])
                    / row.len() as f64;
                *out = x + (mean - x) * factor;
            });
            std::mem::swap(&mut mesh.positions, &mut next);
            if let Some(model) = model {
                fitting::reproject(&mut mesh.positions, fitted, model);
            }
        }
    }
}

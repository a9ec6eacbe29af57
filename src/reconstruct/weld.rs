//! Welding the bricks' pieces into one indexed mesh, and cleaning it after fitting.
//!
//! Why it exists: a grid edge on a face between two bricks is crossed in both; its two copies
//! carry the same edge key (and bit-identical data, see `density_field`). Welding keeps one
//! vertex per key, numbered in ascending key order, so the numbering depends only on the grid,
//! never on the thread count or on which brick finished first.
//!
//! After surface fitting (Eq 21) several vertices can land on the same point of the model (all
//! vertices of a strip that projects onto one line of a wall): [`clean`] merges
//! vertices at bit-identical positions, drops triangles that became degenerate (repeated vertex
//! or zero area) and unused vertices. It does not repair anything else.

use super::extract::BrickMesh;
use crate::geometry::Vec3;
use rayon::prelude::*;

/// An indexed mesh in f64 while it is being built.
#[derive(Clone, Debug, Default)]
pub struct WorkMesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// Merges the bricks (given in ascending brick-key order) into one mesh, freeing each brick's
/// buffers as soon as they are copied (the bricks and the mesh are the peak of a
/// reconstruction's memory).
pub fn weld(mut bricks: Vec<BrickMesh>) -> WorkMesh {
    // (edge key, brick, local index): unique, so an unstable sort is deterministic.
    let mut entries: Vec<(u64, u32, u32)> = bricks
        .par_iter()
        .enumerate()
        .flat_map_iter(|(b, mesh)| {
            mesh.keys
                .iter()
                .enumerate()
                .map(move |(i, &key)| (key, b as u32, i as u32))
        })
        .collect();
    entries.par_sort_unstable();

    let mut offsets = Vec::with_capacity(bricks.len() + 1);
    let mut total = 0usize;
    for mesh in &mut bricks {
        offsets.push(total);
        total += mesh.keys.len();
        mesh.keys = Vec::new();
    }
    offsets.push(total);
    // Global index of each brick-local vertex, flattened by brick.
    let mut global = vec![0u32; total];
    // Sized exactly: grown by doubling, the two buffers could hold twice what they need.
    let unique = entries
        .par_windows(2)
        .filter(|pair| pair[0].0 != pair[1].0)
        .count()
        + usize::from(!entries.is_empty());
    let mut positions = Vec::with_capacity(unique);
    let mut normals = Vec::with_capacity(unique);
    let mut previous = None;
    for &(key, b, i) in &entries {
        if previous != Some(key) {
            let mesh = &bricks[b as usize];
            positions.push(mesh.positions[i as usize]);
            normals.push(mesh.normals[i as usize]);
            previous = Some(key);
        }
        global[offsets[b as usize] + i as usize] = (positions.len() - 1) as u32;
    }
    drop(entries);
    for mesh in &mut bricks {
        mesh.positions = Vec::new();
        mesh.normals = Vec::new();
    }
    let triangles: Vec<[u32; 3]> = bricks
        .par_iter()
        .enumerate()
        .flat_map_iter(|(b, mesh)| {
            let map = &global[offsets[b]..offsets[b + 1]];
            mesh.triangles
                .iter()
                .map(move |t| t.map(|v| map[v as usize]))
        })
        .collect();
    drop(bricks);
    let mut mesh = WorkMesh {
        positions,
        normals,
        triangles,
    };
    fill_missing_normals(&mut mesh);
    mesh
}

/// Gives the (rare) vertices whose field gradient vanished the area-weighted normal of their
/// triangles.
pub fn fill_missing_normals(mesh: &mut WorkMesh) {
    if mesh.normals.iter().all(|n| *n != Vec3::zeros()) {
        return;
    }
    let mut sums = vec![Vec3::zeros(); mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
        let n = (b - a).cross(&(c - a));
        for &v in t {
            sums[v as usize] += n;
        }
    }
    for (normal, sum) in mesh.normals.iter_mut().zip(sums) {
        if *normal == Vec3::zeros() {
            let norm = sum.norm();
            *normal = if norm > 0.0 {
                sum / norm
            } else {
                Vec3::new(0.0, 0.0, 1.0)
            };
        }
    }
}

/// What [`clean`] removed.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct Cleanup {
    pub merged_vertices: usize,
    pub dropped_triangles: usize,
}

/// Merges vertices at identical positions (when `merge`: the caller knows whether any can
/// coincide), drops degenerate triangles and unused vertices. `flags` (e.g. "fitted") follow
/// their vertices.
pub fn clean(mesh: &mut WorkMesh, flags: &mut Vec<bool>, merge: bool) -> Cleanup {
    let n = if merge { mesh.positions.len() } else { 0 };
    // Representative of each vertex: the lowest index at the same position.
    let mut order: Vec<u32> = (0..n as u32).collect();
    let bits = |v: u32| mesh.positions[v as usize].map(|x| x.to_bits());
    order.par_sort_unstable_by_key(|&v| (bits(v).x, bits(v).y, bits(v).z, v));
    let mut representative: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    let mut merged = 0;
    for pair in order.windows(2) {
        if bits(pair[0]) == bits(pair[1]) {
            representative[pair[1] as usize] = representative[pair[0] as usize];
            merged += 1;
        }
    }
    let before = mesh.triangles.len();
    let positions = &mesh.positions;
    mesh.triangles = mesh
        .triangles
        .par_iter()
        .map(|t| t.map(|v| representative[v as usize]))
        .filter(|t| {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return false;
            }
            let [a, b, c] = t.map(|v| positions[v as usize]);
            (b - a).cross(&(c - a)).norm_squared() > 0.0
        })
        .collect();
    let dropped = before - mesh.triangles.len();
    if merged + dropped > 0 {
        compact(mesh, flags);
    }
    Cleanup {
        merged_vertices: merged,
        dropped_triangles: dropped,
    }
}

/// Removes vertices no triangle uses, keeping the others in order.
fn compact(mesh: &mut WorkMesh, flags: &mut Vec<bool>) {
    let mut used = vec![false; mesh.positions.len()];
    for t in &mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut renumber = vec![u32::MAX; used.len()];
    let mut next = 0u32;
    for (v, &u) in used.iter().enumerate() {
        if u {
            renumber[v] = next;
            next += 1;
        }
    }
    let keep = |v: &usize| used[*v];
    mesh.positions = (0..used.len())
        .filter(keep)
        .map(|v| mesh.positions[v])
        .collect();
    mesh.normals = (0..used.len())
        .filter(keep)
        .map(|v| mesh.normals[v])
        .collect();
    *flags = (0..used.len()).filter(keep).map(|v| flags[v]).collect();
    for t in &mut mesh.triangles {
        *t = t.map(|v| renumber[v as usize]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cleanup_merges_coincident_vertices_and_drops_collapsed_triangles() {
        let p = |x: f64, y: f64| Vec3::new(x, y, 0.0);
        let mut mesh = WorkMesh {
            // Vertex 3 coincides with vertex 1: triangle [1, 2, 3] collapses.
            positions: vec![
                p(0.0, 0.0),
                p(1.0, 0.0),
                p(0.0, 1.0),
                p(1.0, 0.0),
                p(9.0, 9.0),
            ],
            normals: vec![Vec3::z(); 5],
            triangles: vec![[0, 1, 2], [1, 2, 3], [3, 2, 0]],
        };
        let mut flags = vec![false, true, false, true, true];
        let cleanup = clean(&mut mesh, &mut flags, true);
        assert_eq!(
            cleanup,
            Cleanup {
                merged_vertices: 1,
                dropped_triangles: 1
            }
        );
        // Vertex 3 and the unused vertex 4 are gone.
        assert_eq!(mesh.positions.len(), 3);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [1, 2, 0]]);
        assert_eq!(flags, vec![false, true, false]);
    }
}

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

/// An indexed mesh, positions in f64 while it is being built (fitting and smoothing move
/// them), normals in f32 (nothing computes with them).
#[derive(Clone, Debug, Default)]
pub struct WorkMesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Merges the bricks (given in ascending brick-key order) into one mesh, freeing each brick's
/// buffers as soon as they are copied (the bricks and the mesh are the peak of a
/// reconstruction's memory). Every buffer is allocated at its final size and filled in
/// place: a collect of unknown length would hold its pieces and the whole at once.
pub fn weld(mut bricks: Vec<BrickMesh>) -> WorkMesh {
    let vertex_offsets = prefix_sums(bricks.iter().map(|mesh| mesh.keys.len()));
    let total = vertex_offsets[bricks.len()];
    // (edge key, brick, local index): unique, so an unstable sort is deterministic.
    let mut entries = vec![(0u64, 0u32, 0u32); total];
    split_by(&mut entries, &vertex_offsets)
        .into_par_iter()
        .zip(bricks.par_iter())
        .enumerate()
        .for_each(|(b, (slice, mesh))| {
            for (i, (entry, &key)) in slice.iter_mut().zip(&mesh.keys).enumerate() {
                *entry = (key, b as u32, i as u32);
            }
        });
    entries.par_sort_unstable();
    for mesh in &mut bricks {
        mesh.keys = Vec::new();
    }
    // Global index of each brick-local vertex, flattened by brick.
    let mut global = vec![0u32; total];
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
        global[vertex_offsets[b as usize] + i as usize] = (positions.len() - 1) as u32;
    }
    drop(entries);
    for mesh in &mut bricks {
        mesh.positions = Vec::new();
        mesh.normals = Vec::new();
    }
    release_freed_memory();
    let triangle_offsets = prefix_sums(bricks.iter().map(|mesh| mesh.triangles.len()));
    let mut triangles = vec![[0u32; 3]; triangle_offsets[bricks.len()]];
    split_by(&mut triangles, &triangle_offsets)
        .into_par_iter()
        .zip(bricks.par_iter_mut())
        .enumerate()
        .for_each(|(b, (slice, mesh))| {
            let map = &global[vertex_offsets[b]..vertex_offsets[b + 1]];
            for (out, t) in slice.iter_mut().zip(&mesh.triangles) {
                *out = t.map(|v| map[v as usize]);
            }
            mesh.triangles = Vec::new();
        });
    drop(bricks);
    release_freed_memory();
    let mut mesh = WorkMesh {
        positions,
        normals,
        triangles,
    };
    fill_missing_normals(&mut mesh);
    mesh
}

/// Hands the freed bricks' pages back to the system. Why: the bricks are many small buffers
/// that glibc's allocator keeps resident once freed (its heaps only shrink from the top), so
/// without this the freed bricks (about 580 MB for a 1 M-particle frame at cube s/4) stay in
/// the process's memory beside the welded mesh that replaces them. `malloc_trim` returns every
/// free page of every heap (glibc 2.8 and later). Elsewhere a no-op.
fn release_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn malloc_trim(pad: usize) -> i32;
        }
        // SAFETY: malloc_trim only walks and trims glibc's own heaps; it takes no pointer.
        unsafe {
            malloc_trim(0);
        }
    }
}

/// `[0, n0, n0 + n1, …]`: where each brick's share starts, and the total last.
fn prefix_sums(counts: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut sums = vec![0];
    for count in counts {
        sums.push(sums[sums.len() - 1] + count);
    }
    sums
}

/// `values` cut at `offsets` (from [`prefix_sums`]) into one slice per brick.
fn split_by<'a, T>(mut values: &'a mut [T], offsets: &[usize]) -> Vec<&'a mut [T]> {
    offsets
        .windows(2)
        .map(|pair| {
            let (head, tail) = std::mem::take(&mut values).split_at_mut(pair[1] - pair[0]);
            values = tail;
            head
        })
        .collect()
}

/// Gives the (rare) vertices whose field gradient vanished the area-weighted normal of their
/// triangles.
pub fn fill_missing_normals(mesh: &mut WorkMesh) {
    if mesh.normals.iter().all(|n| *n != [0.0; 3]) {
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
        if *normal == [0.0; 3] {
            let norm = sum.norm();
            let unit = if norm > 0.0 {
                sum / norm
            } else {
                Vec3::new(0.0, 0.0, 1.0)
            };
            *normal = unit.cast::<f32>().into();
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
    // In place (a filtered collect would hold the old triangles, its pieces and the result).
    mesh.triangles
        .par_iter_mut()
        .for_each(|t| *t = t.map(|v| representative[v as usize]));
    let positions = &mesh.positions;
    let keep: Vec<bool> = mesh
        .triangles
        .par_iter()
        .map(|t| {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return false;
            }
            let [a, b, c] = t.map(|v| positions[v as usize]);
            (b - a).cross(&(c - a)).norm_squared() > 0.0
        })
        .collect();
    let mut kept = keep.iter();
    mesh.triangles.retain(|_| kept.next() == Some(&true));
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
            normals: vec![[0.0, 0.0, 1.0]; 5],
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

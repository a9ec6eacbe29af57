//! The initial fluid: lattice sites filling the scene's fluid blocks.
//!
//! Why it exists: every run starts from particles at rest on a cubic lattice of pitch
//! `particle_spacing` (the particle mass is calibrated on this lattice so that a particle inside
//! it has the rest density: see the scene's module doc). The lattice is anchored at the first
//! fluid block's `min` corner and cell-centred: site `(i, j, k)` is at
//! `fluid[0].min + (i + ½, j + ½, k + ½) s`, so a block standing on a wall starts half a spacing
//! off it (its true boundary is the wall) whatever the domain box. A block takes the sites whose
//! centres lie in `[min, max)`, so a block `[0, L]` holds `L / s` layers and two blocks sharing a
//! face share no site; sites of overlapping blocks are kept once, by the first block
//! (deterministic, no hash set: a site is skipped when it lies in an earlier block's index
//! range).
//!
//! It does not check that the blocks are clear of the model: a block inside a building is the
//! scene author's mistake, and the collision stage pushes such particles out.

use super::Scene;
use crate::geometry::Vec3;

/// Half-open lattice index range `[low, high)` on each axis.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
struct IndexBox {
    low: [i64; 3],
    high: [i64; 3],
}

impl IndexBox {
    fn contains(&self, site: [i64; 3]) -> bool {
        (0..3).all(|a| site[a] >= self.low[a] && site[a] < self.high[a])
    }
    fn count(&self) -> u64 {
        (0..3)
            .map(|a| (self.high[a] - self.low[a]).max(0) as u64)
            .product()
    }
}

/// The sites of block `index`: the smallest `i` with `min <= (i + ½) s` up to, exclusive, the
/// smallest `i` with `max <= (i + ½) s`. The relative tolerance of 1e-9 spacing puts a face that
/// lies on a site (up to rounding) consistently on the including side of `min` and the excluding
/// side of `max`.
fn index_box(scene: &Scene, index: usize) -> IndexBox {
    let s = scene.particle_spacing;
    let origin = lattice_origin(scene);
    let block = &scene.fluid[index];
    let first = |value: f64, axis: usize| ((value - origin[axis]) / s - 0.5 - 1e-9).ceil() as i64;
    IndexBox {
        low: [0, 1, 2].map(|a| first(block.min[a], a)),
        high: [0, 1, 2].map(|a| first(block.max[a], a)),
    }
}

/// The corner the lattice is anchored at: the first block's `min` (the domain's when there is
/// no fluid, which yields no sites anyway).
fn lattice_origin(scene: &Scene) -> [f64; 3] {
    scene
        .fluid
        .first()
        .map_or(scene.domain.min, |block| block.min)
}

/// Sites of block `index` on their own (before removing overlaps).
pub(crate) fn block_count(scene: &Scene, index: usize) -> u64 {
    index_box(scene, index).count()
}

fn for_each_site(scene: &Scene, mut visit: impl FnMut([i64; 3])) {
    let boxes: Vec<IndexBox> = (0..scene.fluid.len())
        .map(|b| index_box(scene, b))
        .collect();
    for (b, current) in boxes.iter().enumerate() {
        let earlier = &boxes[..b];
        for k in current.low[2]..current.high[2] {
            for j in current.low[1]..current.high[1] {
                for i in current.low[0]..current.high[0] {
                    let site = [i, j, k];
                    if !earlier.iter().any(|e| e.contains(site)) {
                        visit(site);
                    }
                }
            }
        }
    }
}

pub(crate) fn particle_count(scene: &Scene) -> u64 {
    // Without overlaps the count is a sum of products; only overlapping scenes walk the sites.
    let boxes: Vec<IndexBox> = (0..scene.fluid.len())
        .map(|b| index_box(scene, b))
        .collect();
    let overlapping = boxes.iter().enumerate().any(|(b, x)| {
        boxes[..b]
            .iter()
            .any(|y| (0..3).all(|a| x.low[a] < y.high[a] && y.low[a] < x.high[a]))
    });
    if !overlapping {
        return boxes.iter().map(IndexBox::count).sum();
    }
    let mut count = 0u64;
    for_each_site(scene, |_| count += 1);
    count
}

pub(crate) fn fluid_positions(scene: &Scene) -> Vec<Vec3> {
    let s = scene.particle_spacing;
    let origin = Vec3::from(lattice_origin(scene));
    let mut positions = Vec::with_capacity(particle_count(scene) as usize);
    for_each_site(scene, |[i, j, k]| {
        positions.push(origin + Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * s);
    });
    positions
}

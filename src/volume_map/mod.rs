//! Boundary volume maps: the wall's contribution to the SPH sums, precomputed on the cells of the
//! nearest-face grid (after Bender, Kugelstadt, Weiler, Koschier 2019, "Volume maps: an implicit
//! boundary representation for SPH", MIG '19, and the density maps of Koschier & Bender 2017,
//! "Density maps for improved SPH boundary handling", SCA '17).
//!
//! Why it exists: the paper's walls (METHOD.md 3) are not part of the SPH sums, so a particle at
//! a wall lacks the kernel's part behind it: no pressure at walls, a density deficit that clamps
//! it to zero. The volume map stores, for the scene's support radius `h`, the integrals of the
//! kernels over the solid within `h` of every point of the grid's band ([`WallFields`]: the
//! boundary volume `Λ`, its gradient `G`, the first moment `M` and the viscous integral `L`), so
//! that the wall model adds the solid's share to each particle's density and force exactly as
//! a continuum of wall particles would.
//!
//! Representation, per stored cell of the grid: a *proxy* (the closed forms of up to
//! [`MAX_PLANES`] planes of the faces near the cell, [`half_space`], plus the whole ball for a
//! cell deep in the solid) and a *residual* (the exact fields minus the proxy at nodes of the
//! cell, interpolated: trilinear from the 8 corners where that is within 1e-3 of the
//! triquadratic interpolation from 27 nodes at half-cell spacing, triquadratic otherwise). Where
//! one complete plane is all the solid within reach
//! of the cell (floors, walls, the ground away from buildings) the residual is zero and the
//! answer is exact; near edges and corners the residual is the smooth wedge remainder (the
//! proxy's planes are infinite) and the interpolation is second or third order in the cell
//! size (`tests/volume_map.rs` measures it). The exact fields at the nodes come from
//! [`surface::fields_from_faces`]. Points are nudged by 1e-6 of a cell in a fixed direction
//! before evaluation so that no node sits exactly on a face's plane.
//!
//! The fields are those of the model's *inside* (behind the outward normals); a container
//! scene uses [`WallFields::complement`]. What it does not do: moving walls, a support radius
//! other than the one it was built for (the grid records it; `simulate` refuses another).

pub mod build;
pub mod fields;
pub mod surface;

pub use build::MapStats;
pub use build::Winding;
pub use fields::{half_space, WallFields, FIELD_COUNT};

use crate::collision::FluidSide;
use crate::distance_grid::DistanceGrid;
use crate::geometry::Vec3;

/// Planes in a cell's proxy.
pub const MAX_PLANES: usize = 3;
/// "None" in the index arrays.
pub const NONE: u32 = u32::MAX;

/// How a cell's residual is stored: nothing (the proxy is exact), the 8 corners (trilinear), or
/// the 27 nodes at half-cell spacing (triquadratic Lagrange).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum ResidualOrder {
    None,
    Linear,
    Quadratic,
}

impl ResidualOrder {
    /// Nodes along an edge of the cell.
    pub fn nodes_per_axis(self) -> usize {
        match self {
            ResidualOrder::None => 0,
            ResidualOrder::Linear => 2,
            ResidualOrder::Quadratic => 3,
        }
    }
    /// Scalars stored: nodes × [`FIELD_COUNT`].
    pub fn values(self) -> usize {
        self.nodes_per_axis().pow(3) * FIELD_COUNT
    }
}

/// How one cell's fields are made.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct CellMap {
    /// Faces whose planes are the proxy's half-spaces, [`NONE`]-padded.
    pub planes: [u32; MAX_PLANES],
    /// Whether the proxy starts from the whole ball (a cell whose reach is all solid).
    pub full: bool,
    pub order: ResidualOrder,
    /// Offset of the residual's values (node `i + n j + n² k` at `(i, j, k)/(n − 1)` cells from
    /// the low corner, its [`FIELD_COUNT`] fields consecutive); 0 without a residual.
    pub residual: u32,
}

/// The volume map of a grid (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeMap {
    support_radius: f64,
    /// The side of the surface the map is accurate on (`None`: both).
    fluid_side: Option<FluidSide>,
    /// Per cell slot of the grid (`brick · 512 + local`): index into `cells`, or [`NONE`].
    slot_map: Vec<u32>,
    cells: Vec<CellMap>,
    /// The residuals' node values, concatenated.
    values: Vec<f32>,
}

impl VolumeMap {
    /// Assembles a map from its parts (the file reader and the build); `None` if an index is
    /// out of range.
    pub(crate) fn from_parts(
        support_radius: f64,
        fluid_side: Option<FluidSide>,
        slot_map: Vec<u32>,
        cells: Vec<CellMap>,
        values: Vec<f32>,
        faces: usize,
    ) -> Option<VolumeMap> {
        let cells_ok = slot_map
            .iter()
            .all(|&c| c == NONE || (c as usize) < cells.len());
        let maps_ok = cells.iter().all(|m| {
            (m.residual as usize)
                .checked_add(m.order.values())
                .is_some_and(|end| end <= values.len())
                && m.planes.iter().all(|&f| f == NONE || (f as usize) < faces)
        });
        (support_radius.is_finite() && support_radius > 0.0 && cells_ok && maps_ok).then_some(
            VolumeMap {
                support_radius,
                fluid_side,
                slot_map,
                cells,
                values,
            },
        )
    }

    /// The support radius `h` it was built for, m.
    pub fn support_radius(&self) -> f64 {
        self.support_radius
    }

    /// The side of the surface the map was built for (`None`: both).
    pub fn fluid_side(&self) -> Option<FluidSide> {
        self.fluid_side
    }

    pub(crate) fn slot_map(&self) -> &[u32] {
        &self.slot_map
    }
    pub(crate) fn cells(&self) -> &[CellMap] {
        &self.cells
    }
    pub(crate) fn values(&self) -> &[f32] {
        &self.values
    }

    /// Cells with a map, and of those the ones with a linear and with a quadratic residual.
    pub fn counts(&self) -> (usize, usize, usize) {
        let mut counts = (0, 0, 0);
        for &c in self.slot_map.iter().filter(|&&c| c != NONE) {
            counts.0 += 1;
            match self.cells[c as usize].order {
                ResidualOrder::Linear => counts.1 += 1,
                ResidualOrder::Quadratic => counts.2 += 1,
                ResidualOrder::None => {}
            }
        }
        counts
    }

    /// Bytes in memory.
    pub fn memory_bytes(&self) -> u64 {
        (self.slot_map.len() * 4
            + self.cells.len() * std::mem::size_of::<CellMap>()
            + self.values.len() * 4) as u64
    }

    /// The fields of the model's inside at `p` (`None`: `p` is not in a mapped cell, i.e.
    /// farther than the grid's band from the surface).
    pub fn fields(&self, grid: &DistanceGrid, p: &Vec3) -> Option<WallFields> {
        self.fields_in_cell(grid, p).map(|(fields, _)| fields)
    }

    /// [`fields`](Self::fields) and the grid cell slot of `p`.
    pub fn fields_in_cell(&self, grid: &DistanceGrid, p: &Vec3) -> Option<(WallFields, usize)> {
        let (slot, within) = grid.cell_of(p)?;
        let index = *self.slot_map.get(slot)?;
        if index == NONE {
            return None;
        }
        let map = &self.cells[index as usize];
        let fields = proxy(
            map,
            &grid.normals().face,
            grid.face_corners(),
            p,
            self.support_radius,
        );
        let start = map.residual as usize;
        let values = &self.values[start..start + map.order.values()];
        let fields = match map.order {
            ResidualOrder::None => fields,
            ResidualOrder::Linear => fields + interpolate::<2>(values, within),
            ResidualOrder::Quadratic => fields + interpolate::<3>(values, within),
        };
        Some((fields, slot))
    }
}

/// The proxy of `map` at `p` (the planes' closed forms, and the whole ball if `full`).
pub(crate) fn proxy(
    map: &CellMap,
    normals: &[Vec3],
    corners: &[[Vec3; 3]],
    p: &Vec3,
    h: f64,
) -> WallFields {
    let mut fields = if map.full {
        WallFields::full(h)
    } else {
        WallFields::default()
    };
    for &face in map.planes.iter().take_while(|&&f| f != NONE) {
        let n = normals[face as usize];
        fields = fields + half_space(n.dot(&(p - corners[face as usize][0])), &n, h);
    }
    fields
}

/// Lagrange weights of `N` equally spaced nodes on [0, 1] at `u` (N = 2: linear, 3: quadratic).
#[inline]
pub(crate) fn lagrange<const N: usize>(u: f64) -> [f64; N] {
    let mut w = [0.0; N];
    if N == 2 {
        w[0] = 1.0 - u;
        w[1] = u;
    } else {
        w[0] = (1.0 - u) * (1.0 - 2.0 * u);
        w[1] = 4.0 * u * (1.0 - u);
        w[2] = u * (2.0 * u - 1.0);
    }
    w
}

/// Tensor-product Lagrange interpolation of node values (`N` per axis) at `t` in [0, 1]³.
pub(crate) fn interpolate<const N: usize>(values: &[f32], t: [f64; 3]) -> WallFields {
    let (wx, wy, wz) = (
        lagrange::<N>(t[0]),
        lagrange::<N>(t[1]),
        lagrange::<N>(t[2]),
    );
    let mut out = [0.0; FIELD_COUNT];
    for (k, wk) in wz.iter().enumerate() {
        for (j, wj) in wy.iter().enumerate() {
            let wjk = wj * wk;
            for (i, wi) in wx.iter().enumerate() {
                let weight = wi * wjk;
                let base = (i + N * (j + N * k)) * FIELD_COUNT;
                for (f, o) in out.iter_mut().enumerate() {
                    *o += weight * values[base + f] as f64;
                }
            }
        }
    }
    WallFields::from_array(&out)
}

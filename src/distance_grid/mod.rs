//! The nearest-face grid (METHOD.md 3, "distance method", and 4, surface fitting): for any point
//! within `band` of the model, the exact distance, signed distance, closest point, nearest face
//! and outward pseudonormal; `None` farther away (the paper's NULL cell: no collision possible).
//!
//! Why it exists: the collision pass and the surface fitting ask "where is the model from here"
//! for every particle or vertex, every step. The paper stores a pointer to the nearest face per
//! cell; a single pointer is only exact at the cell centre. This grid stores, per cell, the
//! short list of faces that can be nearest to *some* point of the cell (the rule and its proof
//! are in `docs/formats.md`), and the query evaluates those exactly: no interpolation, the same
//! answer as a brute-force search over all faces, bit for bit.
//!
//! Storage is sparse (memory grows with the band around the surface, not the bounding volume):
//! the grid is cut into bricks of 8³ cells; only bricks holding a non-empty cell are stored,
//! as sorted brick keys (binary search) with a dense per-brick table of offsets into one array
//! of candidate faces (CSR). Build: [`build`]; file format: [`file`].
//!
//! It does not handle moving geometry, and does not answer beyond the band.

pub mod build;
pub mod file;
mod map_layer;
pub mod normals;
pub mod run;
pub mod sign;

pub use build::{BuildOptions, BuildStats};
pub use normals::Pseudonormals;

use crate::cli::{Classify, ExitKind};
use crate::geometry::{
    closest_point_on_triangle, Aabb, FaceId, SurfaceField, SurfaceQuery, TriangleFeature, Vec3,
};
use crate::mesh::TriMesh;
use std::path::PathBuf;

/// Cells per brick along each axis (a format constant).
pub const BRICK: usize = 8;
/// Cells per brick.
pub const BRICK_CELLS: usize = BRICK * BRICK * BRICK;

/// What a grid is built for: the two numbers that, with the mesh, determine it.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct GridParams {
    /// Edge of a cubic cell, m.
    pub cell_size: f64,
    /// Queries answer for points within this distance of the surface, m (the collision
    /// distance `d` and fitting distance `d_s` of METHOD.md; both are `h` in the paper).
    pub band: f64,
}

impl GridParams {
    /// The defaults for an SPH support radius `h`: band `h` (METHOD.md: `d = d_s = h`) and
    /// cell size `h / 2` (see docs/formats.md: halving the cell keeps the candidate lists
    /// short at 8× the cells; `h` itself makes the lists on curved or detailed surfaces long).
    pub fn for_support_radius(support_radius: f64) -> GridParams {
        GridParams {
            cell_size: support_radius / 2.0,
            band: support_radius,
        }
    }

    /// Checks both are positive and finite.
    pub fn validate(&self) -> Result<(), GridError> {
        for (field, value) in [("cell size", self.cell_size), ("band", self.band)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GridError::Params(format!(
                    "{field} {value} m: expected a positive finite number of metres"
                )));
            }
        }
        Ok(())
    }

    /// blake3 of a tag and both values (f64, little-endian): stored in the grid file.
    pub fn hash(&self) -> [u8; 32] {
        let mut hasher = blake3::Hasher::new();
        hasher.update(b"floodsph grid params");
        hasher.update(&self.cell_size.to_le_bytes());
        hasher.update(&self.band.to_le_bytes());
        *hasher.finalize().as_bytes()
    }

    /// Half the diagonal of a cell, m.
    pub fn half_diagonal(&self) -> f64 {
        0.5 * 3f64.sqrt() * self.cell_size
    }
}

/// Why a grid could not be built, read or used.
#[derive(Debug, thiserror::Error)]
pub enum GridError {
    #[error("{0}")]
    Params(String),
    #[error("the grid would need {}{}, over --max-memory {}; use a larger --cell-size, a narrower --band, or raise --max-memory", if *.exact { "" } else { "about " }, format_bytes(*.needed), format_bytes(*.limit))]
    TooLarge {
        needed: u64,
        limit: u64,
        exact: bool,
    },
    #[error("{}: cannot read", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: cannot write", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {what}; rebuild it with `preprocess MESH -o {}`", path.display(), path.display())]
    Format { path: PathBuf, what: String },
    #[error("{what}; rebuild it with `preprocess MESH -o GRID`")]
    Stale { what: String },
    #[error("{source_name}: line {line}: {what}")]
    Points {
        source_name: String,
        line: usize,
        what: String,
    },
    #[error("{source_name}: cannot read")]
    ReadPoints {
        source_name: String,
        #[source]
        source: std::io::Error,
    },
    #[error("writing the probe results")]
    WriteResults(#[source] std::io::Error),
}

impl Classify for GridError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            GridError::WriteResults(_) => ExitKind::Runtime,
            // A missing directory or a read-only place is the user's to fix; a full disk is not.
            GridError::Write { source, .. } => source.exit_kind(),
            GridError::ReadPoints { source, .. } => source.exit_kind(),
            GridError::Read { source, .. } => source.exit_kind(),
            _ => ExitKind::BadInput,
        }
    }
}

pub use crate::memory::format_bytes;

/// Counts over the stored cells.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct CellStats {
    /// Non-empty cells.
    pub cells: u64,
    /// Stored bricks (of [`BRICK_CELLS`] cells each).
    pub bricks: u64,
    /// Candidate faces over all cells.
    pub candidates: u64,
    /// Most candidates of one cell.
    pub max_candidates: u32,
}

impl CellStats {
    pub fn mean_candidates(&self) -> f64 {
        self.candidates as f64 / self.cells.max(1) as f64
    }
}

/// The grid: the mesh it answers for, its pseudonormals, and the sparse cell table.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceGrid {
    params: GridParams,
    /// Corner of cell (0, 0, 0), m.
    origin: Vec3,
    /// Cells along x, y, z.
    dims: [u32; 3],
    mesh: TriMesh,
    mesh_hash: [u8; 32],
    normals: Pseudonormals,
    /// Keys `(bz · nby + by) · nbx + bx` of the stored bricks, ascending.
    brick_keys: Vec<u64>,
    /// Finds a brick's key among them (derived, not stored in the file).
    brick_lookup: BrickLookup,
    /// `BRICK_CELLS` offsets per stored brick, plus one: cell `k` of brick `b` holds
    /// `candidates[cell_start[b·512 + k] .. cell_start[b·512 + k + 1]]`; empty when equal.
    /// Local cell index `k = (lz · 8 + ly) · 8 + lx`.
    cell_start: Vec<u32>,
    /// Candidate faces of each cell, by increasing distance from the cell centre (ties: by index),
    /// so that the first is usually the answer and the others are skipped by their boxes.
    candidates: Vec<u32>,
    /// The corners of every face, contiguous (derived from `mesh`, not stored in the file): a
    /// query touches one cache line per candidate instead of four.
    corners: Vec<[Vec3; 3]>,
    /// The bounding box of every face (derived): a cheap lower bound that skips most candidates.
    boxes: Vec<Aabb>,
    /// The boundary volume map for one support radius, if built ([`crate::volume_map`]).
    volume_map: Option<crate::volume_map::VolumeMap>,
    /// The mesh report of `preprocess` (`MeshReport::to_json`), if recorded.
    mesh_report: Option<String>,
    /// The winding-number sign near unreliable faces ([`sign`]), if any.
    winding_sign: Option<sign::WindingSign>,
}

impl DistanceGrid {
    /// Builds the grid of `mesh` (see [`build`]).
    pub fn build(
        mesh: TriMesh,
        params: &GridParams,
        options: &BuildOptions,
    ) -> Result<(DistanceGrid, BuildStats), GridError> {
        build::build(mesh, params, options)
    }

    pub fn params(&self) -> &GridParams {
        &self.params
    }
    pub fn origin(&self) -> Vec3 {
        self.origin
    }
    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }
    pub fn vertices(&self) -> &[Vec3] {
        &self.mesh.vertices
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.mesh.triangles
    }
    pub fn normals(&self) -> &Pseudonormals {
        &self.normals
    }
    /// The mesh report recorded by `preprocess` (JSON, `crate::mesh::report::MeshReport`).
    pub fn mesh_report(&self) -> Option<&str> {
        self.mesh_report.as_deref()
    }

    /// Records the mesh report (JSON) in the grid (it is saved with it).
    pub fn set_mesh_report(&mut self, json: String) {
        self.mesh_report = Some(json);
    }

    /// Answers the sign with the winding number in the cells near the faces that `analysis`
    /// (of this grid's mesh) finds unreliable (see [`sign::cells_near`]), with the analysis'
    /// closure. Returns the number of such cells.
    pub fn set_winding_sign(&mut self, analysis: &crate::mesh::report::MeshAnalysis) -> u64 {
        let cells = sign::cells_near(self, analysis);
        let closure = analysis.closure.triangles.clone();
        self.winding_sign = sign::WindingSign::new(&self.corners, cells, closure);
        self.winding_sign.as_ref().map_or(0, |s| s.count())
    }

    /// The winding-number sign layer, if any cell has one.
    pub fn winding_sign(&self) -> Option<&sign::WindingSign> {
        self.winding_sign.as_ref()
    }

    pub(crate) fn set_winding_sign_layer(&mut self, layer: Option<sign::WindingSign>) {
        self.winding_sign = layer;
    }

    /// `q` with the sign of the union's inside in a winding-number cell (`slot`): the distance
    /// negated and the normal turned where the winding number disagrees with the pseudonormal.
    fn signed(&self, slot: Option<usize>, p: &Vec3, mut q: SurfaceQuery) -> SurfaceQuery {
        if let (Some(sign), Some(slot)) = (&self.winding_sign, slot) {
            if sign.covers(slot) && q.distance > 0.0 {
                let inside = sign.inside(p);
                if inside != (q.signed_distance < 0.0) {
                    q.signed_distance = -q.signed_distance;
                    q.normal = -q.normal;
                }
            }
        }
        q
    }

    /// Whether `p` is behind the model's surface (inside the union of its solids), from its
    /// nearest face among `near` (which must hold it), or the winding number in its cell.
    pub fn inside_among(&self, p: &Vec3, near: &[u32]) -> bool {
        let slot = self.cell_of(p).map(|(slot, _)| slot);
        match self.nearest_among(p, near.iter().copied()) {
            Some(q) => self.signed(slot, p, q).signed_distance < 0.0,
            None => false,
        }
    }

    /// The boundary volume map, if the grid was built with one.
    pub fn volume_map(&self) -> Option<&crate::volume_map::VolumeMap> {
        self.volume_map.as_ref()
    }

    /// Builds and attaches the volume map for support radius `h` (m), replacing any; the
    /// winding number decides the model's inside ([`crate::volume_map::build`]).
    pub fn build_volume_map(
        &mut self,
        h: f64,
        fluid_side: Option<crate::collision::FluidSide>,
        winding: &crate::volume_map::build::Winding,
        progress: Option<&(dyn Fn(u64, u64) + Sync)>,
    ) -> Result<crate::volume_map::MapStats, GridError> {
        let (map, stats) = crate::volume_map::build::build(self, h, fluid_side, winding, progress)?;
        self.volume_map = Some(map);
        Ok(stats)
    }

    /// The [`TriMesh::hash`] of the mesh it was built from.
    pub fn mesh_hash(&self) -> [u8; 32] {
        self.mesh_hash
    }

    /// Refuses a grid built from another mesh or with other parameters (a stale artifact).
    pub fn check_built_from(&self, mesh: &TriMesh, params: &GridParams) -> Result<(), GridError> {
        if mesh.hash() != self.mesh_hash {
            return Err(GridError::Stale {
                what: format!(
                    "the grid was built from another mesh (mesh hash {}, the scene's mesh has {})",
                    short_hex(&self.mesh_hash),
                    short_hex(&mesh.hash())
                ),
            });
        }
        if params.hash() != self.params.hash() {
            return Err(GridError::Stale {
                what: format!(
                    "the grid was built with cell size {} m and band {} m, the scene needs cell size {} m and band {} m",
                    self.params.cell_size, self.params.band, params.cell_size, params.band
                ),
            });
        }
        Ok(())
    }

    /// Bytes of the in-memory structure (mesh, normals, cell table).
    pub fn memory_bytes(&self) -> u64 {
        let v = self.mesh.vertices.len() as u64;
        let f = self.mesh.triangles.len() as u64;
        v * (24 + 24)
            + f * (12 + 24 + 72 + 72 + 48)
            + self.brick_keys.len() as u64 * 8
            + self.brick_lookup.dense.len() as u64 * 4
            + self.cell_start.len() as u64 * 4
            + self.candidates.len() as u64 * 4
            + self.volume_map.as_ref().map_or(0, |m| m.memory_bytes())
    }

    /// Counts over the stored cells (one pass over the table).
    pub fn cell_stats(&self) -> CellStats {
        let mut cells = 0;
        let mut max_candidates = 0;
        for w in self.cell_start.windows(2) {
            let n = w[1] - w[0];
            if n > 0 {
                cells += 1;
                max_candidates = max_candidates.max(n);
            }
        }
        CellStats {
            cells,
            bricks: self.brick_keys.len() as u64,
            candidates: self.candidates.len() as u64,
            max_candidates,
        }
    }

    /// The cell holding `p`: its slot in the cell table (`brick · 512 + local`) and the
    /// position of `p` inside it, each coordinate in [0, 1]; `None` outside the grid's box or in
    /// a brick that is not stored.
    pub(crate) fn cell_of(&self, p: &Vec3) -> Option<(usize, [f64; 3])> {
        let s = self.params.cell_size;
        let mut cell = [0usize; 3];
        let mut within = [0.0; 3];
        for k in 0..3 {
            let x = (p[k] - self.origin[k]) / s;
            let floor = x.floor();
            // Also false for NaN.
            if !(floor >= 0.0 && floor < self.dims[k] as f64) {
                return None;
            }
            cell[k] = floor as usize;
            within[k] = x - floor;
        }
        let nb = brick_dims(self.dims);
        let key = ((cell[2] / BRICK) as u64 * nb[1] + (cell[1] / BRICK) as u64) * nb[0]
            + (cell[0] / BRICK) as u64;
        let brick = self.brick_lookup.find(&self.brick_keys, key)?;
        let local = ((cell[2] % BRICK) * BRICK + cell[1] % BRICK) * BRICK + cell[0] % BRICK;
        Some((brick * BRICK_CELLS + local, within))
    }

    /// The candidate faces of cell slot `slot` (empty for a cell that is not stored).
    pub(crate) fn slot_candidates(&self, slot: usize) -> &[u32] {
        let (start, end) = (
            self.cell_start[slot] as usize,
            self.cell_start[slot + 1] as usize,
        );
        &self.candidates[start..end]
    }

    /// The box of cell slot `slot` (`slot < 512 · stored bricks`).
    pub(crate) fn slot_box(&self, slot: usize) -> Aabb {
        let nb = brick_dims(self.dims);
        let key = self.brick_keys[slot / BRICK_CELLS];
        let brick = [key % nb[0], (key / nb[0]) % nb[1], key / (nb[0] * nb[1])];
        let local = slot % BRICK_CELLS;
        let within = [
            local % BRICK,
            (local / BRICK) % BRICK,
            local / (BRICK * BRICK),
        ];
        let s = self.params.cell_size;
        let min = Vec3::from_fn(|k, _| {
            self.origin[k] + s * (brick[k] as usize * BRICK + within[k]) as f64
        });
        Aabb {
            min,
            max: min + Vec3::repeat(s),
        }
    }

    /// Keys of the stored bricks, ascending (`(bz · nby + by) · nbx + bx`).
    pub(crate) fn brick_keys(&self) -> &[u64] {
        &self.brick_keys
    }

    /// The corners of every face, in face order.
    pub(crate) fn face_corners(&self) -> &[[Vec3; 3]] {
        &self.corners
    }

    /// The bounding box of every face.
    pub(crate) fn face_boxes(&self) -> &[Aabb] {
        &self.boxes
    }

    /// The candidate faces of the cell holding `p` (`None`: outside the grid or an empty cell).
    pub fn candidates_at(&self, p: &Vec3) -> Option<&[u32]> {
        let (slot, _) = self.cell_of(p)?;
        let faces = self.slot_candidates(slot);
        (!faces.is_empty()).then_some(faces)
    }

    /// The nearest of `faces` to `p` (the exact answer of a brute-force search among them),
    /// whatever the band: for callers that know `faces` holds the nearest face.
    pub(crate) fn nearest_among(
        &self,
        p: &Vec3,
        faces: impl Iterator<Item = u32>,
    ) -> Option<SurfaceQuery> {
        self.answer_within(p, faces, f64::INFINITY)
    }

    /// The exact answer at `p` among all faces, ignoring the grid (for tests and benchmarks;
    /// O(faces)). Equal to [`DistanceGrid::query`] wherever that answers.
    pub fn query_exhaustive(&self, p: &Vec3) -> Option<SurfaceQuery> {
        let q = self.answer(p, 0..self.mesh.triangles.len() as u32)?;
        Some(self.signed(self.cell_of(p).map(|(slot, _)| slot), p, q))
    }

    /// Nearest among `faces` (any order), as a query answer; `None` beyond the band.
    fn answer(&self, p: &Vec3, faces: impl Iterator<Item = u32>) -> Option<SurfaceQuery> {
        self.answer_within(p, faces, self.params.band)
    }

    /// Nearest among `faces`, `None` beyond `limit`.
    fn answer_within(
        &self,
        p: &Vec3,
        faces: impl Iterator<Item = u32>,
        limit: f64,
    ) -> Option<SurfaceQuery> {
        let mut best: (f64, u32, Vec3, TriangleFeature) = (
            f64::INFINITY,
            u32::MAX,
            Vec3::zeros(),
            TriangleFeature::Face,
        );
        for f in faces {
            // The box is a lower bound: a face farther than the best cannot win (an equal one
            // can, by a smaller index).
            if self.boxes[f as usize].distance_squared(p) > best.0 {
                continue;
            }
            let (q, feature) = closest_point_on_triangle(p, &self.corners[f as usize]);
            let d2 = (q - p).norm_squared();
            // The smallest distance, and among equal ones the smallest face index.
            if d2 < best.0 || (d2 == best.0 && f < best.1) {
                best = (d2, f, q, feature);
            }
        }
        let (d2, f, closest_point, feature) = best;
        if f == u32::MAX {
            return None;
        }
        let distance = d2.sqrt();
        if distance > limit {
            return None;
        }
        let normal = match feature {
            TriangleFeature::Face => self.normals.face[f as usize],
            TriangleFeature::Edge(e) => self.normals.edge[f as usize][e as usize],
            TriangleFeature::Vertex(k) => {
                self.normals.vertex[self.mesh.triangles[f as usize][k as usize] as usize]
            }
        };
        let side = (p - closest_point).dot(&normal);
        let signed_distance = if side < 0.0 { -distance } else { distance };
        Some(SurfaceQuery {
            distance,
            signed_distance,
            normal,
            closest_point,
            face: FaceId(f),
        })
    }

    /// The surface seen from `p`: exact, from the candidates of `p`'s cell; `None` when `p` is
    /// farther than the band from the surface (or outside the grid).
    pub fn query(&self, p: &Vec3) -> Option<SurfaceQuery> {
        let (slot, _) = self.cell_of(p)?;
        let faces = self.slot_candidates(slot);
        let q = self.answer(p, faces.iter().copied())?;
        Some(self.signed(Some(slot), p, q))
    }
}

impl SurfaceField for DistanceGrid {
    fn query(&self, point: &Vec3) -> Option<SurfaceQuery> {
        DistanceGrid::query(self, point)
    }
}

/// The corners of every face of `mesh`, contiguous, and their bounding boxes.
pub(crate) fn face_corners(mesh: &TriMesh) -> (Vec<[Vec3; 3]>, Vec<Aabb>) {
    let corners: Vec<[Vec3; 3]> = (0..mesh.triangles.len())
        .map(|f| mesh.triangle(FaceId(f as u32)))
        .collect();
    let boxes = corners
        .iter()
        .map(|t| Aabb::around(t).expect("three corners"))
        .collect();
    (corners, boxes)
}

/// Total bricks of the grid's box, if brick keys fit in a u64 (with room: < 2^62).
pub(crate) fn total_bricks(dims: [u32; 3]) -> Option<u64> {
    let total: u128 = brick_dims(dims).iter().map(|&n| n as u128).product();
    (total < 1 << 62).then_some(total as u64)
}

/// The stored brick of a key: a table over every brick of the box where it is small beside
/// the grid (at most [`BrickLookup::SLOTS_PER_BRICK`] entries per stored brick, 4 bytes each,
/// against a stored brick's 2 KiB of cell offsets alone), a binary search of the keys
/// otherwise. Why: `simulate` finds each particle's cell at every step (collision, volume map),
/// and the binary search's chain of dependent loads was 5 % of a step of the 107 200-particle
/// box dam break.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct BrickLookup {
    /// Per key, the stored brick or `u32::MAX`; empty: search the keys.
    dense: Vec<u32>,
}

impl BrickLookup {
    /// The most table entries per stored brick.
    const SLOTS_PER_BRICK: u64 = 64;

    /// The lookup of the ascending `keys` among `total` bricks.
    pub(crate) fn new(keys: &[u64], total: u64) -> Self {
        if keys.is_empty() || total > Self::SLOTS_PER_BRICK * keys.len() as u64 {
            return BrickLookup::default();
        }
        let mut dense = vec![u32::MAX; total as usize];
        for (b, &key) in keys.iter().enumerate() {
            dense[key as usize] = b as u32;
        }
        BrickLookup { dense }
    }

    #[inline]
    fn find(&self, keys: &[u64], key: u64) -> Option<usize> {
        if self.dense.is_empty() {
            return keys.binary_search(&key).ok();
        }
        match self.dense.get(key as usize) {
            Some(&b) if b != u32::MAX => Some(b as usize),
            _ => None,
        }
    }
}

/// Bricks along each axis.
pub(crate) fn brick_dims(dims: [u32; 3]) -> [u64; 3] {
    dims.map(|d| (d as u64).div_ceil(BRICK as u64))
}

/// The first 8 bytes of a hash, in hex (for messages).
pub fn short_hex(hash: &[u8; 32]) -> String {
    hash[..8].iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::BrickLookup;

    #[test]
    fn the_brick_lookup_finds_what_the_binary_search_finds() {
        // Dense (200 keys among 1 000 bricks) and sparse (3 among 10⁶): every key, the gaps
        // between them and keys past the last brick.
        for (keys, total) in [
            ((0..200).map(|k| k * 5 + 1).collect::<Vec<u64>>(), 1_000),
            (vec![0, 7, 999_999], 1_000_000),
        ] {
            let lookup = BrickLookup::new(&keys, total);
            assert_eq!(lookup.dense.is_empty(), keys.len() < 10);
            for key in (0..2_000).chain([999_998, 999_999, 1_000_000, u64::MAX]) {
                assert_eq!(
                    lookup.find(&keys, key),
                    keys.binary_search(&key).ok(),
                    "key {key}"
                );
            }
        }
    }
}
